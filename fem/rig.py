"""Rig test protocols on the FE model: static load/unload, preloaded cyclic, impact.

Conventions of the spring file: displacement = downward motion of the centre clamp
from the (assembled) free state [m]; force = actuator force on the clamp, positive pushing
down [N]. The half model's forces are doubled (symmetry about x = 0); a whole spring
(``fem.fullmesh``) is first bolted together (``fem.bolting``), and every test starts there. Gravity is
left out: the spring's weight (about 30 kg) is 0.5 % of the 6.5 t preload.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from .assemble import Assembly, SolverSettings, assemble, contact_dr_stiffness
from .explicit import (E_CONTACT_N, E_CONTACT_T, E_EXTERNAL, E_FRICTION, E_MAX, E_STRAIN, ExplicitSolver, SimulationError, State,
                       dr_masses, relax)
from .spring import SpringSpec

log = logging.getLogger(__name__)

__all__ = ["SolverSettings", "StaticResult", "static_test", "QuasiStatic"]

STATIC_PEAK, STATIC_UNLOAD, STATIC_RELOAD = 1.5, 0.3, 1.0  # x preload: load to, unload to, reload to
STATIC_STEPS = 40  # displacement increments per branch (load; the others in proportion)
TANGENT_WINDOW = 0.05  # tangent stiffness: fit over +-5 % of the preload deflection


class QuasiStatic:
    """Displacement-controlled quasi-static path by dynamic relaxation (same kernels as the explicit run).

    Each increment is relaxed until the largest out-of-balance force at the free DOFs is below
    ``settings.dr_tol x preload`` (the stated residual). Friction is path dependent: the contact
    history carries over from increment to increment.
    """

    def __init__(self, asm: Assembly):
        self.asm = asm
        self.solver = ExplicitSolver(asm.model, contact_omega2=asm.contact_omega2)
        self._contact_k = contact_dr_stiffness(asm)
        self.state = State.zero(asm.model)
        self.tol = asm.settings.dr_tol * asm.spec.preload
        self.iterations = 0
        self.max_penetration = 0.0  # largest penetration / local thickness along the path
        self.factor = asm.mesh.symmetry_factor  # full-spring / model forces (2: half model)
        # the assembly step (a whole spring: the bolt closes the leaves, fem.bolting); the half model's
        # free state is its bolted state (concentric leaves, zero-gap liners: no nip)
        self.bolted = None
        self.u_ref = 0.0  # clamp uy of the assembled free state: the zero of the rig displacement
        self._e0 = self._f0 = 0.0
        if asm.mesh.full is not None:
            from .bolting import bolt

            self.bolted = bolt(asm, self.solver, self.state, self.tol, self._contact_k)
            self.iterations += self.bolted.iterations
            self.u_ref = self.bolted.u_ref
            self._e0, self._f0 = self.bolted.stored_energy, self.bolted.friction_dissipation

    @property
    def interleaf_preload(self) -> list:
        """Contact normal force of the assembled spring per interface (leaf k on the one below) [N]."""
        if self.bolted is None:
            return [0.0] * (self.asm.spec.n_leaves - 1)
        return list(self.bolted.interleaf_preload_N)

    @property
    def q_assembled(self):
        """Displacements of the assembled free state (3n,) [m, rad] (zeros for the half model)."""
        return np.zeros(self.asm.model.n_dof) if self.bolted is None else self.bolted.q

    def clamp_uy(self, d):
        """Clamp uy [m] at rig displacement ``d`` (down positive) from the assembled free state."""
        return -d if self.u_ref == 0.0 else self.u_ref - d

    def rig_displacement(self, uy):
        """Rig displacement (down positive) [m] of clamp uy values ``uy`` [m]."""
        return -uy if self.u_ref == 0.0 else self.u_ref - uy

    def displacement(self) -> float:
        return float(self.rig_displacement(self.state.q[self.asm.model.group[0]]))

    def move_to(self, d: float) -> float:
        """Relax at clamp displacement ``d`` (down positive) [m]; returns the rig force [N]."""
        # masses refreshed from the current geometry at every increment (the leaves turn as they bend)
        mass = dr_masses(self.asm.model, self._contact_k, q=self.state.q)
        self.iterations += relax(self.solver, self.state, mode=0, drive_value=self.clamp_uy(d), tol=self.tol,
                                 mass=mass)
        if self.asm.model.contact is not None:
            self.max_penetration = max(self.max_penetration, _penetration(self.asm, self.state))
        return self.force()

    def force(self) -> float:
        """Actuator force of the relaxed state (full spring, down positive) [N]."""
        # at convergence the solver's last net force (elastic + contact, no damping) at the clamp DOFs is
        # the structure's push on the clamp; the actuator balances it (x2 for the half model)
        return self.factor * float(np.sum(self.solver.last_net_force[self.asm.model.group]))

    def stored_energy(self) -> float:
        """Strain + stored contact energy of the full spring [J], from the assembled free state."""
        e = self.state.energy
        return self.factor * float(e[E_STRAIN] + e[E_CONTACT_N] + e[E_CONTACT_T]) - self._e0

    def friction_dissipation(self) -> float:
        """Friction dissipation of the full spring since the assembled free state [J]."""
        return self.factor * float(self.state.energy[E_FRICTION]) - self._f0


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
    assembly: dict = field(repr=False, default=None, compare=False)  # fem.plots.plot_assembly's input


def _branch_to(qs: QuasiStatic, target_force, d_step, sign, xs, fs, bs, es, ds, name, d_limit):
    """Step the clamp by ``sign*d_step`` until the force crosses ``target_force``; the last step lands on it."""
    f_prev = fs[-1]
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
        d, f_prev = d_new, f_new


def static_test(spec: SpringSpec, settings: SolverSettings | None = None, *, steps: int = STATIC_STEPS,
                progress=None) -> StaticResult:
    """Quasi-static load 0 -> 1.5 preload, unload -> 0.3 preload, reload -> preload.

    Summary (all SI): ``secant_stiffness_N_per_m`` (preload / deflection at the preload on the load branch),
    ``tangent_stiffness_load_N_per_m`` and ``tangent_stiffness_unload_N_per_m`` (slopes of the branches at
    that deflection), ``deflection_at_preload_m``, ``hysteresis_width_N`` (load minus unload force at that
    deflection), ``loop_energy_J`` (area between load and unload branches over the unload range),
    ``friction_dissipation_J``, ``energy_balance_error`` (|external work - stored - friction loss| / external
    work, over the whole path), ``dr_residual_N`` (the stated residual), ``dr_iterations``, mesh counts.
    """
    settings = settings or SolverSettings()
    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    P = spec.preload
    # a first increment sizes the rest: the load-branch stiffness near zero
    k_guess = None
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
                        assembly=_assembly_view(asm, qs))


def _assembly_view(asm, qs):
    """What the assembly plot needs: the mesh, the assembled displacements, the interface forces."""
    view = {"mesh": asm.mesh, "q": qs.q_assembled, "interleaf_preload_N": qs.interleaf_preload}
    if qs.bolted is not None:
        view.update(points=qs.bolted.contact_points, point_forces=qs.bolted.contact_forces)
    return view


def _penetration(asm, state) -> float:
    cs = state.contact
    gap = np.where(np.isfinite(cs.gap), cs.gap, np.inf)
    h = asm.mesh.node_thickness[asm.model.contact.sp_node]
    pen = np.clip(-gap, 0.0, None) / h
    return float(np.max(pen)) if len(pen) else 0.0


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


G_STANDARD = 9.80665  # [m/s^2] m = preload / g in the damping ratio (paper eq. 9)
SAMPLES_PER_CYCLE = 400  # recorded samples per excitation period (each the mean over its steps)
PRELOAD_TOL = 0.002  # the held preload is reached within this fraction


def _check_preload(P: float) -> None:
    if not (math.isfinite(P) and P > 0):
        raise ValueError(f"preload = {P!r} N must be a positive force (e.g. 29420)")


def _preload(qs: QuasiStatic, P: float):
    """Load the clamp quasi-statically (monotonic, displacement control) until the force is P (within PRELOAD_TOL).

    Returns (d_pre, F_pre, W_pre) with W_pre the external work of the path [J].
    """
    d, F, W = 0.0, 0.0, 0.0
    d_try = 1e-4
    F_try = qs.move_to(d_try)
    W += 0.5 * F_try * d_try
    d, F = d_try, F_try
    k = F / d
    for _ in range(200):
        if abs(F - P) <= PRELOAD_TOL * P:
            return d, F, W
        step = (P - F) / k
        if step > 0:
            step = min(step, 0.1 * P / k) if F < 0.8 * P else step * 0.98  # approach from below
        d_new = d + step
        F_new = qs.move_to(d_new)
        W += 0.5 * (F + F_new) * (d_new - d)
        if d_new != d:
            k = max((F_new - F) / (d_new - d), 0.1 * k)
        d, F = d_new, F_new
    raise SimulationError(f"preload {P:.6g} N not reached (force {F:.6g} N at {d:.6g} m)")


@dataclass(frozen=True)
class CyclicResult:
    """Preloaded cyclic test: full record (preload hold and transient included) and summary."""

    time: np.ndarray
    displacement: np.ndarray
    force: np.ndarray
    cycle_start: np.ndarray  # [s] start time of each recorded cycle
    summary: dict
    cycles: list
    assembly: dict = field(repr=False, default=None, compare=False)  # fem.plots.plot_assembly's input


def _dynamic_start(asm, qs, W_pre):
    """Turn the relaxed preload state into the initial state of a dynamic run (real masses)."""
    st = qs.state
    st.v[:] = 0.0
    # relax() credited the quasi-static path's work (stored + dissipated) to the external work, so the
    # energy balance carries over into the dynamic run

    st.t = 0.0
    return st


def cyclic_test(spec: SpringSpec, amplitude: float, frequency: float, *, preload: float | None = None,
                max_cycles: int = 6, min_cycles: int = 3, settings: SolverSettings | None = None,
                progress=None, frames=None, force_cutoff: float | None = None) -> CyclicResult:
    """Preload quasi-statically, then x(t) = x_pre + A sin(2 pi f t) (paper eq. 1) until the loop is steady.

    The first period is a run-in: the amplitude rises smoothly from 0 (see ``drive``); it counts as a cycle.

    Steady: the cycle-to-cycle change of S and D below 1 % (``fem.loops.is_steady``), at least
    ``min_cycles`` cycles, at most ``max_cycles``. The summary holds the loop metrics of the last cycle
    (``fem.loops.loop_metrics``: S = F0/x0 paper eq. 2, D = E/(F0 x0) eq. 3 after Berg 1998, loss factor
    D/pi, c_eq = E/(pi omega x0^2), xi of eq. 9 with m = preload/g), ``energy_balance_error``, ``cycles``,
    ``steady``, ``cycle_scatter`` (``fem.loops.cycle_scatter`` of the last two cycles), the preload
    displacement and the time step.
    ``frames`` (optional callable(t, q)) receives the state about 50 times per cycle (VTK export).
    The loop metrics are taken on the force low-passed at ``force_cutoff`` [Hz] (default
    ``fem.loops.FORCE_CUTOFF``, the rig's force channel filter; see ``fem.loops``); the summary also gives the
    unfiltered ``stiffness_unfiltered_N_per_m`` of the last cycle. The records hold the unfiltered force.
    """
    from . import loops

    force_cutoff = loops.FORCE_CUTOFF if force_cutoff is None else float(force_cutoff)

    if not (amplitude > 0 and math.isfinite(amplitude)):
        raise ValueError(f"amplitude = {amplitude!r} m must be a positive length (e.g. 0.010)")
    if not (frequency > 0 and math.isfinite(frequency)):
        raise ValueError(f"frequency = {frequency!r} Hz must be positive (e.g. 5.0)")
    if int(max_cycles) < 1:
        raise ValueError(f"max_cycles = {max_cycles!r}: at least 1 cycle is needed")
    settings = settings or SolverSettings()
    P = spec.preload if preload is None else float(preload)
    _check_preload(P)
    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    d_pre, F_pre, W_pre = _preload(qs, P)
    if amplitude >= d_pre:
        raise ValueError(f"amplitude {amplitude} m is not below the preload deflection {d_pre:.4g} m: the "
                         f"clamp would lift off the spring; lower the amplitude or raise the preload")
    st = _dynamic_start(asm, qs, W_pre)
    from .damping import solver_damping

    # the rig's imposed motion is measured from the assembled free state
    q_rig = st.q if qs.bolted is None else st.q - qs.q_assembled
    solver = ExplicitSolver(asm.model, contact_omega2=asm.contact_omega2,
                            **solver_damping(spec, q_rig, asm.model.group, driven=True, beta=settings.beta))
    dt = solver.dt
    period = 1.0 / frequency
    n_cycle = int(math.ceil(period / dt))
    dt = period / n_cycle  # an integer number of steps per cycle (below the stable step)
    sample_every = max(1, n_cycle // SAMPLES_PER_CYCLE)
    n_cycle -= n_cycle % sample_every
    dt = period / n_cycle
    w = 2.0 * math.pi * frequency
    def drive(t):
        """Clamp uy (down is negative y): x_pre + A e(t) sin(w t), the envelope e rising smoothly from 0 to 1
        over the first period (e = (1 - cos(pi t / T)) / 2), so the clamp starts from rest instead of with a
        velocity jump A w that would ring the leaves' bending modes."""
        e = np.where(t < period, 0.5 * (1.0 - np.cos(np.pi * t / period)), 1.0)
        return qs.clamp_uy(d_pre + amplitude * e * np.sin(w * t))

    m_ref = P / G_STANDARD
    ts, xs, Fs, starts, metrics = [], [], [], [], []
    steady = False
    balance = friction = math.nan

    def result():
        summary = metrics[-1].as_dict()
        raw = loops.loop_metrics(xs[-1], Fs[-1], frequency)
        summary["stiffness_unfiltered_N_per_m"] = raw.stiffness
        summary["force_cutoff_Hz"] = force_cutoff
        summary.update({
            "commanded_amplitude_m": float(amplitude), "frequency_Hz": float(frequency), "preload_N": float(P),
            "preload_displacement_m": float(d_pre), "energy_balance_error": balance,
            "cycles": len(metrics), "steady": bool(steady), "cycle_scatter": loops.cycle_scatter(metrics),
            "time_step_s": float(dt),
            "n_elements": int(asm.mesh.n_elem), "friction_dissipation_J": friction,
            "structural_damping_ratio": float(spec.damping_ratio),
            "structural_damping_frequency_Hz": float(spec.damping_frequency),
            "structural_damping_upper_frequency_Hz": float(spec.damping_upper_frequency),
            "interleaf_preload_N": qs.interleaf_preload,
        })
        return CyclicResult(np.concatenate(ts), np.concatenate(xs), np.concatenate(Fs), np.array(starts), summary,
                            [m.as_dict() for m in metrics], assembly=_assembly_view(asm, qs))

    for c in range(max_cycles):
        try:
            # always in the same pieces, with or without frames: identical arithmetic, identical results
            t_start = st.t
            rec = _run_with_frames(solver, st, n_cycle, drive, sample_every, dt, frames)
        except SimulationError as exc:
            if not metrics:
                raise
            raise CyclicRunError(f"cycle {c + 1}: {exc}", result()) from exc
        starts.append(t_start)
        x = qs.rig_displacement(rec.group_u)
        F = -qs.factor * rec.group_force
        ts.append(rec.time), xs.append(x), Fs.append(F)
        metrics.append(loops.loop_metrics(x, F, frequency, mass=m_ref, force_cutoff=force_cutoff))
        balance, friction = float(st.energy_balance_error()), qs.factor * float(st.energy[E_FRICTION])
        if progress:
            progress(c + 1, max_cycles)
        if c + 1 >= min_cycles and loops.is_steady(metrics):
            steady = True
            break
    return result()


class CyclicRunError(SimulationError):
    """A cyclic test failed after some cycles finished; ``partial`` is the :class:`CyclicResult` of
    those cycles (``summary["steady"]`` False unless they were already steady)."""

    def __init__(self, message, partial):
        super().__init__(message)
        self.partial = partial


def _run_with_frames(solver, st, n_steps, drive, sample_every, dt, frames, per_cycle=50):
    """Run in pieces, handing the state to ``frames`` (if given) between them; returns one merged Record.

    The pieces do not depend on ``frames``, so a run with a VTK export is bit for bit the run without."""
    from .explicit import Record

    piece = max(sample_every, (n_steps // per_cycle) // sample_every * sample_every)
    recs = []
    done = 0
    while done < n_steps:
        k = min(piece, n_steps - done)
        rec, _ = solver.run(st, k, mode=0, drive=drive, sample_every=sample_every, dt=dt)
        recs.append(rec)
        done += k
        if frames is not None:
            frames(st.t, st.q)
    return Record(*(np.concatenate([getattr(r, f) for r in recs]) for f in ("time", "group_u", "group_force", "group_acc")),
                  dt=dt, n_steps=done, energy_balance_error=recs[-1].energy_balance_error)


def cyclic_point(spring_toml_text: str, amplitude: float, frequency: float, *, element_size: float | None = None,
                 max_cycles: int | None = None, **settings_kw) -> dict:
    """One grid point of a sweep: the cyclic test's summary as a plain dict (picklable entry point).

    ``max_cycles`` None: the limit of ``fem.damping.cycle_limit`` (enough cycles for the start transient to
    ring down at the spring's structural damping and this frequency); the run stops earlier once steady.
    """
    from .damping import cycle_limit
    from .spring import loads_spring

    spec = loads_spring(spring_toml_text, source="<sweep spring>")
    if max_cycles is None:
        max_cycles = cycle_limit(spec, frequency)
    kw = dict(settings_kw)
    if element_size is not None:
        kw["element_size"] = element_size
    r = cyclic_test(spec, amplitude, frequency, max_cycles=max_cycles, settings=SolverSettings(**kw))
    return r.summary


HAMMER_PEAK = 5000.0  # [N] half-sine hammer pulse peak force (a hand sledge on a 6 t spring)
HAMMER_DURATION = 1.0e-3  # [s] pulse length (steel tip on a steel clamp)
IMPACT_RECORD = 0.25  # [s] recorded after the blow


@dataclass(frozen=True)
class ImpactResult:
    time: np.ndarray
    acceleration: np.ndarray  # clamp acceleration, positive down [m/s^2]
    hammer_force: np.ndarray  # [N]
    summary: dict
    assembly: dict = field(repr=False, default=None, compare=False)  # fem.plots.plot_assembly's input


def impact_test(spec: SpringSpec, preload: float | None = None, *, settings: SolverSettings | None = None,
                hammer_peak: float = HAMMER_PEAK, hammer_duration: float = HAMMER_DURATION,
                duration: float = IMPACT_RECORD, fixture_mass: float = 0.0, frames=None) -> ImpactResult:
    """Hold the preload (force control), strike the clamp with a half-sine pulse, record the clamp acceleration.

    The clamp is a free rigid body carrying the spring inside the clamp plus ``fixture_mass`` [kg] (load cell,
    jack head); the preload is a constant force (an ideal hydraulic jack). Identified from the free decay
    after the pulse (``identify_decay``): ``natural_frequency_Hz`` and ``damping_ratio``.
    """
    from dataclasses import replace as dc_replace

    settings = settings or SolverSettings()
    P = spec.preload if preload is None else float(preload)
    _check_preload(P)
    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    d_pre, F_pre, W_pre = _preload(qs, P)
    per_model = 0.5 if qs.factor == 2.0 else 1.0 / qs.factor  # the model's share of a full-spring quantity
    model = dc_replace(asm.model, group_mass=asm.model.group_mass + per_model * fixture_mass)
    st = _dynamic_start(asm, qs, W_pre)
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
    recs = []
    done, piece = 0, max(sample_every, n // 200 // sample_every * sample_every)
    while done < n:
        k = min(piece, n - done)
        r, _ = solver.run(st, k, mode=1, drive=drive, sample_every=sample_every)
        recs.append(r)
        done += k
        if frames is not None:
            frames(st.t, st.q)
    rec = type(recs[0])(*(np.concatenate([getattr(r, f) for r in recs]) for f in
                          ("time", "group_u", "group_force", "group_acc")), dt=dt, n_steps=done,
                        energy_balance_error=recs[-1].energy_balance_error)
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
    return ImpactResult(t, acc, hammer(t), summary, assembly=_assembly_view(asm, qs))


IDENT_SKIP_PEAKS = 2  # the filter's response to the blow distorts the first peaks
IDENT_MIN_FREQUENCY = 10.0  # [Hz] below this 1/f^2 weighting of leakage and drift dominates a 0.25 s record


def identify_decay(t, a, t_start=0.0):
    """Natural frequency [Hz] and damping ratio of the clamp's free decay.

    The clamp acceleration carries the spring-on-clamp mode and, stronger in acceleration (weighted by
    omega^2), the leaves' own bending modes. The natural frequency is therefore taken where the clamp
    *displacement* spectrum |A(f)| / (2 pi f)^2 peaks (above IDENT_MIN_FREQUENCY; parabolic interpolation of
    the peak) to pick the band, then refined from the spacing of the filtered peaks; the damping ratio from the acceleration low-passed above it
    (4th-order Butterworth at 2 f_n, zero phase; a band-pass rings too long for a short record): a damped sine A exp(-sigma t) cos(omega_d t + phi) fitted by
    least squares over up to 12 periods, starting IDENT_SKIP_PEAKS peaks after the largest (start values
    from the peaks' envelope and spacing); xi = sigma / sqrt(sigma^2 + omega_d^2), f_n = omega_d / (2 pi
    sqrt(1 - xi^2)) (e.g. Inman, *Engineering Vibration*, sec. 1.6). With Coulomb friction the decay is not exponential; xi is then an equivalent value.
    """
    from scipy.optimize import curve_fit
    from scipy.signal import butter, detrend, find_peaks, sosfiltfilt

    sel = t >= t_start
    t, a = t[sel], detrend(a[sel])
    if len(t) < 64:
        return float("nan"), float("nan")
    dt = float(np.median(np.diff(t)))
    n = len(a)
    spec = np.abs(np.fft.rfft(a * np.hanning(n), n=4 * n))
    freqs = np.fft.rfftfreq(4 * n, dt)
    with np.errstate(divide="ignore"):
        disp = np.where(freqs >= IDENT_MIN_FREQUENCY, spec / (2 * np.pi * np.maximum(freqs, 1e-12)) ** 2, 0.0)
    k = int(np.argmax(disp))
    shift = 0.0
    if 1 <= k < len(disp) - 1 and np.all(disp[k - 1:k + 2] > 0):
        y0, y1, y2 = np.log(disp[k - 1:k + 2])
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
    fn = float((k + shift) * (freqs[1] - freqs[0]))
    if disp[k - 1] == 0.0 or fn * (t[-1] - t[0]) < 3.0:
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


def quasi_static_loop(spec: SpringSpec, amplitude: float, *, preload: float | None = None, cycles: int = 2,
                      steps_per_cycle: int = 80, settings: SolverSettings | None = None):
    """The static counterpart of a cyclic test: preload, then the clamp moved quasi-statically (dynamic
    relaxation at every increment) through x_pre + A sin(phase) for ``cycles`` cycles.

    Returns ``(x, F, metrics)`` of the last cycle, metrics from ``fem.loops.loop_metrics`` (frequency taken as
    1 Hz for c_eq; S, D and E do not depend on it). The quasi-static limit of :func:`cyclic_test`.
    """
    from . import loops

    settings = settings or SolverSettings()
    P = spec.preload if preload is None else float(preload)
    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    d_pre, _, _ = _preload(qs, P)
    phase = 2.0 * np.pi * np.arange(1, cycles * steps_per_cycle + 1) / steps_per_cycle
    xs, Fs = [], []
    for ph in phase:
        d = d_pre + amplitude * np.sin(ph)
        xs.append(d)
        Fs.append(qs.move_to(d))
    x = np.array(xs[-steps_per_cycle:])
    F = np.array(Fs[-steps_per_cycle:])
    return x, F, loops.loop_metrics(x, F, 1.0, mass=P / G_STANDARD)
