"""Sperling's ride index Wz of a vertical acceleration record (the ride's comfort measure).

:func:`sperling_wz` is the spectral form (3rd power, 10th root) over the record's DFT lines in
:data:`SPERLING_BAND`, :func:`sperling_wz_rms` the record-length-independent 2nd-power form, and
:func:`ride_comfort` both from one spectrum (what :func:`leafspring.vehicle.ride.simulate` puts in its
summary). The band's lines come from one rfft, or, for records longer than
:data:`SPECTRUM_RFFT_MAX`, from a chirp-z transform of the band alone.
"""
from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["SPERLING_BAND", "sperling_weighting", "sperling_wz", "sperling_wz_rms", "ride_comfort", "ride_summary_head",
           "ride_timing"]

SPERLING_BAND = (0.5, 30.0)  # Hz, range of Sperling's weighting


def sperling_weighting(f) -> np.ndarray:
    """Sperling's vertical frequency weighting B_v(f) (dimensionless), f in Hz.

    B_v(f) = 0.588 * sqrt[(1.911 f^2 + (0.25 f^2)^2) / ((1 - 0.277 f^2)^2 + (1.563 f - 0.0368 f^3)^2)]

    (Sperling & Betzhold 1956; in this form in V. K. Garg & R. V. Dukkipati, *Dynamics of
    Railway Vehicle Systems*, Academic Press 1984, ch. 11 "ride index"). It is the smooth
    form of the piecewise correction F(f) of the single-frequency formula
    Wz = 0.896 (a^3 F(f) / f)^(1/10) (F = 0.325 f^2 below 5.9 Hz, 400/f^2 to 20 Hz, 1 above):
    B = (0.896^10 F / f)^(1/3) within 3 % over 1-8 Hz and within 20 % up to 20 Hz (the F form is
    piecewise, with a corner at 5.9 Hz).
    """
    f = np.asarray(f, dtype=float)
    f2 = f * f
    num = 1.911 * f2 + (0.25 * f2) ** 2
    den = (1 - 0.277 * f2) ** 2 + (1.563 * f - 0.0368 * f2 * f) ** 2
    return 0.588 * np.sqrt(num / den)


SPECTRUM_RFFT_MAX = 1 << 20   # records up to this length: one rfft; longer: the band's lines by a chirp-z transform


def _spectrum(acc, dt):
    """Frequencies [Hz] and one-sided sine amplitudes of the record's DFT lines in SPERLING_BAND.

    Records longer than :data:`SPECTRUM_RFFT_MAX` get the same lines from a chirp-z transform
    of the band alone (:func:`_band_dft`): a plain rfft of a length with a large prime factor
    falls back to a Bluestein transform ~6x the record in memory and seconds of time.
    """
    a = np.asarray(acc, dtype=float)
    a = a - a.mean()
    n = a.size
    f_all = None
    if n <= SPECTRUM_RFFT_MAX:
        from scipy.fft import rfft

        X = rfft(a)
        f_all = np.fft.rfftfreq(n, dt)
        sel = (f_all >= SPERLING_BAND[0]) & (f_all <= SPERLING_BAND[1])
        k = np.nonzero(sel)[0]
        X = X[sel]
    else:
        k0 = int(math.ceil(SPERLING_BAND[0] * n * dt - 1e-9))
        k1 = min(n // 2, int(math.floor(SPERLING_BAND[1] * n * dt + 1e-9)))
        k = np.arange(k0, k1 + 1)
        keep = (k / (n * dt) >= SPERLING_BAND[0]) & (k / (n * dt) <= SPERLING_BAND[1])
        k = k[keep]
        X = _band_dft(a, int(k[0]), int(k.size)) if k.size else np.zeros(0, complex)
    amp = 2.0 * np.abs(X) / n          # one-sided sine amplitudes of the spectral lines
    if n % 2 == 0:
        amp[k == n // 2] /= 2
    f = k * (1.0 / (n * dt)) if f_all is None else f_all[k]     # as rfftfreq computes them
    return f, amp


def _band_dft(a, k0: int, m: int) -> np.ndarray:
    """X_k = sum_n a_n exp(-2 pi i k n / N), k = k0 .. k0 + m - 1, by one Bluestein convolution.

    n k = (n^2 + k^2 - (k - n)^2) / 2 with the chirp phases pi (j^2 mod 2N) / N reduced exactly
    in integers, so the lines equal the rfft's to ~1e-15 of the largest.
    """
    from scipy.fft import fft, ifft

    N = a.size
    nn = np.arange(N, dtype=np.int64)
    fb, L = _band_kernel(N, m)
    # a_n W^(n k0) W^(n^2/2) = a_n exp(-i pi (n (n + 2 k0) mod 2N) / N)
    x = np.zeros(L, dtype=complex)
    x[:N] = a * np.exp((-1j * np.pi / N) * ((nn * (nn + 2 * k0)) % (2 * N)))
    fx = fft(x, overwrite_x=True)
    fx *= fb
    y = ifft(fx, overwrite_x=True)[N - 1:N - 1 + m]
    j = np.arange(m, dtype=np.int64)
    return y * np.exp((-1j * np.pi / N) * ((j * j) % (2 * N)))


@functools.lru_cache(maxsize=1)
def _band_kernel(N: int, m: int):
    """FFT of the chirp exp(+i pi j^2 / N), j = -(N-1) .. L-N, and L (kept for the companion ride)."""
    from scipy.fft import fft, next_fast_len

    L = next_fast_len(N + m - 1)
    j = np.arange(-(N - 1), L - N + 1, dtype=np.int64)
    fb = fft(np.exp((1j * np.pi / N) * ((j * j) % (2 * N))), overwrite_x=True)
    fb.setflags(write=False)
    return fb, L


def sperling_wz(acc, dt: float, *, _spec=None) -> float:
    """Sperling's ride index Wz, vertical, spectral form (3rd power, 10th root).

    Wz = [ sum_i (a_i B_v(f_i))^3 ]^(1/10), a_i in **cm/s^2**: the sine amplitudes of the
    spectral lines of the acceleration record (rectangular-window FFT of the whole record,
    mean removed), over 0.5-30 Hz. For one sine of amplitude a this is the classical
    Wz = (a^3 B^3)^(1/10) (Sperling & Betzhold 1956; Garg & Dukkipati 1984, ch. 11; the
    spectral sum as in M. Dumitriu & D. I. Stanica, Appl. Sci. 11 (2021) 3953). Note the sum
    of cubes depends on the record's line spacing for a broadband signal (longer records give
    smaller Wz); :func:`sperling_wz_rms` is the record-length-independent 2nd-power form.
    """
    f, amp = _spectrum(acc, dt) if _spec is None else _spec
    return float(np.sum((100.0 * amp * sperling_weighting(f)) ** 3) ** 0.1)


def sperling_wz_rms(acc, dt: float, *, _spec=None) -> float:
    """Wz from the B_v-weighted RMS acceleration: Wz = (100 sqrt(2) a_w,rms)^0.3, a_w,rms in m/s^2.

    Equal to :func:`sperling_wz` for one sine (a_w,rms = a B / sqrt 2): the "2nd power,
    6.67th root" form, i.e. Wz = 4.42 a_w,rms^0.3.
    """
    f, amp = _spectrum(acc, dt) if _spec is None else _spec
    aw_rms = np.sqrt(np.sum((amp * sperling_weighting(f)) ** 2) / 2)
    return float((100.0 * np.sqrt(2.0) * aw_rms) ** 0.3)




def ride_comfort(acc, dt: float) -> dict:
    """``sperling_wz`` and ``sperling_wz_rms_form`` of the record ``acc`` [m/s^2] at step ``dt`` [s]
    (the summary of a ride), both from one spectrum."""
    spec = _spectrum(acc, dt)
    return {"sperling_wz": sperling_wz(acc, dt, _spec=spec),
            "sperling_wz_rms_form": sperling_wz_rms(acc, dt, _spec=spec)}


def ride_summary_head(mode: str, speed: float, dt: float, n_steps: int, stride: int, body,
                      output_samples: int | None = None) -> dict:
    """The keys every ride's summary starts with (the surface, element and FE rides alike): mode, speed
    [m/s], duration [s], step [s], steps, output rate [Hz] (and the kept samples, if given), then the
    body-centre acceleration's RMS and maximum [m/s^2] over every step and its Sperling Wz (both forms, from
    one spectrum: :func:`ride_comfort`)."""
    body = np.asarray(body, dtype=float)
    comfort = ride_comfort(body, dt)
    head = {"mode": mode, "speed_m_per_s": speed, "duration_s": float(dt * n_steps), "dt_s": dt,
            "n_steps": n_steps, "output_rate_Hz": 1.0 / (stride * dt)}
    if output_samples is not None:
        head["output_samples"] = int(output_samples)
    head.update({"body_accel_rms_m_per_s2": float(np.sqrt(np.mean(body**2))),
                 "body_accel_max_m_per_s2": float(np.max(np.abs(body))),
                 "sperling_wz": comfort["sperling_wz"],
                 "sperling_wz_rms_form": comfort["sperling_wz_rms_form"]})
    return head


def ride_timing(duration_s: float, wall: float, cpu: float, kernel: tuple[float, float]) -> dict:
    """Wall and CPU time [s] of a ride and of its kernel alone, with their real-time factors (ride seconds
    per wall second; inf for a zero time)."""
    def factor(t):
        return float(duration_s / t) if t > 0 else float("inf")

    return {"wall_time_s": wall, "real_time_factor": factor(wall), "cpu_time_s": cpu,
            "kernel_wall_time_s": kernel[0], "kernel_cpu_time_s": kernel[1], "kernel_real_time_factor": factor(kernel[0])}
