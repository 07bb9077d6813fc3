"""The FE spring in the loop: a ride in which each axle's leaf spring is the FE model itself.

This module owns the co-simulation of the 6-DOF wagon (:mod:`leafspring.vehicle.model`) with four FE springs
(:mod:`leafspring.fem.solver.explicit`), one per axle, its force doubled for the axle's pair (the wagon's two springs of
an axle see one deflection), their worker processes, the ride's checkpoint and its outputs.

Which end is driven, which force is returned
--------------------------------------------
In the wagon the spring's centre clamp sits on the axle box and its tips carry the bogie frame. The wheelsets
are massless and follow the rail, so whatever mass moves with the axle (the clamp and the clamped leaf
length) is carried by the rail and never loads the bogie; the bogie sees only what the spring puts into it
through its tips. Each FE spring therefore sits in the rig frame (tips on the rollers = the bogie frame, held)
and its clamp is driven, displacement-controlled, by the axle's deflection about the preload: clamp
compression d(t) = d_pre - q_axle(t) (the wagon's axle state q is the spring's extension, negative when
compressed; the FE's displacement is the downward clamp motion, positive compressing). The force returned is
the **support reaction** (channel ``supports``): the force the spring puts into the bogie frame through its
tips, less the preload. The bogie frame's own acceleration is left out of the spring's frame: a full spring
weighs ~30 kg against the 4750 kg bogie, and the part of its inertia that follows the bogie is then part of
the bogie mass, as in the linear wagon. ``actuator`` (the clamp force, with the clamp-side inertia in it, as a
rig without compensation records it) can be chosen for comparison.

The support reaction is not a channel of the kernel's samples; it follows from the conservation of momentum of
the spring. Over the steps k of an exchange interval (central difference, half-step velocities v)

    sum_k R_k dt = P(end) - P(start) - sum_k F_act,k dt + sum_k D_k dt,

with P the y-momentum of the spring (free DOFs and the clamp group), F_act the actuator force on the clamp (the
kernel's sample, averaged over the interval), R the total y-force of the supports on the spring and D the
mass-proportional structural damping force (it acts relative to the rig's imposed motion, so its reaction is
the rig's: the bogie frame's). Internal, contact and stiffness-damping forces cancel in the sum (they act
between nodes). The identity is exact for the discrete scheme; ``tests/test_fe_loop.py`` checks it against
the roller DOF's own net force step by step, and that quasi-statically R = -F_act.

Preload: the spring file's ``[test] preload`` (the one the surfaces are measured at), not the wagon's static
load per spring ((50 000 + 2 x 4750) kg x g / 8 = 72.9 kN): like the linear and surface rides, the FE ride is
computed about the static equilibrium, so all of them ride the spring at the operating point of its surfaces.

Coupling (co-simulation, exchange step h)
-----------------------------------------
At each exchange step t_n -> t_n+1 (h = the wagon's RK4 step, default 1 ms):

1. the wagon takes one RK4 step with each spring's force F(t) = k_ref q(t) + r(t): a reference stiffness
   k_ref times the deflection, plus the residual r (the FE's force beyond k_ref q: friction, damping, the
   stuck/slipping stiffness difference), known as the interval means of the past exchange steps and
   extrapolated linearly to the RK4 stages (its slope the secant over the last EXTRAPOLATION_BASE = 1 ms,
   not over one step: at h = 0.5 ms the one-step slope amplified the interval-to-interval noise of the
   FE's force until the coupling broke down, body RMS 0.154 against 0.252 m/s^2). k_ref is the spring's
   stiffness for a small reversal at the preload (:func:`reversal_stiffness`): with friction the stuck
   stiffness, which most of a ride's small, fast motions see (Masing's rule). Why both: a force held over
   the step lags the spring by about h and puts a negative damping of about omega h / 2 into every mode;
   along k_ref the elastic part has no lag, and the extrapolation removes the residual's first-order lag.
   Body RMS of a 2 s class-4 ride at 20 m/s (reference spring, 50 mm elements; ``python
   benchmarks/bench_ride_fe.py --part schemes``) at h = 2 / 1 / 0.5 ms: reversal stiffness, residual held
   0.25436 / 0.25353 / 0.25274 m/s^2 (-0.33 %, -0.31 %: first order, slowly); residual extrapolated (the
   default) 0.25205 / 0.25193 / 0.25186 (-0.05 %, -0.03 %); the secant stiffness F_pre / d_pre (2.3 kN/mm)
   as k_ref with the residual held is worse still (its residual is the larger part of the force);
2. each FE spring advances over [t_n, t_n+1] (its own stable step, an integer number of sub-steps per h)
   with its clamp on the cubic Hermite curve through the axle's deflections and deflection rates at both
   ends (``clamp_motion="hermite"``, the default: the clamp velocity is continuous across exchange steps;
   ``"linear"``: linear in time, velocity jumps of the order a h at every exchange), and returns its force
   averaged over the interval (the average, not the end value: the instantaneous force carries the
   leaves' bending modes at 50-250 Hz and the contact's, which a sample every h would alias into the ride
   band; the average is exact for the impulse the interval transfers).

The four springs run in parallel in worker processes (:class:`SpringPool`; they die with the command, even
on SIGKILL, as every worker of :mod:`leafspring.parallel` does). The ride checkpoints every few seconds of
ride time (wagon state, the FE states, the histories so far), atomically, into the output folder; a rerun of
the same command resumes from it. The FE's energy bookkeeping of each spring
(:meth:`leafspring.fem.solver.explicit.State.energy_balance_error`) goes into the summary.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import time
from dataclasses import asdict, dataclass

import numpy as np

from leafspring.fem.fast_inertia import HORIZONTAL_MASS_SCALE, ROTARY_MASS_SCALE, TRANSVERSE_MASS_SCALE
from leafspring.vehicle.model import N_AXLES, N_STATES, P_BODY_BOUNCE, P_BODY_PITCH, P_BOGIE_BOUNCE, Q_AXLE, WagonModel, WagonParams

__all__ = ["FERideConfig", "FESpring", "SpringPool", "ride_fe", "write_fe_ride", "linear_ride_metrics",
           "CHANNELS", "CHECKPOINT_NAME"]

CHANNELS = ("supports", "actuator")
CHECKPOINT_NAME = "fe_ride.checkpoint"
CHECKPOINT_EVERY = 2.0  # [s] of ride time between checkpoints
EXTRAPOLATION_BASE = 1.0e-3  # [s] the baseline of the residual force's extrapolation slope
PROGRESS_EVERY = 100  # exchange steps between progress reports
MAX_EXCHANGE_STEP = 0.01  # [s] the wagon's RK4 step must resolve its 25 Hz modes


@dataclass(frozen=True)
class FERideConfig:
    """What the FE-in-the-loop ride needs besides the track (SI units).

    speed [m/s]; dt: the exchange step h = the wagon's RK4 step [s]; spring: spring file (None: the shipped
    reference spring); element_size [m] of the FE mesh; channel: ``supports`` (default) or ``actuator``
    (module docstring); workers: processes for the four springs (1: in this process); output_rate [Hz] of
    the kept histories (None: every step); k_ref [N/m]: the coupling's reference stiffness (None: the spring's
    reversal stiffness, :func:`reversal_stiffness`); extrapolation: of the residual force over the wagon's step,
    ``linear`` (default) or ``hold``, extrapolation_base [s] the baseline of its slope; clamp_motion: ``hermite``
    (default) or ``linear`` (module docstring); fast: the FE springs with :data:`FE_FAST` (the assembled stable
    step and the inertias that set it scaled: about 3 times faster, the force within 0.2 % RMS of the default
    on a class-4 ride's drive, ``benchmarks/results/fe_spring.md``);
    params: the wagon.
    """

    speed: float = 10.0
    dt: float = 1.0e-3
    spring: str | None = None
    element_size: float = 0.020
    channel: str = "supports"
    workers: int = 2
    output_rate: float | None = 50.0
    k_ref: float | None = None
    extrapolation: str = "linear"
    extrapolation_base: float = EXTRAPOLATION_BASE
    clamp_motion: str = "hermite"
    params: WagonParams = WagonParams()
    fast: bool = False

    def __post_init__(self):
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError(f"speed {self.speed!r} m/s must be positive")
        if not (0 < self.dt <= MAX_EXCHANGE_STEP):
            raise ValueError(f"exchange step dt = {self.dt!r} s: give 0 < dt <= {MAX_EXCHANGE_STEP} (default 1e-3)")
        if self.clamp_motion not in ("hermite", "linear"):
            raise ValueError(f"clamp motion {self.clamp_motion!r}: 'hermite' or 'linear'")
        if self.extrapolation not in ("linear", "hold"):
            raise ValueError(f"extrapolation {self.extrapolation!r}: 'linear' or 'hold'")
        if self.channel not in CHANNELS:
            raise ValueError(f"force channel {self.channel!r}: one of {', '.join(CHANNELS)}")
        if not (self.element_size > 0 and math.isfinite(self.element_size)):
            raise ValueError(f"element size {self.element_size!r} m must be positive")


# ---------------------------------------------------------------------------------------------
# one FE spring in the rig frame
# ---------------------------------------------------------------------------------------------

#: the FE spring's fast settings (:class:`FESpring` keywords; the sweep's scales, there up to 5 Hz), at every
#: frequency: the stable step of the assembled mesh, the leaves' horizontal masses x 8 (their axial modes), the rotary inertias x 4 and the elements' relative
#: transverse motion's x (1 + 4) (their shear modes; ``fem.rig.cyclic.selectively_scaled``), the modes that set the
#: step once the others are scaled; the vertical masses and momentum stay physical. The inertia they add changes
#: the spring's stuck stiffness at 30 Hz by < 0.1 % (tests/test_mass_coupling.py)
FE_FAST = {"horizontal_mass_scale": HORIZONTAL_MASS_SCALE, "rotary_mass_scale": ROTARY_MASS_SCALE,
           "transverse_mass_scale": TRANSVERSE_MASS_SCALE, "step_bound": "assembled"}

REVERSAL_STROKE = 1.0e-4  # [m] the small unloading from the preload that measures the reversal stiffness


def reversal_stiffness(qs, d_pre: float, stroke: float = REVERSAL_STROKE) -> float:
    """The spring's stiffness for a small reversal at the preload [N/m]: quasi-static unloading by ``stroke``
    from the preload state of ``qs`` (a :class:`~leafspring.fem.rig.quasistatic.QuasiStatic`), on a copy (the
    state of ``qs`` is left as it is). With friction this is the stuck stiffness of Masing's rule (~6.5 kN/mm
    for the reference spring, against its 2.3 kN/mm secant); without, the elastic tangent. 0.1 mm: small
    enough to stay stuck, large enough for the relaxation's residual (dr_tol) to stay below 1 % of it."""
    import copy

    q2 = copy.deepcopy(qs)
    F0 = q2.force()
    return float((F0 - q2.move_to(d_pre - stroke)) / stroke)


class FESpring:
    """One FE spring at its preload, its clamp driven by a deflection history, its force read back.

    Parameters
    ----------
    spec : SpringSpec
    element_size : float [m]
    channel : "supports" or "actuator" (module docstring)
    horizontal_mass_scale, step_bound : as in :func:`leafspring.fem.rig.cyclic.cyclic_test` (defaults: off, the
        element bound); rotary_mass_scale, transverse_mass_scale: as in
        :func:`leafspring.fem.rig.cyclic.selectively_scaled` (defaults: off); the forces read back use the
        vertical masses and momentum, which the scales leave physical

    Attributes after construction: ``d_pre`` [m] preload displacement, ``F_pre`` [N] its force (full spring),
    ``k_reversal`` [N/m] (:func:`reversal_stiffness`), ``dt`` the FE step, ``factor`` (2: half model).
    """

    def __init__(self, spec, element_size: float = 0.020, channel: str = "supports", *,
                 horizontal_mass_scale: float = 1.0, rotary_mass_scale: float = 1.0,
                 transverse_mass_scale: float = 0.0, step_bound: str = "element"):
        from leafspring.fem.assembly.assemble import SolverSettings
        from leafspring.fem.rig.cyclic import selectively_scaled
        from leafspring.fem.rig.damping import solver_damping
        from leafspring.fem.rig.dynamic_run import preloaded_start
        from leafspring.fem.solver.explicit import ExplicitSolver

        settings, P, asm, qs, d_pre, F_pre, st = preloaded_start(spec, None, SolverSettings(element_size=element_size))
        q_rig = st.q if qs.bolted is None else st.q - qs.q_assembled
        model, damping_mass = selectively_scaled(asm.model, horizontal_mass_scale, rotary_mass_scale,
                                                 transverse_mass_scale)
        self.solver = ExplicitSolver(model, contact_omega2=asm.contact_omega2, damping_mass=damping_mass,
                                     step_bound=step_bound,
                                     **solver_damping(spec, q_rig, asm.model.group, driven=True))
        self.qs, self.state, self.channel = qs, st, channel
        self.d_pre, self.F_pre, self.preload = float(d_pre), float(F_pre), float(P)
        self.k_reversal = reversal_stiffness(qs, d_pre)
        self.factor = float(qs.factor)
        m = asm.model
        self.n_elements = int(asm.mesh.n_elem)
        free = np.ones(m.n_dof, dtype=bool)
        free[m.fixed] = False
        free[m.group] = False
        ydof = np.zeros(m.n_dof, dtype=bool)
        ydof[1::3] = True
        self._fy = np.nonzero(free & ydof)[0]          # free vertical DOFs
        self._m_fy = m.mass[self._fy]
        self._g0 = int(m.group[0])
        self._mg = float(m.group_mass + m.mass[m.group].sum())  # the clamp group's rigid mass (kernel's mg)
        self._phi = self.solver.damping_reference[self._fy]
        self.alpha = self.solver.alpha
        self.h = None
        self.n_sub = None

    def set_exchange_step(self, h: float) -> None:
        """Sub-cycle: the largest FE step <= the solver's stable step with an integer count per ``h``."""
        self.n_sub = int(math.ceil(h / self.solver.dt - 1e-9))
        if self.n_sub > self.solver.CHUNK:
            raise ValueError(f"exchange step {h} s holds more FE steps than one kernel call ({self.solver.CHUNK})")
        self.h = float(h)
        self.dt = self.h / self.n_sub

    def momentum(self) -> float:
        """y-momentum of the (half) model at the current half step [N s]."""
        v = self.state.v
        return float(self._m_fy @ v[self._fy] + self._mg * v[self._g0])

    def _lagged(self):
        """Displacements one half step back along v (q - dt v) at the free y DOFs and the clamp."""
        q, v = self.state.q, self.state.v
        return q[self._fy] - self.dt * v[self._fy], q[self._g0] - self.dt * v[self._g0]

    def advance(self, d0: float, d1: float, v0: float | None = None, v1: float | None = None):
        """Advance one exchange step with the clamp compression going from ``d0`` to ``d1`` [m] about the
        preload (compression positive): linearly, or with the compression rates ``v0``, ``v1`` [m/s] at the
        ends given, along the cubic Hermite curve through both (a clamp motion without velocity jumps).
        Returns (support force, actuator force), each averaged over the interval, full spring, compression
        positive, about the preload [N]."""
        n = self.n_sub
        s = np.arange(1, n + 1) / n
        if v0 is None:
            d = d0 + (d1 - d0) * s
        else:
            s2, s3 = s * s, s * s * s
            d = ((2 * s3 - 3 * s2 + 1) * d0 + (s3 - 2 * s2 + s) * self.h * v0 + (3 * s2 - 2 * s3) * d1
                 + (s3 - s2) * self.h * v1)
        u = self.qs.clamp_uy(self.d_pre + d)   # clamp uy at the end of each step
        P0 = self.momentum()
        lf0, lg0 = self._lagged() if self.alpha > 0 else (None, None)
        rec, _ = self.solver.run(self.state, n, mode=0, drive=lambda t: u[:t.size], sample_every=n, dt=self.dt)
        f_act = float(rec.group_force[0])         # y force of the actuator on the clamp (half model), mean
        impulse = self.momentum() - P0 - f_act * self.h
        if self.alpha > 0:
            lf1, lg1 = self._lagged()
            impulse += self.alpha * float(self._m_fy @ ((lf1 - lf0) - self._phi * (lg1 - lg0)))
        R = impulse / self.h                      # y force of the supports on the spring (half model), mean
        return self.factor * R - self.F_pre, -self.factor * f_act - self.F_pre

    def force(self, d0, d1, v0=None, v1=None):
        sup, act = self.advance(d0, d1, v0, v1)
        return sup if self.channel == "supports" else act

    def get_state(self):
        return pickle.dumps((self.state, self.solver._d_f), protocol=pickle.HIGHEST_PROTOCOL)

    def set_state(self, blob) -> None:
        st, d_f = pickle.loads(blob)
        self.state = st
        self.solver._d_f[:] = d_f

    def energy(self) -> dict:
        """The FE's energy bookkeeping (full spring) and its balance error."""
        e = {k: self.factor * float(v) for k, v in self.state.energies().items()}
        e["energy_balance_error"] = float(self.state.energy_balance_error())
        return e


# ---------------------------------------------------------------------------------------------
# the four springs, in this process or in worker processes
# ---------------------------------------------------------------------------------------------

_SPRINGS: dict = {}   # a worker's springs: axle index -> FESpring


def _w_build(axles, spring, element_size, channel, h, fast=False):
    from leafspring.fem.spring import load_spring

    spec = load_spring(spring)
    first = FESpring(spec, element_size, channel, **(FE_FAST if fast else {}))
    first.set_exchange_step(h)
    blob = first.get_state()
    _SPRINGS.clear()
    for i, a in enumerate(axles):
        if i == 0:
            _SPRINGS[a] = first
        else:   # the same spring at the same preload: a copy of the first (its DR preload costs seconds)
            import copy

            s = copy.copy(first)
            s.solver = copy.deepcopy(first.solver)
            s.set_state(blob)
            _SPRINGS[a] = s
    return {"d_pre": first.d_pre, "F_pre": first.F_pre, "preload": first.preload, "fe_dt": first.dt,
            "n_sub": first.n_sub, "n_elements": first.n_elements, "k_reversal": first.k_reversal,
            "spring_hash": spec.content_hash(),
            "spring": str(spec.source), "friction": float(spec.friction)}


def _w_advance(axles, d0, d1, v0, v1):
    return [_SPRINGS[a].force(*z) for a, *z in zip(axles, d0, d1, v0, v1)]


def _w_get_state(axles):
    return [_SPRINGS[a].get_state() for a in axles]


def _w_set_state(axles, blobs):
    for a, b in zip(axles, blobs):
        _SPRINGS[a].set_state(b)


def _w_cpu():
    return time.process_time()


def _w_energy(axles):
    return [_SPRINGS[a].energy() for a in axles]


class SpringPool:
    """The four FE springs on ``workers`` processes (axles dealt round-robin), this process being one of them
    (it advances its own springs while the others run: one pipe round trip per exchange step, not a wait on
    every worker); 1: all in this process.

    Every call goes to all groups at once and waits for all (one exchange step). The other processes are
    :mod:`leafspring.parallel`'s workers (fresh interpreters that die with this process); :meth:`close`
    ends them.
    """

    def __init__(self, spring, element_size, channel, h, workers, fast=False):
        self.workers = max(1, min(int(workers), N_AXLES))
        self.groups = [list(range(N_AXLES))[i::self.workers] for i in range(self.workers)]
        self._procs = []
        if self.workers > 1:
            from leafspring.parallel import WorkerProcess

            self._procs = [WorkerProcess() for _ in range(self.workers - 1)]
        infos = self._all(_w_build, [(g, spring, element_size, channel, h, fast) for g in self.groups])
        self.info = infos[0]

    def _all(self, fn, args_per_group):
        """fn(*args) on every group (group 0 here, the others on the workers); the replies in group order."""
        for w, a in zip(self._procs, args_per_group[1:]):
            w.submit(fn, *a)
        out = [fn(*args_per_group[0])]
        out += [w.result() for w in self._procs]
        return out

    def cpu_times(self) -> list:
        """CPU time [s] each process has spent (this one first)."""
        return self._all(_w_cpu, [()] * self.workers)

    def forces(self, d0, d1, v0, v1) -> np.ndarray:
        """One exchange step of all four springs: compression d0 -> d1 (4,) [m] with the rates v0, v1 (4,)
        [m/s] at the ends (None: linear in time); returns the forces (4,) [N]."""
        def part(v, g):
            return [None] * len(g) if v is None else [float(v[a]) for a in g]

        rep = self._all(_w_advance, [(g, [d0[a] for a in g], [d1[a] for a in g], part(v0, g), part(v1, g))
                                     for g in self.groups])
        f = np.empty(N_AXLES)
        for g, r in zip(self.groups, rep):
            f[g] = r
        return f

    def get_state(self) -> list:
        rep = self._all(_w_get_state, [(g,) for g in self.groups])
        out = [None] * N_AXLES
        for g, r in zip(self.groups, rep):
            for a, b in zip(g, r):
                out[a] = b
        return out

    def set_state(self, blobs) -> None:
        self._all(_w_set_state, [(g, [blobs[a] for a in g]) for g in self.groups])

    def energy(self) -> list:
        rep = self._all(_w_energy, [(g,) for g in self.groups])
        out = [None] * N_AXLES
        for g, r in zip(self.groups, rep):
            for a, e in zip(g, r):
                out[a] = e
        return out

    def close(self) -> None:
        for w in self._procs:
            w.close()
        self._procs = []


# ---------------------------------------------------------------------------------------------
# the ride
# ---------------------------------------------------------------------------------------------

def _wagon(params: WagonParams, k_ref: float):
    """A (k1 = k_ref, c1 = 0), B0 and the force columns b_a (14,) of the wagon: d x/dt = A x + B0 u + b F,
    F (4,) the per-spring forces beyond k_ref q (model convention: tension positive)."""
    m = WagonModel(params)
    A = m.A0 + k_ref * m.Ak.sum(axis=0)
    b = np.stack([m.Ak[a][:, Q_AXLE[a]] for a in range(N_AXLES)], axis=1)   # (14, 4): the effect of k q per unit
    return m, A, m.B0.copy(), b


def _key(config: FERideConfig, track, duration) -> str:
    from leafspring.vehicle.outputs import describe_track

    d = asdict(config)
    d.pop("workers")
    if not d["fast"]:
        d.pop("fast")  # the keys of rides made before the option stay valid
    else:
        d["fast"] = dict(FE_FAST)  # a fast ride's key names the settings it was made with
    d["track"] = describe_track(track)
    d["duration"] = duration
    from leafspring.fem.spring import load_spring

    d["spring_hash"] = load_spring(config.spring).content_hash()
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()


def ride_fe(track, config: FERideConfig, *, duration: float | None = None, out_dir=None, progress=None,
            stop_after: float | None = None, checkpoint_every: float = CHECKPOINT_EVERY) -> dict:
    """Ride the wagon over ``track`` with the FE spring in the loop on every axle (module docstring).

    Parameters
    ----------
    track : a track of :mod:`leafspring.vehicle.track`
    config : FERideConfig
    duration : [s], default until the leading axle reaches the end of the track
    out_dir : folder for the checkpoint (None: no checkpoint); a checkpoint of the same ride there is resumed
    progress : callable(done_steps, total_steps), optional
    stop_after : [s] of ride time: stop (after writing a checkpoint) once reached, as a kill would (tests)
    checkpoint_every : [s] of ride time between checkpoints (the results do not depend on it)

    Returns
    -------
    dict with ``t`` (kept sample times), ``outputs`` (name -> history at the output rate, like
    :class:`~leafspring.vehicle.ride.RideResult`), ``spring_force`` (n, 4) [N], ``body`` (every step),
    ``summary``; None if stopped by ``stop_after``.
    """
    from leafspring.vehicle.comfort import ride_summary_head
    from leafspring.vehicle.ride import output_stride
    from leafspring.vehicle.track import RandomTrack

    p = config.params
    V, h = float(config.speed), float(config.dt)
    if duration is None:
        duration = (track.length - p.length) / V
    n = int(math.floor(duration / h + 1e-9))
    if n < 1:
        raise ValueError(f"track of {track.length} m is too short for the {p.length:.1f} m wagon at {V} m/s")
    stride = output_stride(config.output_rate, h)
    track.slope(np.array([0.0]))
    delays = np.ascontiguousarray(p.axle_delays, dtype=float)
    ckpt = None if out_dir is None else os.path.join(out_dir, CHECKPOINT_NAME)
    key = _key(config, track, duration)
    resume = None
    if ckpt is not None and os.path.exists(ckpt):
        with open(ckpt, "rb") as fh:
            resume = pickle.load(fh)
        if resume.get("key") != key:
            raise ValueError(f"{ckpt}: a checkpoint of a different ride (spring, track, speed or settings); "
                             f"delete it or give another --out folder")
    t_wall = time.perf_counter()
    pool = SpringPool(config.spring, config.element_size, config.channel, h, config.workers, config.fast)
    try:
        cpu0 = pool.cpu_times()   # this process may have run other work before: the ride's own CPU is the difference
        info = pool.info
        k_ref = float(config.k_ref) if config.k_ref is not None else info["k_reversal"]
        model, A, B0, b = _wagon(p, k_ref)
        linear = config.extrapolation == "linear"
        m_base = max(1, int(round(config.extrapolation_base / h)))
        hermite = config.clamp_motion == "hermite"
        assert not np.any(b[list(Q_AXLE)]), "the force columns must not enter the spring rows"
        # RK4 of the linear part with the forces' offset held over the step: x' = A x + B0 u(t) + b f
        n_out = n // stride + 1
        if resume is None:
            x = np.zeros(N_STATES)
            f_bar = np.zeros(N_AXLES)      # FE force (model convention, per spring) averaged over the last interval
            q_bar = np.zeros(N_AXLES)      # mean axle extension over that interval
            r_hist = np.zeros((m_base + 1, N_AXLES))   # the residuals f_bar - k_ref q_bar of the last intervals
            k0 = 0
            body = np.empty(n + 1)
            keep = np.full((n_out, N_STATES), np.nan)
            keep_xd = np.full((n_out, N_STATES), np.nan)
            keep_f = np.full((n_out, N_AXLES), np.nan)
            acc = {"sum2": np.zeros(2 + N_AXLES), "max": np.zeros(2 + N_AXLES + 1), "fsum": np.zeros(N_AXLES)}
            body[0] = 0.0
            keep[0], keep_xd[0], keep_f[0] = x, 0.0, 0.0
            wall_before = 0.0
            cpu_before = [0.0] * len(cpu0)
        else:
            pool.set_state(resume["fe"])
            x, f_bar, q_bar, r_hist, k0 = resume["x"], resume["f_bar"], resume["q_bar"], resume["r_hist"], resume["k"]
            body, keep, keep_xd, keep_f, acc = (resume[k] for k in ("body", "keep", "keep_xd", "keep_f", "acc"))
            wall_before = resume["wall"]
            # the CPU of the processes before the stop, per process (added to this run's by _cpu_sum)
            cpu_before = list(resume.get("cpu", [0.0] * len(cpu0)))

        def ride_cpu():
            """Each process's CPU over the ride so far, the part before a stop included."""
            return _cpu_sum(cpu_before, [c1 - c0 for c0, c1 in zip(cpu0, pool.cpu_times())])

        fast = isinstance(track, RandomTrack)
        grid = track.samples() if fast else None
        lw = p.body_half_pivot_distance
        b1, b2 = P_BOGIE_BOUNCE
        qa = np.array(Q_AXLE)
        block = max(1, int(round(checkpoint_every / h)))
        t_loop = time.perf_counter()
        for g0 in range(k0, n, block):
            nb = min(block, n - g0)
            th = 0.5 * h * np.arange(2 * g0, 2 * (g0 + nb) + 1)
            if fast:
                from leafspring.vehicle._kernels import rail_velocity_half_steps
                from leafspring.vehicle.track import GRID_SPACING

                uh = np.empty((2 * nb + 1, N_AXLES))
                rail_velocity_half_steps(grid["x0"], GRID_SPACING, grid["d1"], grid["d2"], V, h, g0, nb, delays, uh)
            else:
                uh = track.slope(V * th[:, None] + delays[None, :]) * V
            if not np.all(np.isfinite(uh)):
                raise ValueError("rail slope not finite along the run (track shorter than the run?)")
            for j in range(nb):
                k = g0 + j
                # the residual (the force beyond k_ref q) of the last interval, centred half a step before
                # t_n, extrapolated linearly (or held) to the RK4 stages at t_n, t_n + h/2, t_n + h
                r = f_bar - k_ref * q_bar
                r_hist = np.roll(r_hist, -1, axis=0)
                r_hist[-1] = r
                # its rate per step from the secant over EXTRAPOLATION_BASE (m_base steps): the slope of a
                # single step amplifies the force's interval-to-interval noise at small h
                dr = (r - r_hist[0]) / m_base if linear else 0.0 * r
                off0, offm, off1 = b @ (r + 0.5 * dr), b @ (r + dr), b @ (r + 1.5 * dr)
                u0, um, u1 = uh[2 * j], uh[2 * j + 1], uh[2 * j + 2]
                k1 = A @ x + B0 @ u0 + off0
                k2 = A @ (x + 0.5 * h * k1) + B0 @ um + offm
                k3 = A @ (x + 0.5 * h * k2) + B0 @ um + offm
                k4 = A @ (x + h * k3) + B0 @ u1 + off1
                q0, w0 = x[qa], k1[qa]
                x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                q1 = x[qa]
                w1 = (A[qa] @ x + B0[qa] @ u1)       # extension rates: kinematics, no force in these rows
                # the FE springs over the interval; compression is minus the extension
                if hermite:
                    f_comp = pool.forces(-q0, -q1, -w0, -w1)
                    q_bar = 0.5 * (q0 + q1) + h * (w0 - w1) / 12.0   # the mean of the Hermite curve
                else:
                    f_comp = pool.forces(-q0, -q1, None, None)
                    q_bar = 0.5 * (q0 + q1)
                f_bar = -f_comp
                r_new = f_bar - k_ref * q_bar
                xd = A @ x + B0 @ u1 + b @ (r_new + 0.5 * (r_new - r_hist[1]) / m_base if linear else r_new)
                a_body = xd[P_BODY_BOUNCE] / p.body_mass
                body[k + 1] = a_body
                a_b = (xd[b1] / p.bogie_mass, xd[b2] / p.bogie_mass)
                a_piv = (a_body + lw * xd[P_BODY_PITCH] / p.body_inertia, a_body - lw * xd[P_BODY_PITCH] / p.body_inertia)
                acc["sum2"][:2] += np.square(a_b)
                acc["sum2"][2:] += np.square(f_comp)
                acc["fsum"] += f_comp
                acc["max"] = np.maximum(acc["max"], np.abs([*a_b, *f_comp, max(abs(a_piv[0]), abs(a_piv[1]))]))
                if not (np.all(np.isfinite(x)) and np.max(np.abs(x[qa])) < 1.0):
                    raise ValueError(f"the FE-in-the-loop ride diverged by t = {(k + 1) * h:.3f} s; give a smaller "
                                     f"--dt (exchange step)")
                if (k + 1) % stride == 0:
                    i = (k + 1) // stride
                    keep[i], keep_xd[i], keep_f[i] = x, xd, f_comp
                if progress is not None and (k + 1) % PROGRESS_EVERY == 0:
                    progress(k + 1, n)
            done = g0 + nb
            if progress is not None:
                progress(done, n)
            if ckpt is not None and done < n:
                from leafspring.io import atomic_write

                state = {"key": key, "x": x, "f_bar": f_bar, "q_bar": q_bar, "r_hist": r_hist, "k": done, "body": body, "keep": keep,
                         "keep_xd": keep_xd, "keep_f": keep_f, "acc": acc, "fe": pool.get_state(),
                         "wall": wall_before + time.perf_counter() - t_wall,
                         "cpu": ride_cpu()}
                with atomic_write(ckpt, "wb") as fh:
                    pickle.dump(state, fh, protocol=pickle.HIGHEST_PROTOCOL)
            if stop_after is not None and done * h >= stop_after and done < n:
                return None
        loop_wall = time.perf_counter() - t_loop
        energy = pool.energy()
        cpu = ride_cpu()
    finally:
        pool.close()
    wall = wall_before + time.perf_counter() - t_wall
    t = h * stride * np.arange(n_out)
    outputs = {
        "body_centre": keep_xd[:, P_BODY_BOUNCE] / p.body_mass,
        "body_pivot1": keep_xd[:, P_BODY_BOUNCE] / p.body_mass + lw * keep_xd[:, P_BODY_PITCH] / p.body_inertia,
        "body_pivot2": keep_xd[:, P_BODY_BOUNCE] / p.body_mass - lw * keep_xd[:, P_BODY_PITCH] / p.body_inertia,
        "bogie1": keep_xd[:, b1] / p.bogie_mass,
        "bogie2": keep_xd[:, b2] / p.bogie_mass,
    }
    for a in range(N_AXLES):
        outputs[f"deflection_axle{a + 1}"] = keep[:, Q_AXLE[a]]
    f_rms = np.sqrt(acc["sum2"][2:] / n)
    summary = ride_summary_head("fe", V, h, n, stride, body)
    summary.update({
        "bogie1_accel_rms_m_per_s2": float(math.sqrt(acc["sum2"][0] / n)),
        "bogie2_accel_rms_m_per_s2": float(math.sqrt(acc["sum2"][1] / n)),
        "bogie_accel_rms_m_per_s2": float(math.sqrt((acc["sum2"][0] + acc["sum2"][1]) / (2 * n))),
        "bogie1_accel_max_m_per_s2": float(acc["max"][0]),
        "bogie2_accel_max_m_per_s2": float(acc["max"][1]),
        "body_pivot_accel_max_m_per_s2": float(acc["max"][6]),
        "spring_force_rms_N": float(np.sqrt(np.mean(f_rms**2))),
        "spring_force_rms_axle_N": [float(v) for v in f_rms],
        "spring_force_mean_axle_N": [float(v) for v in acc["fsum"] / n],
        "spring_force_max_N": float(np.max(acc["max"][2:6])),
        "deflection_max_m": float(np.nanmax(np.abs(keep[:, qa]))),
        "force_channel": config.channel,
        "k_ref_N_per_m": k_ref,
        "residual_extrapolation": config.extrapolation,
        "clamp_motion": config.clamp_motion,
        "reversal_stiffness_N_per_m": info["k_reversal"],
        "fe_time_step_s": info["fe_dt"],
        "fe_substeps_per_exchange": info["n_sub"],
        "fe_element_size_m": config.element_size,
        "fe_elements": info["n_elements"],
        "spring": info["spring"],
        "spring_hash": info["spring_hash"],
        "friction": info["friction"],
        "preload_N": info["preload"],
        "preload_force_N": info["F_pre"],
        "preload_displacement_m": info["d_pre"],
        "energy_balance_error": [e["energy_balance_error"] for e in energy],
        "energy_balance_error_max": float(max(e["energy_balance_error"] for e in energy)),
        "fe_energies_J": energy,
        "workers": pool.workers,
        # each process's CPU over the ride (after the springs were built), before a stop and after its resume
        "cpu_time_s": [float(c) for c in cpu],
        "cpu_time_scope": "ride",
        "wall_time_s": wall,
        "loop_wall_time_s": loop_wall,
        "real_time_factor": summary["duration_s"] / wall if wall > 0 else float("inf"),
        "resumed": resume is not None,
    })
    return {"t": t, "outputs": outputs, "spring_force": keep_f, "body": body, "summary": summary,
            "config": config, "checkpoint": ckpt}


def _cpu_sum(before: list, now: list) -> list:
    """Per-process CPU of a ride stopped and resumed: ``before`` (from the checkpoint) plus ``now`` element by
    element; on another number of processes, the earlier total goes to the first (the ride's) process."""
    if len(before) == len(now):
        return [b + c for b, c in zip(before, now)]
    return [now[0] + sum(before)] + list(now[1:])


def write_fe_ride(res: dict, track, out_dir) -> dict:
    """ride.csv (the columns of the other rides plus each axle's spring force), track.csv, summary.json
    (with the configuration and the track) into ``out_dir``; then the checkpoint is removed."""
    from pathlib import Path

    from leafspring.io import write_csv, write_json

    from leafspring.vehicle.outputs import describe_track
    from leafspring.vehicle.track import GRID_SPACING

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cols = ["t_s"] + [f"{k}_m" if k.startswith("deflection_") else f"{k}_accel_m_per_s2" for k in res["outputs"]]
    cols += [f"spring_force_axle{a + 1}_N" for a in range(N_AXLES)]
    write_csv(out / "ride.csv", cols, [res["t"]] + list(res["outputs"].values())
              + [res["spring_force"][:, a] for a in range(N_AXLES)])
    cfg = res["config"]
    spacing = GRID_SPACING
    if res["t"].size > 1:
        spacing = max(GRID_SPACING, cfg.speed * float(res["t"][1] - res["t"][0]))
    xg = np.arange(0.0, track.length, spacing)
    write_csv(out / "track.csv", ["x_m", "irregularity_m"], [xg, track.profile(xg)])
    summary = dict(res["summary"])
    summary["config"] = asdict(cfg)
    summary["track"] = describe_track(track)
    write_json(out / "summary.json", summary)
    ck = res.get("checkpoint")
    if ck and os.path.exists(ck):
        os.remove(ck)
    return summary


def linear_ride_metrics(result) -> dict:
    """Bogie acceleration RMS and spring-force RMS of a :class:`~leafspring.vehicle.ride.RideResult` kept at
    every step (``output_rate=None``), with the same definitions as the FE ride's summary: the spring force of
    one spring about its preload, k1 q + c1 dq/dt (dq/dt from the state derivative)."""
    q = np.stack([result.outputs[f"deflection_axle{a + 1}"] for a in range(N_AXLES)], axis=1)
    dq = np.gradient(q, result.t, axis=0)
    f = result.k1 * q + result.c1 * dq
    b = np.stack([result.outputs["bogie1"], result.outputs["bogie2"]])
    f_rms = np.sqrt(np.mean(f[1:] ** 2, axis=0))
    return {"bogie_accel_rms_m_per_s2": float(np.sqrt(np.mean(b[:, 1:] ** 2))),
            "spring_force_rms_N": float(np.sqrt(np.mean(f_rms**2))),
            "spring_force_rms_axle_N": [float(v) for v in f_rms]}
