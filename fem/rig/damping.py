"""Structural damping of the spring (material, clamp and liner joints) for the explicit runs.

The inter-leaf Coulomb friction is modelled by the contact; what it leaves out (steel hysteresis, micro-slip in
the U-bolt clamp and under the liners, which stay stuck under a hammer blow) is lumped here into one viscous
term a user sets in the spring file and identifies from an impact test::

    [damping]
    ratio = 0.0048           # [-] damping ratio over the band
    frequency = 50.0         # [Hz] lower end of the band (e.g. the spring-on-clamp mode of the impact test)
    upper_frequency = 250.0  # [Hz] upper end (0: mass-proportional only, xi = ratio * frequency / f)

Model: a frequency-range damping, as explicit codes offer it (LS-DYNA ``*DAMPING_FREQUENCY_RANGE``): the damping
ratio of a mode at f is

    xi(f) = A / f + B f / (1 + (f / f_c)^2),   f_c = FILTER_CORNER_FACTOR * upper_frequency,

the sum of a mass-proportional term f_d = alpha M (v - v_rig) (alpha = 4 pi A) and a stiffness-proportional
term beta K d_f (beta = B / pi) on the element deformation rates d, first passed through a first-order
low-pass of corner f_c (``leafspring.fem.solver.beam``). A and B make xi equal to ``ratio`` at both ends of the band;
between them xi dips to about 0.8 ratio (0.0039 at 112 Hz for the default 50-250 Hz), above f_c it falls off.
Why this form:

- Structural damping of bolted steel does not fall off as 1/f. Mass-proportional damping alone (this
  module's earlier model) gave the mode near 220 Hz that rings in the high-frequency loops a ratio of 0.0011
  (benchmarks/results/loop_ringing.md); the band gives it 0.0046.
- Unfiltered stiffness-proportional damping (Rayleigh beta, ``SolverSettings.stiffness_damping_ratio``) bounds
  the stable step by dt <= 2/w_max (sqrt(1 + x^2) - x), x = beta w_max / 2: it damps the mesh's fastest
  modes most (its ratio grows as f) and cut the step several times over. Behind the low-pass, the fast
  modes see a stiffness of at most beta / tau K (0.02 K here), which costs sqrt(1 + beta/tau) of the step
  (1 %, ``fem.solver.explicit.ExplicitSolver``), and a ratio that falls as 1/f.
- The mass-proportional term with the lagged velocity leaves the step bound at (2/w_max) sqrt(1 - alpha dt/2)
  and costs one multiply-add per DOF.
- Both terms act on the motion relative to the rig's imposed motion (below), so the quasi-static path of
  a loop is not damped; at 2-8 Hz the ratio is that of the mass term, which acts on the dynamic deviation
  from that path only.
- Free decays of a cantilever at 55 Hz and 218 Hz reproduce xi(f) within 2 % (tests/test_damping_band.py).

Mass-proportional damping on the absolute velocity would also resist the rig's imposed motion (a force
alpha m v on every node of a spring that is being cycled at 8 Hz). The damping therefore acts on the velocity
relative to the rig's imposed motion, v_rig = phi v_clamp (and the beta term on the deformation rates
relative to those of phi v_clamp):

- displacement-driven clamp (cyclic test): phi is the quasi-static deflection shape of the preload per unit
  clamp displacement (q_pre / q_pre,clamp: 1 on the clamp, 0 at the rollers), so the quasi-static path of
  the loop is not damped, only the dynamic deviation from it (the modes of the spring on a held clamp);
- force-driven clamp (impact test): phi = 0, the rig is the ground; every mass including the clamp's is
  damped, so the spring-on-clamp mode has xi = alpha / (2 w_n) (plus the friction's share, up to ~0.0007
  for the reference spring; not additive, as friction damping is not viscous), which is what
  ``leafspring impact --identify`` measures and writes back.

The quasi-static path (static test, dynamic relaxation) never sees this damping. Energy bookkeeping: the
damping forces' work is booked as viscous dissipation (``E_VISCOUS``) with the absolute velocity, so the
energy balance stays exact.

References: Belytschko, Liu & Moran, *Nonlinear Finite Elements for Continua and Structures* (2000),
sec. 6.2 (central difference with damping); EN 1991-1-4:2005 Annex F, Table F.2, as in ENV 1991-2-4:1995
Annex C before it (structural logarithmic decrement 0.03 of steel bridges with high-resistance bolts:
xi = 0.03 / 2 pi = 0.0048, the default; no published figure for leaf springs alone was found, so this is
an assumption at the low end of bolted steel); LS-DYNA Keyword User's Manual, ``*DAMPING_FREQUENCY_RANGE``.
"""
from __future__ import annotations

import numpy as np

from leafspring.fem.spring import SpringSpec
from leafspring.fem.spring.damping import FILTER_CORNER_FACTOR, band  # noqa: F401 (public here too)

__all__ = ["band", "ratio_at", "rig_reference", "solver_damping"]

def ratio_at(spec: SpringSpec, f) -> np.ndarray:
    """Damping ratio [-] of a mode at ``f`` [Hz] under the spring's structural damping (continuous-time value)."""
    alpha, beta, tau = spec.damping_coefficients
    f = np.asarray(f, dtype=float)
    w = 2.0 * np.pi * f
    return alpha / (2.0 * w) + 0.5 * beta * w / (1.0 + (w * tau) ** 2)


def rig_reference(q_pre: np.ndarray, group: np.ndarray, driven: bool) -> np.ndarray:
    """Velocity field of the rig's imposed motion per unit clamp velocity, shape (3n,) [-].

    Parameters
    ----------
    q_pre : (3n,) displacements of the relaxed preload state [m, rad]
    group : clamp DOFs (vertical)
    driven : True for a displacement-driven clamp (the quasi-static shape q_pre / q_pre[clamp]),
        False for a free (force-driven) clamp (zeros: relative to the ground).
    """
    if not driven:
        return np.zeros_like(q_pre)
    u = float(q_pre[group[0]])
    if u == 0.0:
        return np.zeros_like(q_pre)
    phi = q_pre / u
    phi[group] = 1.0
    return phi


def solver_damping(spec: SpringSpec, q_pre: np.ndarray, group: np.ndarray, driven: bool, beta: float = 0.0) -> dict:
    """Keyword arguments of :class:`~leafspring.fem.solver.explicit.ExplicitSolver` for the spring's damping.

    ``alpha`` [1/s], ``beta`` [s], ``beta_tau`` [s] of :func:`band` and the ``damping_reference`` of
    :func:`rig_reference`; ``beta`` is a solver setting's unfiltered Rayleigh beta
    (``SolverSettings.stiffness_damping_ratio``), which only a spring without structural damping may add.
    Without damping: ``{"beta": beta}`` (0: the undamped kernel path).
    """
    if spec.damping_ratio <= 0.0:
        return {"beta": beta}
    if beta > 0.0:
        raise ValueError("SolverSettings.stiffness_damping_ratio adds Rayleigh beta damping to a spring that has "
                         "structural damping ([damping] ratio > 0); set one of the two to 0")
    alpha, b, tau = spec.damping_coefficients
    return {"alpha": alpha, "beta": b, "beta_tau": tau, "damping_reference": rig_reference(q_pre, group, driven)}


RING_DOWN = 0.01  # a start transient counts as rung down at 1 % of its amplitude (the steadiness tolerance)
MIN_CYCLE_LIMIT = 6  # [cycles] the cycle limit never drops below this (the rig's default limit)
MAX_CYCLE_LIMIT = 24  # [cycles] nor rises above this (a 15 Hz point then costs ~2 s of simulated time)


def cycle_limit(spec: SpringSpec, frequency: float) -> int:
    """Cycle limit of a sweep point [-]: enough cycles for the start transient to ring down.

    The band's mass-proportional term decays every mode as exp(-alpha t / 2) whatever its frequency
    (xi_k omega_k = alpha / 2) and its beta term only adds, so the slowest decay is alpha / 2 (the
    low-frequency end) and the transient is down to RING_DOWN after
    t = 2 ln(1 / RING_DOWN) / alpha, i.e. ``1 + ceil(f t)`` cycles with the run-in cycle; clipped to
    [MIN_CYCLE_LIMIT, MAX_CYCLE_LIMIT] (undamped: MAX_CYCLE_LIMIT). The loop still stops as soon as it is
    steady (``fem.metrics.loops.is_steady``).

    Parameters
    ----------
    spec : the spring (its ``damping_alpha`` [1/s])
    frequency : drive frequency [Hz]
    """
    import math

    alpha = spec.damping_alpha
    if alpha <= 0.0:
        return MAX_CYCLE_LIMIT
    t = 2.0 * math.log(1.0 / RING_DOWN) / alpha
    return int(min(max(1 + math.ceil(frequency * t), MIN_CYCLE_LIMIT), MAX_CYCLE_LIMIT))
