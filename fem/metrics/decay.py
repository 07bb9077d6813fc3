"""First-mode identification of impact records: the spring-on-clamp frequency from the displacement
spectrum (:func:`first_mode_frequency`, used by the FE rig and by ``leafspring.gap.features``), and the
natural frequency and damping ratio of a free decay (:func:`identify_decay`).
"""
from __future__ import annotations

import logging
import math

import numpy as np

log = logging.getLogger(__name__)


def first_mode_frequency(y, dt: float, *, f_min: float, nfft: int, f_max: float = math.inf):
    """Frequency [Hz] of the first mode in an acceleration record ``y`` sampled at ``dt`` [s].

    The acceleration of a multi-mode structure is dominated by its higher modes (weighted by omega^2), so the
    first mode is taken where the *displacement* spectrum ``|A(f)| / (2 pi f)^2`` peaks in ``[f_min, f_max)``
    (Hann window, zero padded to ``nfft`` points), refined by a parabola through the log magnitudes of the
    peak bin and its two neighbours. ``y`` should have its mean (or trend) removed.

    Returns ``(f, on_edge)``: ``on_edge`` is True when the peak sits on the lower edge of the band (the bin
    below it is outside), i.e. the spectrum still rises below ``f_min`` and no mode was found in the band.
    """
    y = np.asarray(y, float)
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size), n=nfft))
    freqs = np.fft.rfftfreq(nfft, dt)
    band = (freqs >= f_min) & (freqs < f_max)
    disp = spec / (2 * np.pi * np.maximum(freqs, 1e-12)) ** 2
    k = int(np.argmax(np.where(band, disp, 0.0)))
    shift = 0.0
    if 1 <= k < len(disp) - 1 and np.all(disp[k - 1:k + 2] > 0):
        y0, y1, y2 = np.log(disp[k - 1:k + 2])
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
    return float((k + shift) * (freqs[1] - freqs[0])), bool(k == 0 or not band[k - 1])


IDENT_SKIP_PEAKS = 2  # the filter's response to the blow distorts the first peaks
IDENT_MIN_FREQUENCY = 10.0  # [Hz] below this 1/f^2 weighting of leakage and drift dominates a 0.25 s record


def identify_decay(t, a, t_start=0.0):
    """Natural frequency [Hz] and damping ratio of the clamp's free decay.

    The clamp acceleration carries the spring-on-clamp mode and, stronger in acceleration (weighted by
    omega^2), the leaves' own bending modes. The natural frequency is therefore taken where the clamp
    *displacement* spectrum ``|A(f)| / (2 pi f)^2`` peaks (above IDENT_MIN_FREQUENCY; parabolic interpolation of
    the peak; :func:`first_mode_frequency`) to pick the band, then refined from the spacing of the filtered
    peaks; the damping ratio from the acceleration low-passed above it (4th-order Butterworth at 2 f_n, zero
    phase; a band-pass rings too long for a short record): a damped sine A exp(-sigma t) cos(omega_d t + phi)
    fitted by least squares over up to 12 periods, starting IDENT_SKIP_PEAKS peaks after the largest (start
    values from the peaks' envelope and spacing); xi = sigma / sqrt(sigma^2 + omega_d^2), f_n = omega_d / (2 pi
    sqrt(1 - xi^2)) (e.g. Inman, *Engineering Vibration*, sec. 1.6). With Coulomb friction the decay is not
    exponential; xi is then an equivalent value.
    """
    from scipy.optimize import curve_fit
    from scipy.signal import butter, detrend, find_peaks, sosfiltfilt

    sel = t >= t_start
    t, a = t[sel], detrend(a[sel])
    if len(t) < 64:
        return float("nan"), float("nan")
    dt = float(np.median(np.diff(t)))
    fn, on_edge = first_mode_frequency(a, dt, f_min=IDENT_MIN_FREQUENCY, nfft=4 * len(a))
    if on_edge or fn * (t[-1] - t[0]) < 3.0:
        # the peak sits on the search's lower edge, or the record holds under 3 periods of it: no
        # frequency can be identified (rather than report the edge of the search as one)
        log.warning("decay identification: a %.3g s record shows no spring-on-clamp mode above %g Hz with "
                    "3 periods in it; natural frequency and damping are NaN (record longer)",
                    float(t[-1] - t[0]), IDENT_MIN_FREQUENCY)
        return float("nan"), float("nan")
    nyq = 0.5 / dt
    if not (0 < 2.0 * fn < nyq):
        return fn, float("nan")
    sos = butter(4, 2.0 * fn, btype="low", fs=1.0 / dt, output="sos")
    af = sosfiltfilt(sos, a)
    pk, _ = find_peaks(af, distance=max(1, int(0.6 / (fn * dt))))
    pk = pk[af[pk] > 0]
    if len(pk) < 3:
        return fn, float("nan")
    first = int(np.argmax(af[pk])) + IDENT_SKIP_PEAKS
    amp, tp = af[pk][first:first + 12], t[pk][first:first + 12]
    if len(amp) < 3:
        return fn, float("nan")
    # start values from the peaks (envelope slope, spacing), then a least-squares fit of a damped sine
    sigma = max(-float(np.polyfit(tp, np.log(amp), 1)[0]), 0.0)
    wd = 2.0 * math.pi * (len(tp) - 1) / float(tp[-1] - tp[0])
    win = (t >= tp[0] - 0.25 * 2 * math.pi / wd) & (t <= tp[-1])
    tw, aw = t[win] - tp[0], af[win]

    def model(tt, A, sg, w, ph, c):
        return A * np.exp(-sg * tt) * np.cos(w * tt + ph) + c

    try:
        (A, sigma, wd, _, _), _ = curve_fit(model, tw, aw, p0=(amp[0], sigma, wd, 0.0, 0.0), maxfev=5000)
    except RuntimeError:
        pass
    xi = sigma / math.sqrt(sigma * sigma + wd * wd)
    fd = wd / (2.0 * math.pi)
    return float(fd / math.sqrt(1.0 - xi * xi)), float(xi)

