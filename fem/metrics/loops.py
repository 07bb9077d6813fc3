"""Hysteresis-loop metrics of a cyclic rig test: F0, x0, E, S, D, c_eq, xi (pure NumPy).

A displacement-controlled rig test x(t) = x_pre + A sin(2 pi f t) (source paper
eq. 1) gives, once steady, a closed force-displacement loop per period. From one
period of samples this module computes (definitions after the source paper and
Berg 1998, its ref. [15]):

=================================  ==========================================  ===========================
name (``as_dict`` key)             definition                                  source
=================================  ==========================================  ===========================
``amplitude_m``         x0         half the peak-to-peak of x over the period  paper Fig. 8 / Berg 1998
``force_amplitude_N``   F0         half the peak-to-peak of F over the period  paper Fig. 8 / Berg 1998
                                   (rig tests: F low-passed at FORCE_CUTOFF)
``loop_energy_J``       E          closed-loop integral of F dx (loop area)    Berg 1998
``stiffness_N_per_m``   S          F0 / x0                                     paper eq. 2
``damping_D``           D          E / (F0 x0)                                 paper eq. 3, Berg 1998
``loss_factor``                    D / pi  (= sin phi for an elliptic loop)    issue 4 (definition)
``equivalent_viscous_N_s_per_m``   c_eq = E / (pi omega x0^2), omega = 2 pi f  energy-equivalent dashpot
``damping_ratio``       xi         c_eq / (2 sqrt(S m)), m = preload / g       paper eq. 9
=================================  ==========================================  ===========================

Half peak-to-peak (not the peak of the mean-removed signal) makes x0 and F0
insensitive to the preload offset and to a loop that is not symmetric about its
mean (a friction loop's force is not). For an elliptic viscous loop
F = k x + c xdot these give F0 = x0 sqrt(k^2 + (c omega)^2), E = pi c omega x0^2,
hence D = pi sin(phi) with tan(phi) = c omega / k, and c_eq = c exactly. For a
rigid-plastic Coulomb element of slip force F_f in parallel with a spring the
loop is a parallelogram with E = 4 F_f x0.

Sign convention of E
--------------------
E is the signed loop integral  E = closed-integral F dx, computed with the
trapezoid rule over the samples *and* the closing segment from the last sample
back to the first (this is the shoelace formula of the polygon). With x to the
right and F up, a loop traversed clockwise gives E > 0: the work the actuator puts
into the spring per cycle, i.e. the energy dissipated. A dissipative spring run
forward in time always gives E >= 0; the same samples in reverse order give -E
(and D, loss factor, c_eq, xi change sign with it); ``|E|`` is the loop area either way.

Force channel filter (rig tests)
--------------------------------
The clamp force of a cyclic test carries, besides the loop, the ring of the spring's own modes (near
220 Hz for the reference spring) that each stick/slip transition of the liners excites. The peak-to-peak F0
then depends on where in its ring the force peak falls, which changes from one drive frequency to the next
(benchmarks/results/loop_ringing.md: S jumps by up to 6 % between drive frequencies 0.25 Hz apart above
10 Hz, while the first harmonic is smooth). A rig's force channel is low-pass filtered before a loop is
evaluated; the rig protocols (``fem.rig.cyclic_test``) do the same with ``force_cutoff = FORCE_CUTOFF``:
a phaseless 4-pole Butterworth response, G(f) = 1 / (1 + (f / f_d)^4) with G(FORCE_CUTOFF) = -3 dB, the
magnitude of a 2-pole Butterworth run forwards and backwards, as the CFC 60 channel class of SAE J211 /
ISO 6487 (-3 dB at 100 Hz). It is applied to the harmonics of the steady period (the period is periodic, so
the filter has no start or end transient). It leaves the ride band (0.5-20 Hz) and E (only the first
harmonic of F does work on a sinusoidal x; G(15 Hz) = 0.9998) as they are. ``loop_metrics`` without
``force_cutoff`` (e.g. quasi-static loops) evaluates the samples as given.

References
----------
* SAE J211-1 (2014), Instrumentation for impact test, channel frequency classes; ISO 6487:2015.
* Source paper (/work/shared/source-paper.txt), eqs. 1, 2, 3 and 9, Fig. 8.
* M. Berg, "A non-linear rubber spring model for rail vehicle dynamics analysis",
  Vehicle System Dynamics 30 (1998) 197-212.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["LoopMetrics", "loop_metrics", "loop_energy", "split_cycles", "cycle_metrics", "is_steady", "cycle_scatter",
           "stuck_stiffness", "low_pass_periodic", "FORCE_CUTOFF", "STEADY_TOL", "D_FLOOR", "STUCK_WINDOW"]

STEADY_TOL = 0.01  # cycle-to-cycle relative change of S and D below 1 % counts as steady (issue 4)
D_FLOOR = 0.1  # D changes are judged relative to max(|D|, D_FLOOR): a near-lossless loop (D ~ 0) is not held
#                unsteady by round-off-sized changes of a tiny D
FORCE_CUTOFF = 100.0  # [Hz] -3 dB point of the rig tests' force channel filter (CFC 60 class; see above)
STUCK_WINDOW = 5e-4  # [m] stuck stiffness after the top reversal: secant over the first 0.5 mm (issue 10)
_SPAN_TOL = 1e-9  # relative tolerance on the period when assigning boundary samples to cycles


@dataclass(frozen=True)
class LoopMetrics:
    """Metrics of one hysteresis loop (SI units). See the module docstring for the definitions.

    Attributes
    ----------
    amplitude : float, [m]                x0, half peak-to-peak displacement
    force_amplitude : float, [N]          F0, half peak-to-peak force
    loop_energy : float, [J]              E, signed loop integral of F dx (> 0 dissipated)
    stiffness : float, [N/m]              S = F0/x0 (paper eq. 2)
    damping : float, [-]                  D = E/(F0 x0) (paper eq. 3)
    loss_factor : float, [-]              D/pi
    equivalent_viscous : float, [N s/m]   c_eq = E/(pi omega x0^2)
    damping_ratio : float, [-]            xi = c_eq/(2 sqrt(S m)) (paper eq. 9); NaN without a mass
    frequency : float, [Hz]               the excitation frequency used for omega
    mass : float or None, [kg]            the m of eq. 9
    """

    amplitude: float
    force_amplitude: float
    loop_energy: float
    stiffness: float
    damping: float
    loss_factor: float
    equivalent_viscous: float
    damping_ratio: float
    frequency: float
    mass: float | None = None

    #: as_dict key -> attribute, in the order of the summary of issue 4.
    KEYS = {
        "amplitude_m": "amplitude",
        "force_amplitude_N": "force_amplitude",
        "loop_energy_J": "loop_energy",
        "stiffness_N_per_m": "stiffness",
        "damping_D": "damping",
        "loss_factor": "loss_factor",
        "equivalent_viscous_N_s_per_m": "equivalent_viscous",
        "damping_ratio": "damping_ratio",
    }

    def as_dict(self) -> dict:
        """The metrics under the summary names of issue 4 (units in the names), as plain floats."""
        return {key: float(getattr(self, attr)) for key, attr in self.KEYS.items()}


def _as_1d(name, a):
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds {np.count_nonzero(~np.isfinite(a))} non-finite samples")
    return a


def loop_energy(x, F) -> float:
    """Signed closed-loop integral of F dx [J] by the trapezoid rule, closing segment included.

    Equal to the shoelace area of the polygon (x_i, F_i); > 0 for a clockwise loop
    (x right, F up), i.e. energy dissipated. Valid for any, also uneven, sampling.

    Parameters
    ----------
    x : ndarray, shape (n,), [m]
    F : ndarray, shape (n,), [N]
    """
    x = np.asarray(x, dtype=float)
    F = np.asarray(F, dtype=float)
    x_next = np.roll(x, -1)
    F_next = np.roll(F, -1)
    return float(0.5 * np.sum((F + F_next) * (x_next - x)))


def low_pass_periodic(y, frequency, cutoff) -> np.ndarray:
    """Phaseless low-pass of one period of a periodic signal, shape (n,).

    ``y`` holds n samples evenly spaced over exactly one period 1/``frequency`` [Hz]; its harmonic k (at
    k x frequency) is scaled by G = 1 / (1 + (f / f_d)^4), f_d = ``cutoff`` / (sqrt(2) - 1)^(1/4), so that
    G(cutoff) = 1/sqrt(2) (-3 dB; see the module docstring). The mean passes unchanged.
    """
    y = np.asarray(y, dtype=float)
    fd = float(cutoff) / (math.sqrt(2.0) - 1.0) ** 0.25
    fk = float(frequency) * np.arange(y.size // 2 + 1)
    return np.fft.irfft(np.fft.rfft(y) / (1.0 + (fk / fd) ** 4), y.size)


def loop_metrics(x, F, frequency, mass=None, force_cutoff=None) -> LoopMetrics:
    """Metrics of one period of a force-displacement loop.

    Parameters
    ----------
    x : array_like, shape (n,), [m]
        Displacement samples over one period, in time order (any spacing; the loop is
        closed from the last sample back to the first). The mean is removed inside.
    F : array_like, shape (n,), [N]
        Force samples at the same instants. The mean is removed inside.
    frequency : float, [Hz]
        Excitation frequency f (omega = 2 pi f enters c_eq).
    mass : float, optional, [kg]
        m of paper eq. 9 (the rig's caller passes preload / g); without it
        ``damping_ratio`` is NaN.
    force_cutoff : float, optional, [Hz]
        Low-pass F first (:func:`low_pass_periodic`, the rig's force channel filter); the samples must then be
        evenly spaced over exactly one period. None: F as given.

    Returns
    -------
    LoopMetrics

    Raises
    ------
    ValueError
        for fewer than 3 samples, unequal lengths, non-finite samples, frequency <= 0,
        mass <= 0, or a loop with zero displacement or force amplitude.
    """
    x = _as_1d("x", x)
    F = _as_1d("F", F)
    if x.size != F.size:
        raise ValueError(f"x and F must have equal length, got {x.size} and {F.size}")
    if x.size < 3:
        raise ValueError(f"a loop needs at least 3 samples, got {x.size}")
    frequency = float(frequency)
    if not (frequency > 0 and math.isfinite(frequency)):
        raise ValueError(f"frequency {frequency!r} Hz must be > 0")
    if mass is not None and not (float(mass) > 0):
        raise ValueError(f"mass {float(mass)!r} kg must be > 0")
    if force_cutoff is not None:
        if not float(force_cutoff) > 0:
            raise ValueError(f"force_cutoff {float(force_cutoff)!r} Hz must be > 0")
        F = low_pass_periodic(F, frequency, force_cutoff)
    x = x - x.mean()
    F = F - F.mean()
    x0 = 0.5 * float(np.ptp(x))
    F0 = 0.5 * float(np.ptp(F))
    if x0 <= 0:
        raise ValueError("displacement amplitude x0 is zero: no loop to measure")
    if F0 <= 0:
        raise ValueError("force amplitude F0 is zero: no loop to measure")
    E = loop_energy(x, F)
    S = F0 / x0
    D = E / (F0 * x0)
    omega = 2.0 * math.pi * frequency
    c_eq = E / (math.pi * omega * x0 * x0)
    xi = c_eq / (2.0 * math.sqrt(S * float(mass))) if mass is not None else math.nan
    return LoopMetrics(amplitude=x0, force_amplitude=F0, loop_energy=E, stiffness=S, damping=D,
                       loss_factor=D / math.pi, equivalent_viscous=c_eq, damping_ratio=xi,
                       frequency=frequency, mass=None if mass is None else float(mass))


def split_cycles(t, x, F, frequency, t_start=0.0) -> list[slice]:
    """Index slices of the complete excitation periods after ``t_start``.

    Cycle k holds the samples with t_start + k T <= t <= t_start + (k+1) T, T = 1/f
    (a sample exactly on a boundary belongs to both neighbours, so a cycle sampled at
    its end point closes exactly). Only periods fully covered by the record are returned.

    Parameters
    ----------
    t : array_like, shape (n,), [s]  strictly increasing sample times (any spacing)
    x, F : array_like, shape (n,)    displacement [m] and force [N]; checked for length only
    frequency : float, [Hz]
    t_start : float, [s]             start of the first cycle (e.g. the end of the preload)

    Returns
    -------
    list of slice
        ``x[s], F[s]`` of each slice ``s`` is one period, ready for :func:`loop_metrics`.
    """
    t = _as_1d("t", t)
    if not (len(x) == len(F) == t.size):
        raise ValueError(f"t, x, F must have equal length, got {t.size}, {len(x)}, {len(F)}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    frequency = float(frequency)
    if not frequency > 0:
        raise ValueError(f"frequency {frequency!r} Hz must be > 0")
    T = 1.0 / frequency
    eps = _SPAN_TOL * T
    out = []
    if t.size == 0:
        return out
    k = 0
    while True:
        a = t_start + k * T
        b = a + T
        if t[-1] < b - eps:
            break
        i0 = int(np.searchsorted(t, a - eps, side="left"))
        i1 = int(np.searchsorted(t, b + eps, side="right"))
        if i1 - i0 >= 3:
            out.append(slice(i0, i1))
        k += 1
    return out


def cycle_metrics(t, x, F, frequency, t_start=0.0, mass=None) -> list[LoopMetrics]:
    """:func:`loop_metrics` of every complete period after ``t_start`` (see :func:`split_cycles`)."""
    x = np.asarray(x, dtype=float)
    F = np.asarray(F, dtype=float)
    return [loop_metrics(x[s], F[s], frequency, mass) for s in split_cycles(t, x, F, frequency, t_start)]


def is_steady(metrics_list, tol=STEADY_TOL) -> bool:
    """Whether the last two loops agree: relative change of S and of D below ``tol``.

    The change of S is relative to ``|S|`` of the last cycle; the change of D relative to
    ``max(|D|, D_FLOOR)`` (:data:`D_FLOOR`) (see there). Fewer than two cycles are never steady.

    Parameters
    ----------
    metrics_list : sequence of LoopMetrics, oldest first
    tol : float  (default 0.01: 1 %, issue 4)
    """
    if len(metrics_list) < 2:
        return False
    return bool(cycle_scatter(metrics_list) < tol)


def cycle_scatter(metrics_list) -> float:
    """Cycle-to-cycle scatter of the last two loops [-]: the larger of the relative changes of S and D that
    :func:`is_steady` compares with its tolerance (so a loop is steady when this is below ``STEADY_TOL``).

    NaN for fewer than two cycles.
    """
    if len(metrics_list) < 2:
        return float("nan")
    prev, last = metrics_list[-2], metrics_list[-1]
    dS = abs(last.stiffness - prev.stiffness) / abs(last.stiffness)
    dD = abs(last.damping - prev.damping) / max(abs(last.damping), D_FLOOR)
    return float(max(dS, dD))


def stuck_stiffness(x, F, window=STUCK_WINDOW) -> float:
    """Secant stiffness [N/m] of the unloading branch over its first ``window`` [m] after the top reversal.

    Right after a reversal the friction force between the leaves reverses through stick and micro-slip
    before the liners slide again, so this secant measures how stiffly the stuck leaves are coupled:
    ``(F(x_top) - F(x_top - window)) / window``, F interpolated linearly on the samples that follow the
    largest displacement while x keeps falling.

    Parameters
    ----------
    x : array_like, shape (n,), [m]
        One period of displacement (any phase; the loop is taken as closed, so the branch may wrap).
    F : array_like, shape (n,), [N]
    window : float, [m]
        Must be shorter than the unloading stroke.
    """
    x = _as_1d("x", x)
    F = _as_1d("F", F)
    if x.size != F.size or x.size < 3:
        raise ValueError(f"x and F must have equal length >= 3, got {x.size} and {F.size}")
    if not window > 0:
        raise ValueError(f"window {float(window)!r} m must be > 0")
    i = int(np.argmax(x))
    xs = np.roll(x, -i)
    Fs = np.roll(F, -i)
    j = 1
    while j < xs.size and xs[j] <= xs[j - 1]:
        j += 1
    xb, Fb = xs[:j], Fs[:j]
    if xb[0] - xb[-1] < window:
        raise ValueError(f"the unloading stroke ({xb[0] - xb[-1]:.3g} m) is shorter than the window {window} m")
    F_w = float(np.interp(xb[0] - window, xb[::-1], Fb[::-1]))
    return (float(Fb[0]) - F_w) / window
