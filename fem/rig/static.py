"""Quasi-static rig protocols: the static load/unload/reload test with its stiffness summary, and the
quasi-static loop (the static limit of a cyclic test).

Conventions (displacement down positive from the assembled free state, actuator force down positive,
full-spring forces) are those of :mod:`leafspring.fem.rig.quasistatic`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from leafspring.constants import GRAVITY
from leafspring.fem.assembly.assemble import SolverSettings, assemble
from leafspring.fem.solver.explicit import SimulationError
from leafspring.fem.spring import SpringSpec

from .quasistatic import QuasiStatic, assembly_view, preload_to

STATIC_PEAK, STATIC_UNLOAD, STATIC_RELOAD = 1.5, 0.3, 1.0  # x preload: load to, unload to, reload to
STATIC_STEPS = 40  # displacement increments per branch (load; the others in proportion)
TANGENT_WINDOW = 0.05  # tangent stiffness: fit over +-5 % of the preload deflection


@dataclass(frozen=True)
class StaticResult:
    """Static load/unload/reload test: samples and summary (see :func:`static_test`)."""

    displacement: np.ndarray
    force: np.ndarray
    branch: np.ndarray
    summary: dict
    settings: SolverSettings
    spring_hash: str
    stored_energy: np.ndarray = field(repr=False, default=None)
    friction_dissipation: np.ndarray = field(repr=False, default=None)
    assembly: dict = field(repr=False, default=None, compare=False)  # fem.rig.plots.plot_assembly's input


def _branch_to(qs: QuasiStatic, target_force, d_step, sign, xs, fs, bs, es, ds, name, d_limit):
    """Step the clamp by ``sign*d_step`` until the force crosses ``target_force``; the last step lands on it."""
    d = xs[-1]
    while True:
        d_new = d + sign * d_step
        if d_new < 0 or d_new > d_limit:
            raise SimulationError(f"static test: the force {target_force:.6g} N is not reached within "
                                  f"0..{d_limit:.4g} m of clamp travel; check the spring file's preload")
        f_new = qs.move_to(d_new)
        crossed = (f_new - target_force) * sign >= 0
        xs.append(d_new), fs.append(f_new), bs.append(name)
        es.append(qs.stored_energy()), ds.append(qs.friction_dissipation())
        if crossed:  # the branch ends at the first increment that reaches the target force
            return
        d = d_new


def static_test(spec: SpringSpec, settings: SolverSettings | None = None, *, steps: int = STATIC_STEPS,
                progress=None) -> StaticResult:
    """Quasi-static load 0 -> 1.5 preload, unload -> 0.3 preload, reload -> preload.

    Summary (all SI): ``secant_stiffness_N_per_m`` (preload / deflection at the preload on the load branch),
    ``tangent_stiffness_load_N_per_m`` and ``tangent_stiffness_unload_N_per_m`` (slopes of the branches at
    that deflection), ``deflection_at_preload_m``, ``hysteresis_width_N`` (load minus unload force at that
    deflection), ``loop_energy_J`` (area between load and unload branches over the unload range),
    ``friction_dissipation_J``, ``energy_balance_error`` (``|external work - stored - friction loss|`` / external
    work, over the whole path), ``dr_residual_N`` (the stated residual), ``dr_iterations``, mesh counts.
    """
    settings = settings or SolverSettings()
    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    P = spec.preload
    # a first increment sizes the rest: the load-branch stiffness near zero
    xs, fs, bs, es, ds = [0.0], [0.0], ["load"], [0.0], [0.0]
    d1 = 1e-4
    f1 = qs.move_to(d1)
    if not f1 > 0:
        raise SimulationError("static test: the clamp force is not positive after the first increment; "
                              "the spring is not loaded by the clamp (check supports in the spring file)")
    xs.append(d1), fs.append(f1), bs.append("load"), es.append(qs.stored_energy()), ds.append(qs.friction_dissipation())
    k_guess = f1 / d1
    d_peak_guess = STATIC_PEAK * P / k_guess
    d_step = d_peak_guess / steps
    d_limit = 20.0 * d_peak_guess
    _branch_to(qs, STATIC_PEAK * P, d_step, +1, xs, fs, bs, es, ds, "load", d_limit)
    if progress:
        progress(1, 3)
    _branch_to(qs, STATIC_UNLOAD * P, d_step, -1, xs, fs, bs, es, ds, "unload", d_limit)
    if progress:
        progress(2, 3)
    _branch_to(qs, STATIC_RELOAD * P, d_step, +1, xs, fs, bs, es, ds, "reload", d_limit)
    if progress:
        progress(3, 3)
    x, F, br = np.array(xs), np.array(fs), np.array(bs)
    summary = static_summary(x, F, br, P)
    # energy balance over the path: W = int F dx (trapezoid) against stored + dissipated
    W = np.concatenate([[0.0], np.cumsum(0.5 * (F[1:] + F[:-1]) * np.diff(x))])
    E = np.array(es) + np.array(ds)
    scale = max(float(np.max(np.abs(W))), 1e-12)
    summary.update({
        "friction_dissipation_J": float(ds[-1]),
        "external_work_J": float(W[-1]),
        "energy_balance_error": float(np.max(np.abs(W - E)) / scale),
        "dr_residual_N": float(qs.tol),
        "dr_iterations": int(qs.iterations),
        "n_elements": int(asm.mesh.n_elem),
        "element_size_m": float(asm.mesh.element_size),
        "preload_N": float(P),
        "interleaf_preload_N": qs.interleaf_preload,
    })
    if asm.model.contact is not None:
        summary["max_penetration_fraction"] = qs.max_penetration  # the largest along the whole path
    return StaticResult(x, F, br, summary, settings, spec.content_hash(), np.array(es), np.array(ds),
                        assembly=assembly_view(asm, qs))



def _interp_branch(x, F, mask, *, at_force=None, at_x=None):
    """Interpolate a monotonic branch: x where F = at_force, or F where x = at_x."""
    xb, Fb = x[mask], F[mask]
    order = np.argsort(xb)
    xb, Fb = xb[order], Fb[order]
    if at_force is not None:
        return float(np.interp(at_force, Fb, xb))
    return float(np.interp(at_x, xb, Fb))


def _slope(x, F, mask, x0, half_width):
    xb, Fb = x[mask], F[mask]
    sel = np.abs(xb - x0) <= half_width
    if sel.sum() < 2:
        idx = np.argsort(np.abs(xb - x0))[:3]
        sel = np.zeros(len(xb), bool)
        sel[idx] = True
    return float(np.polyfit(xb[sel], Fb[sel], 1)[0])


def static_summary(x, F, branch, preload) -> dict:
    """Stiffness figures of a load/unload/reload curve (definitions in :func:`static_test`)."""
    load, unload = branch == "load", branch == "unload"
    d_p = _interp_branch(x, F, load, at_force=preload)
    F_unload = _interp_branch(x, F, unload, at_x=d_p)
    hw = TANGENT_WINDOW * d_p
    # the unload branch includes the reversal point (the end of the load branch)
    unload_ext = unload.copy()
    unload_ext[np.argmax(load * x)] = True
    xu = x[unload_ext]
    lo, hi = float(np.min(xu)), float(np.max(xu))
    grid = np.linspace(lo, hi, 200)
    Fl = np.interp(grid, *_sorted(x[load], F[load]))
    Fu = np.interp(grid, *_sorted(x[unload_ext], F[unload_ext]))
    return {
        "secant_stiffness_N_per_m": float(preload / d_p),
        "tangent_stiffness_load_N_per_m": _slope(x, F, load, d_p, hw),
        "tangent_stiffness_unload_N_per_m": _slope(x, F, unload, d_p, hw),
        "deflection_at_preload_m": d_p,
        "hysteresis_width_N": float(_interp_branch(x, F, load, at_x=d_p) - F_unload),
        "loop_energy_J": float(np.trapezoid(Fl - Fu, grid)),
    }


def _sorted(x, F):
    o = np.argsort(x)
    return x[o], F[o]


def quasi_static_loop(spec: SpringSpec, amplitude: float, *, preload: float | None = None, cycles: int = 2,
                      steps_per_cycle: int = 80, settings: SolverSettings | None = None):
    """The static counterpart of a cyclic test: preload, then the clamp moved quasi-statically (dynamic
    relaxation at every increment) through x_pre + A sin(phase) for ``cycles`` cycles.

    Returns ``(x, F, metrics)`` of the last cycle, metrics from ``fem.metrics.loops.loop_metrics`` (frequency taken as
    1 Hz for c_eq; S, D and E do not depend on it). The quasi-static limit of :func:`cyclic_test`.
    """
    from leafspring.fem.metrics import loops

    settings = settings or SolverSettings()
    P = spec.preload if preload is None else float(preload)
    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    d_pre, _, _ = preload_to(qs, P)
    phase = 2.0 * np.pi * np.arange(1, cycles * steps_per_cycle + 1) / steps_per_cycle
    xs, Fs = [], []
    for ph in phase:
        d = d_pre + amplitude * np.sin(ph)
        xs.append(d)
        Fs.append(qs.move_to(d))
    x = np.array(xs[-steps_per_cycle:])
    F = np.array(Fs[-steps_per_cycle:])
    return x, F, loops.loop_metrics(x, F, 1.0, mass=P / GRAVITY)
