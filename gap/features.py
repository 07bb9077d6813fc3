"""Features of rig records, computed by the same code for measured, FE and surrogate records.

Static: secant and tangent stiffness, stick stiffness after the top reversal, hysteresis
width and maximum stroke. Cyclic (steady cycles, folded over the period): Berg's dynamic
stiffness S = F0/x0 and damping D = E/(F0 x0) (source paper, eqs. 2-3), loop energy E, loop
width at mid-stroke, forces at the reversals, stiffness just after the top reversal, phase
of the force's first harmonic against the displacement's, and the drift of the mean
displacement. Impact: natural frequency, equivalent damping ratio (log decrement of the
peaks) and accelerance (peak acceleration per peak hammer force).

Each feature has a *scale* used to express gaps relatively (:func:`feature_scales`).
"""
from __future__ import annotations

import numpy as np

from leafspring.fem.metrics.decay import first_mode_frequency

__all__ = ["static_features", "cyclic_features", "impact_features", "fold_loop", "noise_sigma",
           "features_of", "record_features", "feature_scales", "monotone_branches", "FEATURES"]

N_PHASE = 256  # phase bins of a folded loop
N_HARMONICS = 15  # harmonics kept when smoothing a folded loop (resolves the reversal corners)
N_STEADY = 3  # cycles at the end of a cyclic record taken as steady
IMPACT_F_MIN = 10.0  # Hz, lowest first-mode frequency searched (drift and leakage dominate below)
IMPACT_SKIP_PERIODS = 1.5  # periods skipped at both ends of the band-passed free response

FEATURES = {
    "static": ("k_secant", "k_tangent_load", "k_unload", "width_mid", "x_top"),
    "cyclic": ("S", "E", "D", "width_mid", "F_top", "F_bottom", "k_reversal", "phase", "x_drift"),
    "impact": ("natural_frequency_Hz", "damping_ratio", "accelerance"),
}


def noise_sigma(y) -> float:
    """White-noise standard deviation of a densely sampled smooth signal plus noise.

    Robust estimate from second differences: for white noise var(Δ²y) = 6 σ²; the median
    absolute deviation ignores the few samples at kinks of the signal itself.
    """
    d2 = np.diff(np.asarray(y, float), 2)
    if d2.size < 4:
        return 0.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))


def _linfit(x, y):
    if x.size < 3 or np.ptp(x) == 0:
        return np.nan, np.nan
    A = np.vstack([x, np.ones_like(x)]).T
    (a, b), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(a), float(b)


def _smooth(y, w):
    w = max(int(w), 1)
    if w <= 1:
        return np.asarray(y, float)
    k = np.ones(w) / w
    pad = np.concatenate([np.full(w, y[0]), y, np.full(w, y[-1])])
    return np.convolve(pad, k, mode="same")[w:-w]


def monotone_branches(x):
    """Monotone segments (start, stop, direction) of a noisy quasi-static displacement record."""
    xs = _smooth(x, max(x.size // 60, 1))
    span = np.ptp(xs) + 1e-300
    thr = 0.05 * span  # a reversal must leave the running extreme by 5 % of the stroke
    turns, direction, ext = [0], 0, 0
    for i in range(1, xs.size):
        if direction == 0:
            if abs(xs[i] - xs[0]) > thr:
                direction, ext = (1 if xs[i] > xs[0] else -1), i
        elif direction == 1:
            if xs[i] > xs[ext]:
                ext = i
            elif xs[ext] - xs[i] > thr:
                turns.append(ext)
                direction, ext = -1, i
        else:
            if xs[i] < xs[ext]:
                ext = i
            elif xs[i] - xs[ext] > thr:
                turns.append(ext)
                direction, ext = 1, i
    turns.append(xs.size - 1)
    segs = []
    for a, b in zip(turns[:-1], turns[1:]):
        if b - a >= 5:
            segs.append((a, b + 1, 1 if xs[b] > xs[a] else -1))
    return segs


def static_features(t, x, f, preload=None) -> dict:
    """Features of a quasi-static load/unload record (x [m], f [N]); see module docstring.

    ``preload`` [N] is the reference load P (default: the load branch's top / 1.5, the
    protocol 0 -> 1.5 P -> 0.3 P -> P). All features come from local least-squares fits, so
    noise does not bias them: secant stiffness P / x(P), tangent stiffness over 0.8..1.2 P on
    the load branch, stick stiffness over the first 12 % of the unload stroke, width
    F_load - F_unload at x(P), and x_top = x(1.4 P) on the load branch.
    """
    x, f = np.asarray(x, float), np.asarray(f, float)
    segs = monotone_branches(x)
    nan = {k: np.nan for k in FEATURES["static"]}
    load = next((s for s in segs if s[2] > 0), None)
    if load is None:
        return nan
    unload = next((s for s in segs if s[2] < 0 and s[0] >= load[1] - 1), None)
    xl, fl = x[load[0]:load[1]], f[load[0]:load[1]]
    f_ref = preload if preload else float(np.max(_smooth(fl, max(fl.size // 50, 1)))) / 1.5
    sel = (fl > 0.9 * f_ref) & (fl < 1.1 * f_ref)
    a, b = _linfit(fl[sel], xl[sel])  # x as a function of F near the reference load
    x_ref = a * f_ref + b if np.isfinite(a) else np.nan
    out = dict(nan)
    out["k_secant"] = f_ref / x_ref if x_ref and np.isfinite(x_ref) else np.nan
    sel = (fl > 0.8 * f_ref) & (fl < 1.2 * f_ref)
    out["k_tangent_load"] = _linfit(xl[sel], fl[sel])[0]
    sel = (fl > 1.3 * f_ref) & (fl < 1.47 * f_ref)
    a, b = _linfit(fl[sel], xl[sel])
    out["x_top"] = a * 1.4 * f_ref + b
    if unload is not None:
        xu, fu = x[unload[0]:unload[1]], f[unload[0]:unload[1]]
        stroke = np.ptp(xu)
        sel = xu > xu[0] - 0.12 * stroke  # stick zone after the top reversal (>= 3 FE increments)
        out["k_unload"] = _linfit(xu[sel], fu[sel])[0]
        w = 0.04 * (np.ptp(xl) + 1e-300)
        sl, su = np.abs(xl - x_ref) < w, np.abs(xu - x_ref) < w
        if sl.sum() >= 3 and su.sum() >= 3:
            al, bl = _linfit(xl[sl], fl[sl])
            au, bu = _linfit(xu[su], fu[su])
            out["width_mid"] = (al * x_ref + bl) - (au * x_ref + bu)
    return out


def fold_loop(t, x, f, frequency, n_steady: int = N_STEADY):
    """Average the last ``n_steady`` cycles over the period and smooth by harmonic truncation.

    Returns (phase, x_loop, f_loop, drift): arrays shape (N_PHASE,) over one period, the phase
    origin at the start of the steady window, and the linear drift rate of x [m/s] removed
    before folding.
    """
    t, x, f = (np.asarray(a, float) for a in (t, x, f))
    period = 1.0 / frequency
    n_avail = int(np.floor((t[-1] - t[0]) / period + 1e-6))
    n = max(min(n_steady, n_avail - 1 if n_avail > 1 else 1), 1)
    t0 = t[-1] - n * period
    tt = t0 + (np.arange(n * N_PHASE) + 0.5) * period / N_PHASE
    xi, fi = np.interp(tt, t, x), np.interp(tt, t, f)
    # drift of the mean displacement: linear trend of x against a full-period sinusoidal basis
    w = 2 * np.pi * frequency
    A = np.vstack([np.ones_like(tt), tt - tt.mean(), np.cos(w * tt), np.sin(w * tt)]).T
    coef, *_ = np.linalg.lstsq(A, xi, rcond=None)
    drift = float(coef[1])
    xi = xi - drift * (tt - tt.mean())
    xl = xi.reshape(n, N_PHASE).mean(axis=0)
    fl = fi.reshape(n, N_PHASE).mean(axis=0)
    xl, fl = (_truncate(v, N_HARMONICS) for v in (xl, fl))
    phase = 2 * np.pi * (np.arange(N_PHASE) + 0.5) / N_PHASE
    return phase, xl, fl, drift


def _truncate(v, h):
    c = np.fft.rfft(v)
    c[h + 1:] = 0
    return np.fft.irfft(c, n=v.size)


def cyclic_features(t, x, f, frequency) -> dict:
    """Features of the steady cycles of a cyclic record; see module docstring."""
    phase, xl, fl, drift = fold_loop(t, x, f, frequency)
    x0 = 0.5 * np.ptp(xl)
    f0 = 0.5 * np.ptp(fl)
    # loop energy: closed contour integral of F dx over one period (trapezoid, periodic)
    e = float(np.sum(0.5 * (fl + np.roll(fl, -1)) * (np.roll(xl, -1) - xl)))
    i_top, i_bot = int(np.argmax(xl)), int(np.argmin(xl))
    x_mid = 0.5 * (xl[i_top] + xl[i_bot])
    up = np.roll(np.arange(N_PHASE), -i_bot)[: (i_top - i_bot) % N_PHASE + 1]
    down = np.roll(np.arange(N_PHASE), -i_top)[: (i_bot - i_top) % N_PHASE + 1]
    f_up = np.interp(x_mid, xl[up], fl[up]) if up.size > 2 else np.nan
    f_dn = np.interp(x_mid, xl[down][::-1], fl[down][::-1]) if down.size > 2 else np.nan
    k = max(int(0.15 * down.size), 3)  # the stick zone after the top reversal
    k_rev = _linfit(xl[down[:k]], fl[down[:k]])[0]
    c1x = np.fft.rfft(xl)[1]
    c1f = np.fft.rfft(fl)[1]
    ph = float(np.angle(c1f / c1x))
    return {"S": f0 / x0, "E": e, "D": e / (f0 * x0), "width_mid": f_up - f_dn, "F_top": float(fl[i_top]),
            "F_bottom": float(fl[i_bot]), "k_reversal": k_rev, "phase": ph, "x_drift": drift / frequency,
            "_x0": x0, "_F0": f0}


def impact_features(t, a, h=None) -> dict:
    """Natural frequency [Hz], equivalent damping ratio and accelerance [1/kg] of an impact record."""
    t, a = np.asarray(t, float), np.asarray(a, float)
    dt = float(np.median(np.diff(t)))
    if h is not None and np.max(np.abs(h)) > 0:
        h = np.asarray(h, float)
        hs = _smooth(h, 3)
        big = np.nonzero(hs > 0.5 * np.max(hs))[0]
        i_end = int(big[-1] + (big[-1] - big[0]) + 2)
        h_peak = float(np.max(hs))
    else:
        i_end = int(np.argmax(np.abs(a))) + 5
        h_peak = np.nan
    j = int(np.argmax(np.abs(a[: i_end + 1])))
    lo, hi = max(j - 4, 0), min(j + 5, a.size)
    if hi - lo >= 5:  # parabola through the samples around the peak: noise does not bias its top
        tt = t[lo:hi] - t[j]
        c2, c1, c0 = np.polyfit(tt, np.abs(a[lo:hi]) if a[j] < 0 else a[lo:hi], 2)
        a_peak = float(c0 - c1 * c1 / (4 * c2)) if c2 < 0 else float(abs(a[j]))
    else:
        a_peak = float(abs(a[j]))
    y = a[i_end:] - np.mean(a[i_end:])
    out = {"natural_frequency_Hz": np.nan, "damping_ratio": np.nan,
           "accelerance": a_peak / h_peak if np.isfinite(h_peak) else np.nan}
    if y.size < 16:
        return out
    nfft = 4 * int(2 ** np.ceil(np.log2(y.size)))  # zero padding: finer bins for the peak fit
    # first mode: peak of the displacement spectrum in [IMPACT_F_MIN, 0.4 / dt) (the FE rig's identification)
    fn, _ = first_mode_frequency(y, dt, f_min=IMPACT_F_MIN, nfft=nfft, f_max=0.4 / dt)
    out["natural_frequency_Hz"] = fn
    # damping: band-pass the free response around fn (zero phase), log-linear decay of its peaks
    from scipy.signal import butter, sosfiltfilt

    lo, hi = 0.6 * fn, min(1.6 * fn, 0.45 / dt)
    if not (0 < lo < hi):
        return out
    yb = sosfiltfilt(butter(2, [lo, hi], btype="bandpass", fs=1.0 / dt, output="sos"), y)
    sig = noise_sigma(y) * np.sqrt((hi - lo) * 2 * dt)  # white noise left in the band
    pk = np.nonzero((yb[1:-1] > yb[:-2]) & (yb[1:-1] >= yb[2:]) & (yb[1:-1] > 0))[0] + 1
    n_skip = int(np.ceil(IMPACT_SKIP_PERIODS / (fn * dt)))  # filter edge transient
    pk = pk[(pk > n_skip) & (pk < yb.size - n_skip)]
    if pk.size >= 3:
        amp = yb[pk]
        ok = amp > max(10 * sig, 0.05 * amp.max())
        first_bad = int(np.argmin(ok)) if not ok.all() else ok.size
        pk, amp = pk[:first_bad], amp[:first_bad]
        if pk.size >= 3:
            slope = _linfit(t[i_end:][pk], np.log(amp))[0]
            out["damping_ratio"] = float(-slope / (2 * np.pi * fn))
    return out


def features_of(kind, t, x=None, f=None, a=None, h=None, frequency=None, preload=None) -> dict:
    """Dispatch to the feature function of a test kind."""
    if kind == "static":
        return static_features(t, x, f, preload)
    if kind == "cyclic":
        return cyclic_features(t, x, f, frequency)
    return impact_features(t, a, h)


def record_features(kind, rec, cond) -> dict:
    """Features of a record (measured ``RigTest`` or predicted ``Record``) of a test with conditions ``cond``."""
    return features_of(kind, rec.time, getattr(rec, "displacement", None), getattr(rec, "force", None),
                       getattr(rec, "acceleration", None), getattr(rec, "hammer_force", None),
                       cond.get("frequency"), cond.get("preload"))


def feature_scales(kind, f) -> dict:
    """The scale of each feature of a test kind, from its (predicted) features ``f`` (``_P``: the preload,
    ``_F0``, ``_x0``: the loop's force and displacement amplitudes): gaps are expressed relative to it."""
    if kind == "static":
        k = abs(f.get("k_secant", np.nan))
        return {"k_secant": k, "k_tangent_load": k, "k_unload": abs(f.get("k_unload", np.nan)),
                "width_mid": abs(f.get("_P", np.nan)),
                "x_top": abs(f.get("x_top", np.nan))}
    if kind == "cyclic":
        F0 = abs(f.get("_F0", np.nan))
        return {"S": abs(f["S"]), "E": abs(f["E"]), "D": abs(f["D"]), "width_mid": F0, "F_top": F0, "F_bottom": F0,
                "k_reversal": abs(f["k_reversal"]), "phase": 0.1, "x_drift": abs(f.get("_x0", np.nan))}
    return {"natural_frequency_Hz": abs(f["natural_frequency_Hz"]),
            "damping_ratio": max(abs(f.get("damping_ratio", 0.0) or 0.0), 0.01),
            "accelerance": abs(f.get("accelerance", np.nan))}
