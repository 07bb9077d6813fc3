"""The impact rig test: a hammer blow on the preloaded clamp, the clamp acceleration's free decay.

Conventions (displacement down positive from the assembled free state, actuator force down positive,
full-spring forces) are those of :mod:`leafspring.fem.rig.quasistatic`; f_n and the damping ratio are identified
by :func:`leafspring.fem.metrics.decay.identify_decay`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.metrics.decay import identify_decay
from leafspring.fem.solver.explicit import ExplicitSolver
from leafspring.fem.spring import SpringSpec

from .dynamic_run import preloaded_start, run_in_pieces
from .quasistatic import assembly_view

HAMMER_PEAK = 5000.0  # [N] half-sine hammer pulse peak force (a hand sledge on a 6 t spring)
HAMMER_DURATION = 1.0e-3  # [s] pulse length (steel tip on a steel clamp)
IMPACT_RECORD = 0.25  # [s] recorded after the blow
IMPACT_PIECES = 200  # the record is run in this many pieces (a VTK frame after each, if asked)


@dataclass(frozen=True)
class ImpactResult:
    time: np.ndarray
    acceleration: np.ndarray  # clamp acceleration, positive down [m/s^2]
    hammer_force: np.ndarray  # [N]
    summary: dict
    assembly: dict = field(repr=False, default=None, compare=False)  # fem.rig.plots.plot_assembly's input


def impact_test(spec: SpringSpec, preload: float | None = None, *, settings: SolverSettings | None = None,
                hammer_peak: float = HAMMER_PEAK, hammer_duration: float = HAMMER_DURATION,
                duration: float = IMPACT_RECORD, fixture_mass: float = 0.0, frames=None) -> ImpactResult:
    """Hold the preload (force control), strike the clamp with a half-sine pulse, record the clamp acceleration.

    The clamp is a free rigid body carrying the spring inside the clamp plus ``fixture_mass`` [kg] (load cell,
    jack head); the preload is a constant force (an ideal hydraulic jack). Identified from the free decay
    after the pulse (``identify_decay``): ``natural_frequency_Hz`` and ``damping_ratio``.
    """
    from dataclasses import replace as dc_replace

    settings, P, asm, qs, d_pre, F_pre, st = preloaded_start(spec, preload, settings)
    per_model = 0.5 if qs.factor == 2.0 else 1.0 / qs.factor  # the model's share of a full-spring quantity
    model = dc_replace(asm.model, group_mass=asm.model.group_mass + per_model * fixture_mass)
    from .damping import solver_damping

    solver = ExplicitSolver(model, contact_omega2=asm.contact_omega2,
                            **solver_damping(spec, st.q, model.group, driven=False, beta=settings.beta))
    dt = solver.dt
    n = int(math.ceil(duration / dt))
    sample_every = max(1, int(round(2e-5 / dt)))  # 50 kHz record

    def hammer(t):
        t = np.asarray(t)
        return np.where((t >= 0) & (t <= hammer_duration), hammer_peak * np.sin(np.pi * t / hammer_duration), 0.0)

    # applied group force (half model, y): the held force F_pre (exactly the relaxed state's) plus the blow
    drive = lambda t: -per_model * (F_pre + hammer(t))
    # always in the same pieces, with or without frames: identical arithmetic, identical results
    rec = run_in_pieces(solver, st, n, pieces=IMPACT_PIECES, mode=1, drive=drive, sample_every=sample_every, dt=dt,
                        frames=frames)
    acc = -rec.group_acc
    t = rec.time
    fn, xi = identify_decay(t, acc, t_start=hammer_duration * 2)
    summary = {"preload_N": float(P), "preload_displacement_m": float(d_pre), "hammer_peak_N": float(hammer_peak),
               "hammer_duration_s": float(hammer_duration), "fixture_mass_kg": float(fixture_mass),
               "natural_frequency_Hz": fn, "damping_ratio": xi,
               "structural_damping_ratio": float(spec.damping_ratio),
               "structural_damping_frequency_Hz": float(spec.damping_frequency),
               "energy_balance_error": float(st.energy_balance_error()), "time_step_s": float(dt),
               "interleaf_preload_N": qs.interleaf_preload}
    return ImpactResult(t, acc, hammer(t), summary, assembly=assembly_view(asm, qs))
