"""A synthetic point function: a cheap analytic stand-in for the FE cyclic rig point.

For tests, dry runs of the sweep machinery (``leafspring sweep --point-function
leafspring.fem.surfaces:synthetic_point``, the name it is known and cached under) and a stand-in
until the FE rig runs. Same signature and summary keys as :func:`leafspring.fem.rig.cyclic_point`.
"""
from __future__ import annotations

import math
import time

import numpy as np

from leafspring.constants import GRAVITY

__all__ = ["synthetic_point", "SYNTHETIC_STIFFNESS", "SYNTHETIC_HARDENING", "SYNTHETIC_FRICTION_ARM",
           "SYNTHETIC_VISCOUS", "SYNTHETIC_SAMPLES"]

SYNTHETIC_STIFFNESS = 2.5e6  # [N/m] about the reference spring's stiffness (its file: ~2.5 kN/mm)
SYNTHETIC_HARDENING = 8.0  # [1/m] relative stiffness rise per metre of amplitude: S grows with A, as leaves close
SYNTHETIC_FRICTION_ARM = 0.05  # [-] slip force = friction * preload * this: interleaf friction as a Coulomb element
SYNTHETIC_VISCOUS = 1.5e3  # [N s/m] a small dashpot, so D rises with f
SYNTHETIC_SAMPLES = 800  # samples per cycle of the synthetic loop (divisible by 4: reversals are sampled)


def synthetic_point(spring_toml_text: str, amplitude: float, frequency: float, *, delay_s: float = 0.0,
                    stiffness: float = SYNTHETIC_STIFFNESS, viscous: float = SYNTHETIC_VISCOUS,
                    element_size=None, max_cycles=None) -> dict:
    """A cheap analytic stand-in for the FE cyclic point, same signature and summary keys.

    The loop of a spring k (1 + SYNTHETIC_HARDENING A) in parallel with a rigid-plastic Coulomb
    element of slip force F_f = friction * preload * SYNTHETIC_FRICTION_ARM (friction and preload
    read from the spring text) and a dashpot ``viscous``, driven by x = A sin(2 pi f t), measured
    with :func:`leafspring.fem.metrics.loops.loop_metrics` (m = preload/g). Deterministic; not physics of
    a leaf spring, only of the shape of its loop. ``delay_s`` sleeps (to test killed sweeps);
    ``element_size`` and ``max_cycles`` are accepted and ignored.
    """
    from leafspring.fem.metrics.loops import loop_metrics
    from leafspring.fem.spring import loads_spring

    spring = loads_spring(spring_toml_text, source="<sweep spring>")
    if delay_s:
        time.sleep(float(delay_s))
    n = SYNTHETIC_SAMPLES
    w = 2.0 * math.pi * frequency
    phase = 2.0 * math.pi * (np.arange(n) / n)
    x = amplitude * np.sin(phase)
    v = amplitude * w * np.cos(phase)
    k = stiffness * (1.0 + SYNTHETIC_HARDENING * amplitude)
    slip = spring.friction * spring.preload * SYNTHETIC_FRICTION_ARM
    # steady rigid-plastic friction force opposes the velocity; at the reversals (v = 0) it takes
    # the value just after the reversal, so the samples trace the parallelogram's vertical edges
    direction = np.sign(np.round(v / (amplitude * w), 12))
    direction[direction == 0] = -np.sign(x[direction == 0])
    F = k * x + slip * direction + viscous * v
    m = loop_metrics(x, F, frequency, mass=spring.preload / GRAVITY)
    return {**m.as_dict(), "energy_balance_error": 0.0, "cycles": 2, "steady": True, "cycle_scatter": 0.0}
