"""The FE spring driven by a prescribed clamp history (:func:`fe_history`): the FE side of the element's checks on
drives it was not identified on, and of the FE spring's speed benchmark; :func:`low_pass`, the rig's force channel
filter on a record that is not periodic.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["fe_history", "low_pass"]


def low_pass(y, rate: float, cutoff: float = 100.0) -> np.ndarray:
    """The rig's force channel filter (:func:`leafspring.fem.metrics.loops.low_pass_periodic`'s phaseless
    G = 1 / (1 + (f / f_d)^4), -3 dB at ``cutoff``) on a record that is not periodic: the record minus the
    line through its ends, mirrored to an even extension (no jump at the ends), filtered, the line added back."""
    y = np.asarray(y, dtype=float)
    n = y.size
    line = y[0] + (y[-1] - y[0]) * np.arange(n) / max(n - 1, 1)
    z = y - line
    ext = np.concatenate([z, -z[::-1][1:-1]])
    fd = float(cutoff) / (math.sqrt(2.0) - 1.0) ** 0.25
    fk = np.fft.rfftfreq(ext.size, 1.0 / rate)
    return np.fft.irfft(np.fft.rfft(ext) / (1.0 + (fk / fd) ** 4), ext.size)[:n] + line


def fe_history(spec, deflection, duration: float, *, rate: float = 2000.0, settings=None, ramp: float = 0.0,
               horizontal_mass_scale: float = 1.0, rotary_mass_scale: float = 1.0,
               transverse_mass_scale: float = 0.0, step_bound: str = "element"):
    """The FE spring driven at its clamp by x(t) = x_pre + deflection(t) from the relaxed preload state.

    deflection : callable t [s] -> deflection about the preload [m] (vectorised; down = compression positive,
    the rig's convention), which should start at 0 with zero velocity. ``rate`` [Hz]: samples kept (each the
    mean over its solver steps). Returns dict(t, x, F, F_filtered, F_supports, F_supports_filtered,
    energy_balance_error) with x the clamp deflection about the preload [m], F the actuator force about the
    preload [N] and F_supports the force the spring puts into the frame through its tips about the preload (the
    ``supports`` channel of :mod:`leafspring.fem.rig.cyclic`: the actuator force less the rate of change of the
    spring's momentum, so without the spring's inertia, as the wagon model's k1 needs it); ``*_filtered``: the
    rig's 100 Hz channel (:func:`low_pass`), as :func:`leafspring.fem.rig.cyclic_test` measures them.
    ``horizontal_mass_scale`` and ``step_bound``: as in :func:`leafspring.fem.rig.cyclic.cyclic_test` (at every
    frequency; defaults: off, the element bound); ``rotary_mass_scale``, ``transverse_mass_scale``: the rotary
    inertias' scale and the elements' relative transverse motion's (:func:`leafspring.fem.rig.cyclic.selectively_scaled`;
    defaults: off).
    """
    from leafspring.fem.rig.cyclic import selectively_scaled
    from leafspring.fem.rig.damping import solver_damping
    from leafspring.fem.rig.dynamic_run import preloaded_start, run_in_pieces
    from leafspring.fem.solver.explicit import ExplicitSolver

    settings, P, asm, qs, d_pre, F_pre, st = preloaded_start(spec, None, settings)
    q_rig = st.q if qs.bolted is None else st.q - qs.q_assembled
    model, damping_mass = selectively_scaled(asm.model, horizontal_mass_scale, rotary_mass_scale,
                                             transverse_mass_scale)
    solver = ExplicitSolver(model, contact_omega2=asm.contact_omega2, damping_mass=damping_mass,
                            step_bound=step_bound,
                            **solver_damping(spec, q_rig, asm.model.group, driven=True, beta=settings.beta))
    every = max(1, int(math.ceil(1.0 / (rate * solver.dt))))
    dt = 1.0 / (rate * every)
    n = int(round(duration * rate)) * every

    def drive(t):
        return qs.clamp_uy(d_pre + deflection(t))

    rec = run_in_pieces(solver, st, n, pieces=max(1, int(duration * 10)), mode=0, drive=drive, sample_every=every,
                        dt=dt)
    x = qs.rig_displacement(rec.group_u) - d_pre
    F = -qs.factor * rec.group_force - F_pre
    Fs = qs.factor * rec.support_force - F_pre   # relaxed preload: supports = actuator = F_pre
    return {"t": rec.time, "x": x, "F": F, "F_filtered": low_pass(F, rate), "F_supports": Fs,
            "F_supports_filtered": low_pass(Fs, rate), "rate": rate,
            "energy_balance_error": float(st.energy_balance_error())}
