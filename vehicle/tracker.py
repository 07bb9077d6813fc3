"""Amplitude and dominant frequency of each spring's deflection by a short-time Fourier transform.

The paper (section "Railway vehicle model") takes k1 and c1 from the surfaces at the
amplitude and frequency of the spring's displacement, "obtained simultaneously ... by
short-time Fourier transform". Here, per axle (both springs of an axle share the deflection,
see :mod:`leafspring.vehicle.model`):

* the spring extension is sampled at ``sample_rate`` (default 50 Hz; each sample is the
  mean over the fine integration steps since the previous one, a boxcar anti-alias filter);
* every ``hop`` seconds (default 0.2 s) the **trailing** window of the last ``window``
  seconds (default 2.0 s, i.e. N = 100 samples, bin width 0.5 Hz) has its plain mean removed
  and is weighted by a periodic **Hann** window (``scipy.signal.windows.hann(N, sym=False)``);
* the windowed DFT is searched for the strongest bin between ``f_min`` and ``f_max``
  (default 0.5-20 Hz). The sine amplitude is A = sqrt(4 sum|X_k|^2 / (N sum w^2)) over the
  peak bin +-2 (the Hann main lobe: exact for a sine, with no scalloping loss), the
  frequency the energy-weighted mean of those bins;
* k1, c1 = surfaces at (A, f), clamped to the grid's edges (counted and reported: the rail
  may drive the spring outside the swept grid).

The online tracker runs inside the integration kernel (for speed); :func:`stft_estimates`
computes the same quantities offline with ``scipy.signal.ShortTimeFFT`` over a whole
deflection history -- the tests assert the two agree -- and, with ``alignment="centred"``,
is what the optional offline fixed-point iteration of :func:`leafspring.vehicle.ride.simulate`
uses. Before the first full window (t < window) the springs keep the surfaces' mean values.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TrackerSettings", "SurfaceTable", "stft_estimates", "constant_table", "grid_coverage",
           "COVERAGE_WARN_FRACTION"]

COVERAGE_WARN_FRACTION = 0.05  # more of the tracked time than this outside the grid: warn and advise (issue 10)
COVERAGE_PERCENTILES = (1.0, 99.0)  # the tracked range a grid should span (a few outliers may be clamped)

PEAK_BAND = 2  # bins each side of the peak summed for the amplitude: the periodic Hann main lobe is +-2 bins


@dataclass(frozen=True)
class TrackerSettings:
    """STFT tracker settings (module docstring): times [s], frequencies [Hz]."""

    window: float = 2.0
    hop: float = 0.2
    sample_rate: float = 50.0
    f_min: float = 0.5
    f_max: float = 20.0

    def discrete(self, dt: float):
        """(dec, hop_samples, nwin, kmin, kmax, df) for an integration step ``dt`` [s]."""
        dec = int(round(1.0 / (self.sample_rate * dt)))
        if dec < 1 or abs(dec * dt * self.sample_rate - 1) > 1e-9:
            raise ValueError(f"tracker sample rate {self.sample_rate} Hz must divide 1/dt = {1 / dt:g} Hz")
        fs = 1.0 / (dec * dt)
        nwin = int(round(self.window * fs))
        hop = int(round(self.hop * fs))
        if nwin < 8 or hop < 1:
            raise ValueError(f"tracker window {self.window} s / hop {self.hop} s too short at {fs} Hz")
        df = fs / nwin
        kmin = max(1, int(np.ceil(self.f_min / df - 1e-9)))
        kmax = min(nwin // 2 - 1, int(np.floor(self.f_max / df + 1e-9)))
        if kmax < kmin:
            raise ValueError(f"tracker band {self.f_min}-{self.f_max} Hz holds no bin of width {df} Hz")
        return dec, hop, nwin, kmin, kmax, df

    def window_tables(self, dt: float):
        """w_n cos(2 pi k n / N), w_n sin(...) for k = 0..kmax, shape (kmax+1, N) each."""
        from scipy.signal.windows import hann

        _, _, nwin, _, kmax, _ = self.discrete(dt)
        w = hann(nwin, sym=False)
        ang = 2 * np.pi * np.outer(np.arange(kmax + 1), np.arange(nwin)) / nwin
        return np.ascontiguousarray(w * np.cos(ang)), np.ascontiguousarray(w * np.sin(ang))


@dataclass(frozen=True, eq=False)
class SurfaceTable:
    """k1, c1 on a regular (A [m], f [Hz]) grid for the kernel (bilinear, clamped)."""

    amplitudes: np.ndarray
    frequencies: np.ndarray
    k1: np.ndarray          # (n_A, n_f), [N/m]
    c1: np.ndarray          # (n_A, n_f), [N s/m]
    mean_k1: float
    mean_c1: float
    source: str = "<memory>"

    @classmethod
    def from_surfaces(cls, surf) -> "SurfaceTable":
        """From a :class:`leafspring.fem.surfaces.Surfaces` (its grid nodes; it is bilinear too)."""
        A, f = np.meshgrid(surf.amplitudes, surf.frequencies, indexing="ij")
        return cls(np.array(surf.amplitudes, float), np.array(surf.frequencies, float),
                   np.ascontiguousarray(surf.k1(A, f)), np.ascontiguousarray(surf.c1(A, f)),
                   float(surf.mean_k1), float(surf.mean_c1), getattr(surf, "source", "<surfaces>"))

    def lookup(self, amplitude, frequency):
        """(k1, c1) at (A, f), clamped to the grid (NumPy; same rule as the kernel)."""
        from ._kernels import bilinear_clamped

        A = np.atleast_1d(np.asarray(amplitude, float))
        f = np.atleast_1d(np.asarray(frequency, float))
        pts = list(zip(A.ravel(), f.ravel()))
        k = np.array([bilinear_clamped(self.amplitudes, self.frequencies, self.k1, a, b) for a, b in pts])
        c = np.array([bilinear_clamped(self.amplitudes, self.frequencies, self.c1, a, b) for a, b in pts])
        return k.reshape(A.shape), c.reshape(A.shape)

    def outside(self, amplitude, frequency) -> np.ndarray:
        """True where (A, f) lies outside the grid (the lookup clamps there)."""
        return _outside(self.amplitudes, self.frequencies, amplitude, frequency)


def constant_table(k1: float, c1: float) -> SurfaceTable:
    """A one-node surface: k1, c1 everywhere."""
    return SurfaceTable(np.array([1e-3]), np.array([1.0]), np.array([[float(k1)]]), np.array([[float(c1)]]),
                        float(k1), float(c1), "<constant>")


def stft_estimates(y, settings: TrackerSettings, dt: float, alignment: str = "trailing"):
    """Amplitude [m] and dominant frequency [Hz] per update from a tracker-sampled history.

    Parameters
    ----------
    y : ndarray, shape (n_samples, n_axles), [m]
        Deflection samples at the tracker rate (the kernel's ``out_dec``).
    settings, dt : the tracker settings and integration step [s]
    alignment : "trailing" or "centred"
        Window of update m ends at (trailing) or is centred on (centred) sample m*hop.

    Returns
    -------
    amp, freq : ndarray, shape (n_updates, n_axles)
        NaN where the window does not fit inside the record (trailing: before the first full
        window; centred: the first and last half-window).

    Uses ``scipy.signal.ShortTimeFFT(hann(N, sym=False), hop, fs, mfft=N)`` and its
    ``stft_detrend(..., detr="constant")``: slice p is centred on sample p*hop (index
    N//2 of the window), so for the trailing alignment the signal is shifted by
    N - 1 - N//2 samples.
    """
    from scipy.signal import ShortTimeFFT
    from scipy.signal.windows import hann

    dec, hop, nwin, kmin, kmax, df = settings.discrete(dt)
    y = np.asarray(y, dtype=float)
    n = y.shape[0]
    n_upd = (n - 1) // hop + 1
    sft = ShortTimeFFT(hann(nwin, sym=False), hop, 1.0 / (dec * dt), fft_mode="onesided", mfft=nwin)
    shift = nwin - 1 - nwin // 2 if alignment == "trailing" else -(nwin // 2) + nwin // 2
    if alignment not in ("trailing", "centred"):
        raise ValueError(f"alignment {alignment!r}: 'trailing' or 'centred'")
    x = np.concatenate([np.zeros((shift, y.shape[1])), y]) if shift > 0 else y
    S = sft.stft_detrend(x, "constant", 0, n_upd, axis=0)     # (n_freq, n_axles, n_upd)
    P = np.abs(S) ** 2
    w2 = np.sum(hann(nwin, sym=False) ** 2)
    amp = np.full((n_upd, y.shape[1]), np.nan)
    freq = np.full((n_upd, y.shape[1]), np.nan)
    for m in range(n_upd):
        start = m * hop - (nwin - 1) if alignment == "trailing" else m * hop - nwin // 2
        if start < 0 or start + nwin > n:
            continue
        for a in range(y.shape[1]):
            p = P[kmin:kmax + 1, a, m]
            kp = kmin + int(np.argmax(p))
            lo, hi = max(kmin, kp - PEAK_BAND), min(kmax, kp + PEAK_BAND)
            band = P[lo:hi + 1, a, m]
            e = band.sum()
            amp[m, a] = np.sqrt(4 * e / (nwin * w2))
            freq[m, a] = (np.arange(lo, hi + 1) @ band / e if e > 0 else kp) * df
    return amp, freq


def _outside(amplitudes, frequencies, amplitude, frequency) -> np.ndarray:
    """True where (A, f) lies outside the grid spanned by the axes (the lookup clamps there)."""
    A, f = np.asarray(amplitude), np.asarray(frequency)
    return (A < amplitudes[0]) | (A > amplitudes[-1]) | (f < frequencies[0]) | (f > frequencies[-1])


def _round_out(v, up):
    """v rounded outward to 2 significant digits (down for a lower bound, up for an upper one)."""
    import math

    e = math.floor(math.log10(v)) - 1
    q = v / 10.0**e
    return float(f"{(math.ceil(q) if up else math.floor(q)) * 10.0**e:.3g}")


def grid_coverage(amplitudes, frequencies, amp, freq) -> dict:
    """How much of a ride's tracked (A, f) the surfaces' grid covers, and what to add when it does not.

    Parameters
    ----------
    amplitudes, frequencies : array_like
        The grid axes [m], [Hz] (ascending).
    amp, freq : array_like
        Tracked amplitude [m] and dominant frequency [Hz] per update (NaN where none yet).

    Returns
    -------
    dict with ``outside_fraction`` (of the tracked updates, i.e. of the tracked time), the 1st-99th
    percentile of the tracked amplitude and frequency (``amplitude_range_m``, ``frequency_range_Hz``;
    NaN without updates) and ``advice``: None, or, when more than ``COVERAGE_WARN_FRACTION`` lies outside,
    one sentence saying which amplitudes and frequencies to add to the sweep; ``add``: those additions
    (e.g. ``"amplitudes down to 5e-05 m"``), empty when nothing is advised.
    """
    A = np.asarray(amplitudes, float)
    f = np.asarray(frequencies, float)
    a = np.asarray(amp, float).ravel()
    w = np.asarray(freq, float).ravel()
    good = np.isfinite(a) & np.isfinite(w)
    a, w = a[good], w[good]
    if a.size == 0:
        return {"outside_fraction": 0.0, "amplitude_range_m": [float("nan")] * 2,
                "frequency_range_Hz": [float("nan")] * 2, "advice": None, "add": []}
    frac = float(np.mean(_outside(A, f, a, w)))
    ar = [float(v) for v in np.percentile(a, COVERAGE_PERCENTILES)]
    fr = [float(v) for v in np.percentile(w, COVERAGE_PERCENTILES)]
    advice = None
    add = []
    if frac > COVERAGE_WARN_FRACTION:
        if ar[0] < A[0] and ar[0] > 0:
            add.append(f"amplitudes down to {_round_out(ar[0], False):g} m")
        if ar[1] > A[-1]:
            add.append(f"amplitudes up to {_round_out(ar[1], True):g} m")
        if fr[0] < f[0] and fr[0] > 0:
            add.append(f"frequencies down to {_round_out(fr[0], False):g} Hz")
        if fr[1] > f[-1]:
            add.append(f"frequencies up to {_round_out(fr[1], True):g} Hz")
        advice = (f"{100 * frac:.0f} % of the tracked time lies outside the surfaces' grid (A {A[0]:g}-{A[-1]:g} m, "
                  f"f {f[0]:g}-{f[-1]:g} Hz) and is held at its edge values; the ride tracked A {ar[0]:.2g}-{ar[1]:.2g} m, "
                  f"f {fr[0]:.2g}-{fr[1]:.2g} Hz (1st-99th percentile)"
                  + (f": add {', '.join(add)} to the sweep" if add else "") + ".")
    return {"outside_fraction": frac, "amplitude_range_m": ar, "frequency_range_Hz": fr, "advice": advice,
            "add": add}
