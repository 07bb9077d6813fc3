"""Vertical rail irregularity: the PSD of the paper's eq. 4, its six classes, realisations, a bump.

PSD (paper eq. 4; Frýba, *Dynamics of Railway Bridges*, Thomas Telford 1996, after the FRA
track spectra)::

    G(Omega) = A_v * Omega2^2 * (Omega^2 + Omega1^2) / (Omega^4 * (Omega^2 + Omega2^2))

with Omega the spatial frequency in **cycles/m**, Omega1 = 0.0233 and Omega2 = 0.131 cycles/m.
This is Frýba's assignment; the paper's text lists the two the other way round
(Omega1 = 0.131, Omega2 = 0.0233), which we take to be a transposition and do not follow.
A_v per class is the paper's Table 1 (class 1 roughest ... class 6 smoothest); G is in
m^2/(cycles/m) (A_v in m^2 cycles/m).

Realisation (paper eqs. 5-8) with seeded random phases phi_k ~ U[0, 2 pi)::

    r(x) = sum_k a_k cos(2 pi Omega_k x + phi_k),  Omega_k = Omega_l + (k - 1/2) dOmega,
    dOmega = (Omega_u - Omega_l) / N,

between the wavelength limits 1.524 m and 304.8 m (5 ft and 1000 ft, the FRA band):
Omega_l = 1/304.8, Omega_u = 1/1.524 cycles/m. Eq. 5 writes Omega_k x; with Omega in
cycles/m the phase is 2 pi Omega_k x.

Amplitude conventions:

* ``"paper"`` (default, eq. 6): a_k = 2 sqrt(G dOmega). Each line carries a_k^2/2 = 2 G dOmega,
  so the variance is 2 int G dOmega over the band: G is read as a **two-sided** PSD
  (variance = ``int_-inf^inf G``), and the one-sided PSD of the realisation is 2 G.
* ``"one-sided"``: a_k = sqrt(2 G dOmega); variance int G dOmega, one-sided PSD of the
  realisation = G.

Synthesis on a grid (``method``): the lines are equally spaced, Omega_k = Omega_1 + (k - 1) dOmega,
so on a grid x_j = x_c + j dx the sum is a polynomial in exp(i 2 pi dOmega dx) times the phase ramp
exp(i 2 pi Omega_1 j dx) (the half-bin offset of eq. 7 sits in Omega_1). ``"fft"`` (default)
evaluates it for chunks of the grid as a chirp-z transform (Bluestein: one FFT convolution of
length ~4N per chunk of ~3N samples), O(M log N) for M samples and N lines, with r, r', r'' from
the same transforms; ``"direct"`` is the plain sum (rotation recurrence, O(M N)), kept as the
reference. The two agree to ~1e-12 of the rail RMS (``tests/test_track_fft.py``,
``benchmarks/bench_track.py``).

Class constants: the default A_v are the paper's Table 1. Its classes 5 and 6 (1.55e-8 and
0.88e-8) differ from the values codes citing Frýba use (1.57e-8 and 0.98e-8; classes 1-4
agree); ``constants="fryba"`` (``--class-constants fryba``) takes those.

The isolated bump (paper Fig. 20): r(x) = H/2 (1 - cos(2 pi (x - x0)/L)) on [x0, x0 + L],
0 elsewhere; H = 20 mm, L = 1 m.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["CLASS_AV", "CLASS_AV_FRYBA", "CLASS_CONSTANTS", "RAIL_METHODS", "OMEGA1", "OMEGA2", "WAVELENGTH_MIN", "WAVELENGTH_MAX", "psd", "RandomTrack",
           "BumpTrack", "SineTrack", "random_track", "variance_integral", "GRID_SPACING"]

#: A_v of the six classes, paper Table 1 [m^2 cycles/m].
CLASS_AV = {1: 15.52e-8, 2: 8.84e-8, 3: 4.91e-8, 4: 2.75e-8, 5: 1.55e-8, 6: 0.88e-8}
#: A_v as codes citing Frýba use them: classes 5 and 6 differ from the paper's Table 1 [m^2 cycles/m].
CLASS_AV_FRYBA = {1: 15.52e-8, 2: 8.84e-8, 3: 4.91e-8, 4: 2.75e-8, 5: 1.57e-8, 6: 0.98e-8}
CLASS_CONSTANTS = {"paper": CLASS_AV, "fryba": CLASS_AV_FRYBA}
RAIL_METHODS = ("fft", "direct")
OMEGA1 = 0.0233   # cycles/m, Frýba 1996 (the paper's text swaps Omega1 and Omega2)
OMEGA2 = 0.131    # cycles/m, Frýba 1996
WAVELENGTH_MIN = 1.524   # m, 5 ft: FRA band upper frequency limit
WAVELENGTH_MAX = 304.8   # m, 1000 ft: FRA band lower frequency limit
MIN_LINES = 2000         # lines of eq. 5 at least: the midpoint sum of eq. 8 then matches int G to << 1 %
GRID_SPACING = 0.05      # m, spacing of the stored rail samples: >= 30 per shortest wavelength, so the
#                          cubic Hermite interpolation of the slope errs by < 1e-5 relative


def psd(omega, av: float) -> np.ndarray:
    """G(Omega) of paper eq. 4 [m^2/(cycles/m)] at spatial frequency ``omega`` [cycles/m]."""
    om = np.asarray(omega, dtype=float)
    return av * OMEGA2**2 * (om**2 + OMEGA1**2) / (om**4 * (om**2 + OMEGA2**2))


def class_av(track_class, constants: str = "paper") -> float:
    """A_v of a class 1..6 (int or str); ``constants`` "paper" (Table 1) or "fryba" (module docstring)."""
    if constants not in CLASS_CONSTANTS:
        raise ValueError(f"class constants {constants!r} unknown; use 'paper' (Table 1) or 'fryba'")
    try:
        c = int(track_class)
        return CLASS_CONSTANTS[constants][c]
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"track class {track_class!r} unknown; classes are 1..6 (paper Table 1)") from None


def variance_integral(av: float, omega_lo: float = 1 / WAVELENGTH_MAX, omega_hi: float = 1 / WAVELENGTH_MIN,
                      convention: str = "paper") -> float:
    """Variance of a realisation [m^2]: int G over the band (x2 under the "paper" convention).

    In closed form: with u = Omega^2, (u + O1^2) / (u^2 (u + O2^2)) = a/u^2 + b/u - b/(u + O2^2),
    a = O1^2/O2^2, b = (1 - a)/O2^2, so int G = A_v O2^2 [-a/(3 Omega^3) - b/Omega - (b/O2) atan(Omega/O2)]
    between the limits (``tests/test_track_fft.py`` checks it against scipy's quad).
    """
    a = OMEGA1**2 / OMEGA2**2
    b = (1.0 - a) / OMEGA2**2

    def primitive(om):
        return -a / (3 * om**3) - b / om - b / OMEGA2 * math.atan(om / OMEGA2)

    val = av * OMEGA2**2 * (primitive(omega_hi) - primitive(omega_lo))
    return (2.0 if convention == "paper" else 1.0) * val


class _Track:
    """Common interface: ``profile(x)`` and ``slope(x)`` [m], [m/m] at track coordinates x [m]."""

    length: float

    def profile(self, x):
        raise NotImplementedError

    def slope(self, x):
        raise NotImplementedError

    def rail_velocity(self, x, speed):
        """Vertical rail velocity under a wheel at x moving at ``speed`` [m/s]: V dr/dx [m/s]."""
        return speed * self.slope(x)


@dataclass(frozen=True, eq=False)
class RandomTrack(_Track):
    """A realisation of eqs. 5-8: line amplitudes [m], spatial frequencies [cycles/m], phases [rad].

    ``profile`` and ``slope`` interpolate stored samples (spacing :data:`GRID_SPACING`) of r,
    r', r'' by cubic Hermite splines (numba kernel; scipy's CubicHermiteSpline is its twin in
    the tests); :meth:`exact` evaluates the sum directly. ``method`` ("fft" or "direct", module
    docstring) is how the samples are computed.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray
    length: float
    track_class: int | None = None
    seed: int | None = None
    convention: str = "paper"
    method: str = "fft"
    constants: str = "paper"
    _grid: dict = field(default_factory=dict, repr=False)

    def evaluate_grid(self, x0: float, dx: float, n: int, method: str | None = None):
        """r, r', r'' on x = x0 + i dx, i < n; three arrays of shape (n,).

        ``method``: "fft" (chunked chirp-z transform, O(n log N)) or "direct" (numba kernel of
        the plain sum, O(n N)); default this track's :attr:`method`.
        """
        method = self.method if method is None else method
        if method not in RAIL_METHODS:
            raise ValueError(f"rail method {method!r}: use 'fft' or 'direct'")
        n = int(n)
        r, d1, d2 = np.empty(n), np.empty(n), np.empty(n)
        if n == 0:
            return r, d1, d2
        if method == "fft" and self.amplitudes.size > 1:
            rail_czt_grid(self.amplitudes, self.frequencies, self.phases, float(x0), float(dx), n, r, d1, d2)
        else:
            from ._kernels import rail_sum_grid

            rail_sum_grid(self.amplitudes, 2 * np.pi * self.frequencies, self.phases, float(x0), float(dx), n,
                          r, d1, d2)
        return r, d1, d2

    def scaled_to(self, track_class, constants: str | None = None, samples: bool = True) -> "RandomTrack":
        """The same realisation (lines, phases) for another class: amplitudes, and the stored
        samples if computed (and ``samples``), scaled by sqrt(A_v ratio) (eq. 6: a_k is
        proportional to sqrt(A_v))."""
        constants = self.constants if constants is None else constants
        ratio = math.sqrt(class_av(track_class, constants) / class_av(self.track_class, self.constants))
        new = RandomTrack(self.amplitudes * ratio, self.frequencies, self.phases, self.length, int(track_class),
                          self.seed, self.convention, self.method, constants)
        if samples and self._grid:
            new._grid.update(x0=self._grid["x0"], **{k: ratio * self._grid[k] for k in ("r", "d1", "d2")})
        return new

    def exact(self, x):
        """Direct sum at arbitrary x [m] (slow; chunked): (r, r')."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        r, d1 = np.zeros_like(x), np.zeros_like(x)
        kap = 2 * np.pi * self.frequencies
        for s in range(0, x.size, 2048):
            arg = np.outer(x[s:s + 2048], kap) + self.phases
            r[s:s + 2048] = np.cos(arg) @ self.amplitudes
            d1[s:s + 2048] = -np.sin(arg) @ (self.amplitudes * kap)
        return r, d1

    def samples(self) -> dict:
        """The stored samples: dict x0 [m] and r, r', r'' on the grid x = x0 + i GRID_SPACING,
        x0 = -GRID_SPACING, covering [0, length] (computed once; the ride kernel reads r', r'')."""
        if not self._grid:
            n = int(math.ceil(self.length / GRID_SPACING)) + 3
            x0 = -GRID_SPACING
            r, d1, d2 = self.evaluate_grid(x0, GRID_SPACING, n)
            self._grid.update(x0=x0, r=r, d1=d1, d2=d2)
        return self._grid

    def _interp(self, x, f, df):
        from ._kernels import hermite_uniform

        g = self.samples()
        xq = np.ascontiguousarray(np.asarray(x, dtype=float))
        out = np.empty_like(xq)
        hermite_uniform(g["x0"], GRID_SPACING, g[f], g[df], xq, out)
        return out if out.ndim else float(out)

    def profile(self, x):
        """r(x) [m]: cubic Hermite interpolation of the stored r, r' samples (NaN off the track)."""
        return self._interp(x, "r", "d1")

    def slope(self, x):
        """r'(x) [m/m]: cubic Hermite interpolation of the stored r', r'' samples (NaN off the track)."""
        return self._interp(x, "d1", "d2")

    @property
    def variance(self) -> float:
        """Ensemble variance of this line set, sum a_k^2 / 2 [m^2]."""
        return float(np.sum(self.amplitudes**2) / 2)


def random_track(track_class, length: float, seed: int = 0, *, n_lines: int | None = None,
                 wavelength_min: float = WAVELENGTH_MIN, wavelength_max: float = WAVELENGTH_MAX,
                 convention: str = "paper", method: str = "fft", constants: str = "paper") -> RandomTrack:
    """Realise a rail irregularity of class 1..6 over ``length`` [m] (paper eqs. 5-8).

    Parameters
    ----------
    track_class : int, 1..6 (paper Table 1)
    length : float, [m]
    seed : int
        Seeds the phases (numpy default_rng); same seed and settings give the same rail.
    n_lines : int, optional
        N of eq. 8. Default max(:data:`MIN_LINES`, ceil(length * (Omega_u - Omega_l))): the
        line spacing is then fine enough that the realisation does not repeat within ``length``
        (its period is 1/dOmega).
    wavelength_min, wavelength_max : float, [m]
        Band limits (default the FRA band, 1.524 to 304.8 m).
    convention : "paper" or "one-sided"
        Amplitude rule (module docstring).
    method : "fft" or "direct"
        How the stored samples are computed (module docstring); the same rail to rounding.
    constants : "paper" or "fryba"
        A_v of the classes: the paper's Table 1, or Frýba's (classes 5, 6 differ).
    """
    av = class_av(track_class, constants)
    if method not in RAIL_METHODS:
        raise ValueError(f"rail method {method!r}: use 'fft' or 'direct'")
    if not (length > 0 and math.isfinite(length)):
        raise ValueError(f"track length {float(length)!r} m must be positive")
    if n_lines is not None and not int(n_lines) >= 1:
        raise ValueError(f"n_lines {n_lines!r} must be a positive integer")
    if not 0 < wavelength_min < wavelength_max:
        raise ValueError(f"wavelength limits {float(wavelength_min)!r}, {float(wavelength_max)!r} m must be "
                         f"0 < min < max")
    if convention not in ("paper", "one-sided"):
        raise ValueError(f"convention {convention!r}: use 'paper' (a_k = 2 sqrt(G dO)) or 'one-sided'")
    lo, hi = 1.0 / wavelength_max, 1.0 / wavelength_min
    n = int(n_lines) if n_lines else max(MIN_LINES, int(math.ceil(length * (hi - lo))))
    d_om = (hi - lo) / n
    om = lo + (np.arange(1, n + 1) - 0.5) * d_om
    g = psd(om, av)
    amp = 2.0 * np.sqrt(g * d_om) if convention == "paper" else np.sqrt(2.0 * g * d_om)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2 * np.pi, n)
    return RandomTrack(amp, om, phases, float(length), int(track_class), seed, convention, method, constants)


CZT_CHUNK_LINES = 3     # samples per chunk of the chirp-z rail synthesis, in units of the line count N


def _fast_len(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n (an FFT length pocketfft handles fast)."""
    best = 1 << max(0, (n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            v = p35
            while v < n:
                v *= 2
            best = min(best, v)
            p35 *= 3
        p5 *= 5
    return best


def _chirp(theta: float, m: np.ndarray) -> np.ndarray:
    """exp(i theta m^2 / 2) for integer m, the phase reduced mod 2 pi in extended precision
    (m^2 theta reaches ~1e5 rad; in float64 that would cost ~1e-11 rad)."""
    ph = np.longdouble(theta) * np.asarray(m, dtype=np.longdouble) ** 2 / 2
    ph = np.mod(ph, 2 * np.pi * np.longdouble(1)).astype(float)
    return np.exp(1j * ph)


def rail_czt_grid(amp, freq, phase, x0, dx, n, out_r, out_d1, out_d2) -> None:
    """r, r', r'' of sum_k a_k cos(2 pi Omega_k x + phi_k) on x = x0 + j dx, j < n, for equally
    spaced Omega_k, by a chunked chirp-z transform; out_* (n,) overwritten.

    With Omega_k = Omega_0 + k dOmega and theta = 2 pi dOmega dx, on a chunk starting at x_c:
    r(x_c + j dx) = Re[exp(i 2 pi Omega_0 j dx) S_j], S_j = sum_k C_k w^(k j),
    C_k = a_k exp(i(2 pi Omega_k x_c + phi_k)), w = exp(i theta). k j = (k^2 + j^2 - (j - k)^2)/2
    makes S_j = w^(j^2/2) (a * b)_j, a_k = C_k w^(k^2/2), b_m = w^(-m^2/2), one FFT convolution
    (Bluestein). The derivatives need sum_k k^p C_k w^(k j), p = 1, 2; with k = j - m these are
    j (a*b) - (a*(m b)) and j^2 (a*b) - 2 j (a*(m b)) + (a*(m^2 b)): per chunk one forward and
    three inverse FFTs (the transforms of b, m b, m^2 b are computed once).
    """
    from ._kernels import czt_combine

    amp = np.asarray(amp, float)
    freq = np.asarray(freq, float)
    nl = amp.size
    d_om = (freq[-1] - freq[0]) / (nl - 1)
    if not np.allclose(np.diff(freq), d_om, rtol=1e-9, atol=0):
        raise ValueError("the fft rail method needs equally spaced lines; use method='direct'")
    kap = 2 * np.pi * freq
    k0, dk = kap[0], 2 * np.pi * d_om
    theta = dk * dx
    # chunks of <= CZT_CHUNK_LINES * N samples: the derivative sums subtract terms ~(chunk / N)^2 times
    # larger than their result, so the chunk is kept a few N long (FFTs of ~4N)
    n_chunks = max(1, math.ceil(n / (CZT_CHUNK_LINES * nl)))
    m_chunk = math.ceil(n / n_chunks)                               # equal chunks, no short last one
    L = _fast_len(m_chunk + nl - 1)
    wk = _chirp(theta, np.arange(nl))                               # w^(k^2/2)
    mm = np.arange(-(nl - 1), L - nl + 1)                            # b_m, m = -(N-1) .. L-N
    b = np.conj(_chirp(theta, mm))
    fb = np.fft.fft(np.stack([b, mm * b, mm.astype(float) ** 2 * b]), axis=-1)
    wj = _chirp(theta, np.arange(m_chunk)) * np.exp(1j * (k0 * dx) * np.arange(m_chunk))  # w^(j^2/2) * ramp
    fa = np.zeros(L, dtype=complex)                                  # buffers reused by every chunk
    conv = np.empty((3, L), dtype=complex)
    for s in range(0, n, m_chunk):
        m = min(m_chunk, n - s)
        xc = x0 + s * dx
        fa[:nl] = amp * np.exp(1j * (kap * xc + phase)) * wk
        fa[nl:] = 0.0
        np.fft.fft(fa, out=fa)
        np.multiply(fa, fb, out=conv)
        np.fft.ifft(conv, axis=-1, out=conv)
        czt_combine(conv, nl - 1, wj, k0, dk, s, m, out_r, out_d1, out_d2)


@dataclass(frozen=True)
class BumpTrack(_Track):
    """Isolated 1 - cos bump (paper Fig. 20): height [m], bump length [m], start position [m]."""

    height: float = 0.020
    bump_length: float = 1.0
    position: float = 20.0
    length: float = 120.0

    def profile(self, x):
        x = np.asarray(x, dtype=float)
        s = (x - self.position) / self.bump_length
        inside = (s >= 0) & (s <= 1)
        return np.where(inside, 0.5 * self.height * (1 - np.cos(2 * np.pi * s)), 0.0)

    def slope(self, x):
        x = np.asarray(x, dtype=float)
        s = (x - self.position) / self.bump_length
        inside = (s >= 0) & (s <= 1)
        return np.where(inside, np.pi * self.height / self.bump_length * np.sin(2 * np.pi * s), 0.0)


@dataclass(frozen=True)
class SineTrack(_Track):
    """r(x) = amplitude cos(2 pi x / wavelength): for frequency-response checks."""

    amplitude: float = 0.001
    wavelength: float = 10.0
    length: float = 1000.0

    def profile(self, x):
        return self.amplitude * np.cos(2 * np.pi * np.asarray(x, dtype=float) / self.wavelength)

    def slope(self, x):
        k = 2 * np.pi / self.wavelength
        return -self.amplitude * k * np.sin(k * np.asarray(x, dtype=float))
