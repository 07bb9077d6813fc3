"""The preloaded cyclic rig test (paper eq. 1) until the loop is steady, and its force channels.

Conventions (displacement down positive from the assembled free state, actuator force down positive,
full-spring forces) are those of :mod:`leafspring.fem.rig.quasistatic`.

Force channels (:data:`FORCE_CHANNELS`): which force the loop is evaluated on.

* ``actuator`` (the default): the force the actuator puts on the clamp. It carries the inertia of everything
  the clamp moves: the clamp, the spring inside it, and the share of the leaves that follows the clamp.
* ``supports``: the vertical force the spring puts into the frame through its tips (rollers, pins, shackle
  pins): the reaction at the fixed vertical DOFs, minus the net force there. The two differ by the rate of
  change of the spring's vertical momentum (actuator - supports = dP/dt; equal in a relaxed state).
* ``compensated``: the actuator force less the clamp-side mass times the clamp acceleration, as a rig
  compensates the moving mass ahead of its load cell: F_act - m_c a_clamp. The clamp-side mass m_c is the
  kinetic-energy equivalent mass of the spring moving in its preload deflection shape phi (the rig's
  imposed motion per unit clamp displacement, ``fem.rig.damping.rig_reference``: 1 on the clamp, 0 at the
  supports), from the model's lumped masses: m_c = m_clamp + sum_i m_i phi_i^2 (all DOFs, full spring;
  :func:`clamp_side_mass`). A spring moving in that shape at clamp acceleration a has actuator force
  F_elastic + m_c a by Lagrange's equations, so the compensated channel removes its inertia exactly as far
  as the motion is that shape.

All three are recorded on every cyclic run (one FE run serves all); the channel chosen decides which force
the summary's top-level metrics, the record and the plot hold. Steadiness is judged on the actuator force
(the rig's controlled channel) whichever is chosen, so the same cycles are run for every channel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from leafspring.constants import GRAVITY
from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.solver.explicit import E_FRICTION, ExplicitSolver, SimulationError
from leafspring.fem.spring import SpringSpec

from .dynamic_run import preloaded_start, run_in_pieces
from .quasistatic import assembly_view

FORCE_CHANNELS = ("actuator", "supports", "compensated")  # see the module docstring; the first is the default
SAMPLES_PER_CYCLE = 400  # recorded samples per excitation period (each the mean over its steps)
FRAMES_PER_CYCLE = 50  # the run goes in this many pieces per cycle (a VTK frame after each, if asked)


@dataclass(frozen=True)
class CyclicResult:
    """Preloaded cyclic test: full record (preload hold and transient included) and summary."""

    time: np.ndarray
    displacement: np.ndarray
    force: np.ndarray
    cycle_start: np.ndarray  # [s] start time of each recorded cycle
    summary: dict
    cycles: list
    assembly: dict = field(repr=False, default=None, compare=False)  # fem.rig.plots.plot_assembly's input
    # every channel's force [N] (down positive, full spring) and the clamp acceleration [m/s^2] (down positive);
    # ``force`` is the channel of summary["force_channel"]
    channel_forces: dict = field(repr=False, default=None, compare=False)
    clamp_acceleration: np.ndarray = field(repr=False, default=None, compare=False)
    continuation: "Continuation | None" = field(repr=False, default=None, compare=False)  # with hand_over


def check_force_channel(force_channel: str) -> str:
    """``force_channel`` if it is one of :data:`FORCE_CHANNELS`, else ``ValueError`` naming them."""
    if force_channel not in FORCE_CHANNELS:
        raise ValueError(f"force channel {force_channel!r}: choose one of {', '.join(FORCE_CHANNELS)}")
    return force_channel


def clamp_side_mass(model, phi: np.ndarray) -> float:
    """Clamp-side mass of the model [kg]: m_clamp + sum_i m_i phi_i^2 (see the module docstring).

    ``model`` a :class:`~leafspring.fem.solver.model.Model`; ``phi`` (3n,) its motion per unit clamp displacement
    (1 on the clamp DOFs). Per model (the half model's value is half the spring's)."""
    phi = np.asarray(phi, dtype=float)
    return float(model.group_mass + np.sum(model.mass * phi * phi))


def cyclic_test(spec: SpringSpec, amplitude: float, frequency: float, *, preload: float | None = None,
                max_cycles: int = 6, min_cycles: int = 3, settings: SolverSettings | None = None,
                progress=None, frames=None, force_cutoff: float | None = None,
                force_channel: str = "actuator", mass_scaling_frequency: float | None = None,
                mass_scale_max: float | None = None, horizontal_mass_scale: float = 1.0,
                horizontal_scaling_frequency: float | None = None, step_bound: str = "element",
                start: "Continuation | None" = None, hand_over: bool = False, rotary_mass_scale: float = 1.0,
                transverse_mass_scale: float = 0.0) -> CyclicResult:
    """Preload quasi-statically, then x(t) = x_pre + A sin(2 pi f t) (paper eq. 1) until the loop is steady.

    The first period is a run-in: the amplitude rises smoothly from 0 (see ``drive``); it counts as a cycle.

    Steady: the cycle-to-cycle change of S and D below 1 % (``fem.metrics.loops.is_steady``), at least
    ``min_cycles`` cycles, at most ``max_cycles``. The summary holds the loop metrics of the last cycle
    (``fem.metrics.loops.loop_metrics``: S = F0/x0 paper eq. 2, D = E/(F0 x0) eq. 3 after Berg 1998, loss factor
    D/pi, c_eq = E/(pi omega x0^2), xi of eq. 9 with m = preload/g), ``energy_balance_error``, ``cycles``,
    ``steady``, ``cycle_scatter`` (``fem.metrics.loops.cycle_scatter`` of the last two cycles), the preload
    displacement and the time step.
    ``frames`` (optional callable(t, q)) receives the state about 50 times per cycle (VTK export).
    The loop metrics are taken on the force low-passed at ``force_cutoff`` [Hz] (default
    ``fem.metrics.loops.FORCE_CUTOFF``, the rig's force channel filter; see ``fem.metrics.loops``); the summary also gives the
    unfiltered ``stiffness_unfiltered_N_per_m`` of the last cycle. The records hold the unfiltered force.

    ``force_channel`` (:data:`FORCE_CHANNELS`, see the module docstring) is the force the summary's loop
    metrics and the record's ``force`` hold; ``summary["channels"]`` gives the last cycle's metrics of every
    channel (plus its ``cycle_scatter`` and ``stiffness_unfiltered_N_per_m``), ``summary["force_channel"]``
    the one chosen and ``summary["clamp_side_mass_kg"]`` the compensated channel's mass (full spring).

    ``horizontal_mass_scale`` (>= 1; 1: off) multiplies the lumped masses of every horizontal (ux) DOF: a
    selective mass scaling of the leaves' axial inertia, whose modes (several kHz) set the explicit step, while
    the vertical masses and rotary inertias that carry the spring's bending stay physical (the damping forces
    stay those of the physical masses); with ``horizontal_scaling_frequency`` [Hz] only at frequencies up to it
    (None: at every frequency); ``rotary_mass_scale`` (>= 1; 1: off) and ``transverse_mass_scale`` (>= 0; 0: off)
    raise the rotary inertias and the elements' relative transverse motion's at the same frequencies
    (:func:`selectively_scaled`, the FE spring's fast settings), the vertical masses and momentum left physical.
    ``step_bound``: the stable-step estimate
    (:class:`~leafspring.fem.solver.explicit.ExplicitSolver`; ``"assembled"``: the assembled mesh's, tighter than the
    default ``"element"`` bound). The summary records both, and ``horizontal_inertia_bound_fraction``: the
    stiffness the scaled horizontal inertia would add were the spring moving in its preload deflection shape,
    (s - 1) m_x (2 pi f)^2 / S, m_x = sum over the ux DOFs of m_i phi_i^2 (see :func:`clamp_side_mass`); with the
    rotary or transverse scaling also ``selective_inertia_bound_fraction``, the same for all three scalings:
    phi.(M_scaled - M).phi (2 pi f)^2 / S.

    Continuation (a sweep's points of one amplitude, one after another): ``hand_over`` ends the run at the top
    of the stroke (x_pre + A, where the clamp is at rest) and puts that state in ``result.continuation`` (a
    :class:`Continuation`): after the last cycle a point started from the preload runs a quarter period more,
    to the top (not part of its cycles). ``start`` (such a state, of the same spring, preload, settings and
    amplitude) starts the run there instead of from the preload: x = x_pre + A cos(2 pi f t') from the top, with
    no run-in (the friction state is that of the loop before), so its first cycle counts and ``min_cycles`` is
    one less; it ends at the top again. Its energy bookkeeping carries on from the state it starts from.
    """
    from leafspring.fem.metrics import loops

    force_cutoff = loops.FORCE_CUTOFF if force_cutoff is None else float(force_cutoff)
    check_force_channel(force_channel)

    if not (amplitude > 0 and math.isfinite(amplitude)):
        raise ValueError(f"amplitude = {float(amplitude)!r} m must be a positive length (e.g. 0.010)")
    if not (frequency > 0 and math.isfinite(frequency)):
        raise ValueError(f"frequency = {float(frequency)!r} Hz must be positive (e.g. 5.0)")
    if int(max_cycles) < 1:
        raise ValueError(f"max_cycles = {max_cycles!r}: at least 1 cycle is needed")
    check_horizontal_mass_scale(horizontal_mass_scale)  # before the preload's work
    check_selective_scales(rotary_mass_scale, transverse_mass_scale)
    settings, P, asm, qs, d_pre, _, st = preloaded_start(spec, preload, settings)
    # the rig's imposed motion is measured from the assembled free state, in the preload's deflection shape
    # (a continued point too: its damping reference and clamp-side mass are those of a point from the preload)
    q_rig = st.q if qs.bolted is None else st.q - qs.q_assembled
    if start is not None:
        st = start.state_for(asm, amplitude)
        min_cycles = max(1, int(min_cycles) - 1)  # no run-in cycle
    if amplitude >= d_pre:
        raise ValueError(f"amplitude {amplitude:g} m (SI units: metres; {amplitude:g} mm is {amplitude / 1e3:g}) "
                         f"is not below the preload deflection {d_pre:.4g} m: the clamp would lift off the "
                         f"spring; lower the amplitude or raise the preload")
    from .damping import rig_reference, solver_damping

    M = mass_scale(frequency, mass_scaling_frequency, mass_scale_max)
    model, omega2, damping = _mass_scaled(asm.model, asm.contact_omega2,
                                          solver_damping(spec, q_rig, asm.model.group, driven=True,
                                                         beta=settings.beta), M)
    if horizontal_scaling_frequency is not None and frequency > horizontal_scaling_frequency:
        horizontal_mass_scale, rotary_mass_scale, transverse_mass_scale = 1.0, 1.0, 0.0
    unscaled = model
    model, damping_mass = selectively_scaled(model, horizontal_mass_scale, rotary_mass_scale, transverse_mass_scale)
    solver = ExplicitSolver(model, contact_omega2=omega2, damping_mass=damping_mass, step_bound=step_bound,
                            **damping)
    if start is not None:
        solver._d_f[:] = start.d_f  # the low-passed damping's filter state carries on too
    t_begin = st.t
    phi = rig_reference(q_rig, asm.model.group, driven=True)
    m_clamp = qs.factor * clamp_side_mass(asm.model, phi)
    inertia_bound = (M - 1.0) * m_clamp * (2.0 * math.pi * frequency) ** 2
    m_x = qs.factor * float(np.sum(asm.model.mass[0::3] * phi[0::3] ** 2))
    horizontal_bound = M * (horizontal_mass_scale - 1.0) * m_x * (2.0 * math.pi * frequency) ** 2
    selective_bound = None
    if rotary_mass_scale != 1.0 or transverse_mass_scale != 0.0:
        from leafspring.fem.solver.model import mass_matrix

        selective_bound = (qs.factor * float(phi @ (mass_matrix(model) - mass_matrix(unscaled)) @ phi)
                           * (2.0 * math.pi * frequency) ** 2)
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
        velocity jump A w that would ring the leaves' bending modes. Continued (``start``): x_pre + A cos(w t')
        from the top, t' = t - t_begin, at rest there as the state it starts from."""
        if start is not None:
            return qs.clamp_uy(d_pre + amplitude * np.cos(w * (t - t_begin)))
        e = np.where(t < period, 0.5 * (1.0 - np.cos(np.pi * t / period)), 1.0)
        return qs.clamp_uy(d_pre + amplitude * e * np.sin(w * t))

    m_ref = P / GRAVITY
    ts, xs, starts, metrics = [], [], [], []
    forces = {c: [] for c in FORCE_CHANNELS}
    by_channel = {c: [] for c in FORCE_CHANNELS}
    accs = []
    steady = False
    balance = friction = math.nan
    handed = None

    def channel_summary(c):
        out = by_channel[c][-1].as_dict()
        out["stiffness_unfiltered_N_per_m"] = loops.loop_metrics(xs[-1], forces[c][-1], frequency).stiffness
        out["cycle_scatter"] = loops.cycle_scatter(by_channel[c])
        return out

    def result():
        summary = by_channel[force_channel][-1].as_dict()
        raw = loops.loop_metrics(xs[-1], forces[force_channel][-1], frequency)
        summary["stiffness_unfiltered_N_per_m"] = raw.stiffness
        summary["force_cutoff_Hz"] = force_cutoff
        summary.update({
            "commanded_amplitude_m": float(amplitude), "frequency_Hz": float(frequency), "preload_N": float(P),
            "preload_displacement_m": float(d_pre), "energy_balance_error": balance,
            "cycles": len(metrics), "steady": bool(steady),
            "cycle_scatter": loops.cycle_scatter(by_channel[force_channel]),
            "time_step_s": float(dt),
            "n_elements": int(asm.mesh.n_elem), "friction_dissipation_J": friction,
            "structural_damping_ratio": float(spec.damping_ratio),
            "structural_damping_frequency_Hz": float(spec.damping_frequency),
            "structural_damping_upper_frequency_Hz": float(spec.damping_upper_frequency),
            "interleaf_preload_N": qs.interleaf_preload,
            "force_channel": force_channel, "clamp_side_mass_kg": m_clamp,
            "mass_scale": M, "inertia_bound_N_per_m": inertia_bound,
            "inertia_bound_fraction": inertia_bound / summary["stiffness_N_per_m"],
            "horizontal_mass_scale": float(horizontal_mass_scale), "step_bound": step_bound,
            "horizontal_inertia_bound_fraction": horizontal_bound / summary["stiffness_N_per_m"],
            **({} if selective_bound is None else {
                "rotary_mass_scale": float(rotary_mass_scale), "transverse_mass_scale": float(transverse_mass_scale),
                "selective_inertia_bound_fraction": selective_bound / summary["stiffness_N_per_m"]}),
            "channels": {c: channel_summary(c) for c in FORCE_CHANNELS},
        })
        return CyclicResult(np.concatenate(ts), np.concatenate(xs), np.concatenate(forces[force_channel]),
                            np.array(starts), summary, [m.as_dict() for m in by_channel[force_channel]],
                            assembly=assembly_view(asm, qs),
                            channel_forces={c: np.concatenate(forces[c]) for c in FORCE_CHANNELS},
                            clamp_acceleration=np.concatenate(accs), continuation=handed)

    for c in range(max_cycles):
        try:
            # always in the same pieces, with or without frames: identical arithmetic, identical results
            t_start = st.t
            rec = run_in_pieces(solver, st, n_cycle, pieces=FRAMES_PER_CYCLE, mode=0, drive=drive,
                                sample_every=sample_every, dt=dt, frames=frames)
        except SimulationError as exc:
            if not metrics:
                raise
            raise CyclicRunError(f"cycle {c + 1}: {exc}", result()) from exc
        starts.append(t_start)
        x = qs.rig_displacement(rec.group_u)
        F = -qs.factor * rec.group_force
        a = -rec.group_acc  # down positive, as x
        ts.append(rec.time), xs.append(x), accs.append(a)
        forces["actuator"].append(F)
        forces["supports"].append(qs.factor * rec.support_force)
        forces["compensated"].append(F - M * m_clamp * a)
        for ch in FORCE_CHANNELS:
            by_channel[ch].append(loops.loop_metrics(x, forces[ch][-1], frequency, mass=m_ref,
                                                     force_cutoff=force_cutoff))
        metrics.append(by_channel["actuator"][-1])
        balance, friction = float(st.energy_balance_error()), qs.factor * float(st.energy[E_FRICTION])
        if progress:
            progress(c + 1, max_cycles)
        if c + 1 >= min_cycles and loops.is_steady(metrics):
            steady = True
            break
    if hand_over:
        if start is None:  # a quarter period more, to the top of the stroke (not recorded)
            n_q = n_cycle // 4 // sample_every * sample_every
            dt_q = 0.25 * period / n_q
            run_in_pieces(solver, st, n_q, pieces=max(1, FRAMES_PER_CYCLE // 4), mode=0, drive=drive,
                          sample_every=sample_every, dt=dt_q)
        handed = Continuation.capture(st, solver, amplitude, frequency)
    return result()


# The largest mass scale: the spring's own modes (spring on clamp about 50-60 Hz) fall to f_n / sqrt(M) with
# modal damping ratios xi / sqrt(M), so a large M leaves the run-in's ringing in the loop. It shows in the
# stuck loops' tiny D (a few 1e-5, viscous only): at M = 16 (0.5 Hz scaled to 2 Hz) D of the 0.05 mm loop
# moved by 9.5 % (actuator) and -4.1 % (supports), at M = 4 by less than 1 % (benchmarks/results/mass_scaling.md).
MASS_SCALE_MAX = 4.0


def mass_scale(frequency: float, mass_scaling_frequency: float | None, largest: float | None = None) -> float:
    """M = min((f_m / f)^2, ``largest``) for a point below f_m = ``mass_scaling_frequency`` [Hz], else 1 (None or
    0: off); ``largest`` None: :data:`MASS_SCALE_MAX`."""
    if mass_scaling_frequency is None or mass_scaling_frequency <= 0.0 or frequency >= mass_scaling_frequency:
        return 1.0
    largest = MASS_SCALE_MAX if largest is None else float(largest)
    if not largest >= 1.0:
        raise ValueError(f"mass_scale_max = {largest!r}: the largest mass scale must be >= 1 (1: no scaling)")
    return float(min((mass_scaling_frequency / frequency) ** 2, largest))


def check_horizontal_mass_scale(scale: float) -> float:
    """``scale`` if it is a horizontal mass scale (finite, >= 1), else ``ValueError`` saying what to give."""
    if not (math.isfinite(scale) and scale >= 1.0):
        raise ValueError(f"horizontal_mass_scale = {scale!r}: give a scale >= 1 (1: off; 4 the sweep's default)")
    return scale


def check_selective_scales(rotary: float, transverse: float) -> None:
    """``ValueError`` saying what to give unless ``rotary`` >= 1 and ``transverse`` >= 0 (both finite)."""
    if not (math.isfinite(rotary) and rotary >= 1.0):
        raise ValueError(f"rotary_mass_scale = {rotary!r}: give a scale >= 1 (1: off)")
    if not (math.isfinite(transverse) and transverse >= 0.0):
        raise ValueError(f"transverse_mass_scale = {transverse!r}: give a scale >= 0 (0: off)")


def horizontally_scaled(model, scale: float):
    """(model with the ux masses times ``scale``, the physical masses for the damping) or (model, None) at 1;
    ``scale`` checked by :func:`check_horizontal_mass_scale`."""
    if check_horizontal_mass_scale(scale) == 1.0:
        return model, None
    import dataclasses

    mass = model.mass.copy()
    mass[0::3] *= scale
    return dataclasses.replace(model, mass=mass), model.mass


def selectively_scaled(model, horizontal: float = 1.0, rotary: float = 1.0, transverse: float = 0.0):
    """(model, damping masses) with the inertias the explicit step is limited by raised, those of the spring's
    motion at ride and rig frequencies left (the FE spring's fast settings): the ux masses times ``horizontal``
    (:func:`horizontally_scaled`), the rotary inertias times ``rotary`` (>= 1), and the elements' relative
    transverse motion scaled by ``transverse`` (>= 0; ``fem.solver.model.transverse_coupling``: the vertical
    masses, the vertical momentum and rigid translations unchanged). The damping masses (None: the model's) keep
    the mass-proportional damping on the physical masses. All at their neutral values: the model itself."""
    import dataclasses

    from leafspring.fem.solver.model import transverse_coupling

    check_selective_scales(rotary, transverse)
    coupling = transverse_coupling(model, transverse) if transverse > 0.0 else None
    scaled, damping_mass = horizontally_scaled(model, horizontal)
    if rotary == 1.0 and coupling is None:
        return scaled, damping_mass
    mass = scaled.mass.copy()
    mass[2::3] *= rotary
    return dataclasses.replace(scaled, mass=mass, mass_coupling=coupling), model.mass


def _mass_scaled(model, contact_omega2, damping: dict, M: float):
    """The model with every mass scaled by ``M``, its contact frequency bound and the solver's damping keywords
    (mass-proportional alpha / M, so that the damping forces stay those of the real masses); M = 1: unchanged."""
    if M == 1.0:
        return model, contact_omega2, damping
    import dataclasses

    damping = dict(damping)
    if "alpha" in damping:
        damping["alpha"] = damping["alpha"] / M
    omega2 = None if contact_omega2 is None else np.asarray(contact_omega2) / M
    return dataclasses.replace(model, mass=model.mass * M, group_mass=model.group_mass * M), omega2, damping


@dataclass(frozen=True)
class Continuation:
    """A cyclic run's state at the top of its stroke, to start the next point of a sweep from (``start``).

    Everything a run carries from step to step: the time, step count, displacements, velocities, energy
    bookkeeping, the contact history (segments, tangential forces, gaps, local coordinates, statuses, contact
    energies) and the low-passed damping's filter state; plus the amplitude and frequency of the run it
    ends (a state is continued at its own amplitude only). :meth:`as_json` / :meth:`from_json`: the exact
    values as plain JSON (floats round-trip exactly; non-finite ones as strings), so a sweep resumed from a
    point file continues bit for bit as the uninterrupted one."""

    amplitude: float
    frequency: float
    arrays: dict  # name -> ndarray

    @classmethod
    def capture(cls, st, solver, amplitude, frequency) -> "Continuation":
        cs = st.contact
        arrays = {"q": st.q, "v": st.v, "energy": st.energy, "d_f": solver._d_f, "t": np.array(st.t),
                  "n_steps": np.array(st.n_steps)}
        if cs is not None:
            arrays.update(seg=cs.seg, T=cs.T, gap=cs.gap, xi=cs.xi, status=cs.status, contact_energy=cs.energy)
        return cls(float(amplitude), float(frequency), {k: np.array(v, copy=True) for k, v in arrays.items()})

    @property
    def d_f(self) -> np.ndarray:
        return self.arrays["d_f"]

    def state_for(self, asm, amplitude):
        """The :class:`~leafspring.fem.solver.explicit.State` to start a run of ``asm`` at ``amplitude`` from."""
        from leafspring.contact.model import ContactState

        from leafspring.fem.solver.explicit import State

        if not math.isclose(amplitude, self.amplitude, rel_tol=1e-12, abs_tol=0.0):
            raise ValueError(f"continuation: a state at the top of a {self.amplitude:g} m stroke cannot start a "
                             f"run of amplitude {amplitude:g} m; continue points of one amplitude only")
        a = self.arrays
        n = asm.model.n_dof
        if a["q"].shape != (n,) or a["d_f"].shape != (asm.model.conn.shape[0], 6):
            raise ValueError(f"continuation: a state of {a['q'].shape[0]} DOFs cannot start a model of {n}; it was "
                             f"made with another spring or mesh")
        cs = None
        if asm.model.contact is not None:
            cs = ContactState(seg=a["seg"].astype(np.int64), T=a["T"].copy(), gap=a["gap"].copy(),
                              xi=a["xi"].copy(), status=a["status"].astype(np.int8),
                              energy=a["contact_energy"].copy())
        return State(float(a["t"]), a["q"].copy(), a["v"].copy(), a["energy"].copy(), cs, int(a["n_steps"]))

    def as_json(self) -> dict:
        def values(x):
            flat = np.asarray(x).ravel().tolist()
            return [v if isinstance(v, int) or math.isfinite(v) else repr(v) for v in flat]

        return {"amplitude_m": self.amplitude, "frequency_Hz": self.frequency,
                "arrays": {k: {"shape": list(np.shape(v)), "dtype": np.asarray(v).dtype.str, "values": values(v)}
                           for k, v in self.arrays.items()}}

    @classmethod
    def from_json(cls, data: dict) -> "Continuation":
        arrays = {}
        for k, d in data["arrays"].items():
            flat = [float(v) if isinstance(v, str) else v for v in d["values"]]
            arrays[k] = np.array(flat, dtype=np.dtype(d["dtype"])).reshape(d["shape"])
        return cls(float(data["amplitude_m"]), float(data["frequency_Hz"]), arrays)


class CyclicRunError(SimulationError):
    """A cyclic test failed after some cycles finished; ``partial`` is the :class:`CyclicResult` of
    those cycles (``summary["steady"]`` False unless they were already steady)."""

    def __init__(self, message, partial):
        super().__init__(message)
        self.partial = partial
