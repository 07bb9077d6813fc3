"""The ride with the hysteretic spring element (:mod:`leafspring.vehicle.element`) as each axle's primary force.

Each axle carries two springs in parallel that see the same deflection (:mod:`leafspring.vehicle.model`), so the
axle's primary force is twice one element's force F(q, q') about the preload, in place of the linear ride's
2 k1 q + 2 c1 q'. The wagon's state equations are those of :class:`~leafspring.vehicle.model.WagonModel` with
k1 = c1 = 0 (A0, B0); the pair's force enters through the column dA/dk1 of its axle at the axle's extension
(the same column the linear spring acts through), and the extension rate q' is the kinematic row of A0, B0.
The numba kernel :func:`leafspring.vehicle.element._kernels.ride_element_rk4` integrates with RK4 at a fixed
step, trial return maps in the stages and the sliders committed once per step.

Sign: the ride's q is the spring's extension (negative = compressed) and F the force in the same sense; the
element is odd (F(-q) = -F(q) along mirrored histories), so the rig's compression/down-force convention in
which it was identified maps onto it unchanged.

:func:`simulate_element` returns a :class:`leafspring.vehicle.ride.RideResult` (k1, c1: NaN, the element has
none; ``spring_force``: the force of one spring per axle at the kept samples); :func:`write_element_ride` its
files (ride.csv with the spring forces, track.csv, summary.json, ride_body.png, ride_element.png).
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from leafspring.vehicle.model import N_AXLES, N_STATES, P_BODY_BOUNCE, P_BODY_PITCH, P_BOGIE_BOUNCE, Q_AXLE, WagonModel
from leafspring.vehicle.ride import CHUNK_STEPS, DIVERGED_EXTENSION, RK4_REAL_LIMIT, RideConfig, RideDiverged, RideResult, \
    output_stride

__all__ = ["ElementRideConfig", "simulate_element", "write_element_ride", "element_system"]


@dataclass(frozen=True)
class ElementRideConfig(RideConfig):
    """:class:`~leafspring.vehicle.ride.RideConfig` of an element ride (mode "element"; k1, c1, tracker and
    fixed_point unused); ``element`` names the element file (for the summary); ``initial``: the sliders' state
    at the start, "preloaded" (default: as the wagon's weight left them, every slider at its compression slip
    limit, :meth:`~leafspring.vehicle.element.SpringElement.preloaded`, as the FE spring is after its preload)
    or "virgin" (all zero)."""

    mode: str = "element"
    element: str = ""
    initial: str = "preloaded"

    def __post_init__(self):
        if self.mode != "element":
            raise ValueError(f"mode {self.mode!r}: an element ride's mode is 'element'")
        if self.initial not in ("preloaded", "virgin"):
            raise ValueError(f"initial {self.initial!r}: 'preloaded' (the sliders as the static load left them) "
                             f"or 'virgin'")
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError(f"speed {self.speed!r} m/s must be positive")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"dt {self.dt!r} s must be positive")
        output_stride(self.output_rate, self.dt)


@functools.lru_cache(maxsize=8)
def element_system(params):
    """(model, bundle): the :class:`~leafspring.vehicle.model.WagonModel` of ``params`` and its kernel bundle
    :class:`~leafspring.vehicle.element._kernels.ElementSystem`: A0, B0 in compressed rows and each axle's force
    column (nonzero rows of dA/dk1[:, q_axle]). Cached: generating the model takes ~30 ms."""
    from ._kernels import ElementSystem

    model = WagonModel(params)
    A0, B0 = model.A0, model.B0

    def csr(M):
        rows, cols = np.nonzero(M)
        rowptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=M.shape[0]))]).astype(np.int64)
        return rowptr, cols.astype(np.int64), M[rows, cols].astype(float)

    cols_k = [model.Ak[a][:, Q_AXLE[a]] for a in range(N_AXLES)]
    m = max(int(np.count_nonzero(c)) for c in cols_k)
    frows = np.zeros((N_AXLES, m), dtype=np.int64)
    fvals = np.zeros((N_AXLES, m))
    for a, c in enumerate(cols_k):
        nz = np.flatnonzero(c)
        frows[a, :nz.size] = nz
        fvals[a, :nz.size] = c[nz]
    return model, ElementSystem(*csr(A0), *csr(B0), np.array(Q_AXLE, dtype=np.int64), frows, fvals)


def simulate_element(track, config: ElementRideConfig, element, *, duration: float | None = None,
                     chunk_steps: int = CHUNK_STEPS) -> RideResult:
    """Run the wagon over ``track`` with ``element`` (a :class:`~leafspring.vehicle.element.SpringElement`) as
    every spring, from rest in equilibrium (the sliders as ``config.initial`` says).

    Streams like :func:`leafspring.vehicle.ride.simulate` (chunks into reused buffers; the summary over every
    step, the histories at ``config.output_rate``). The summary holds the ride's usual keys (mode "element")
    plus ``spring_force_rms_N`` (one spring, over every step, per axle and their mean) and
    ``slider_work_J`` (per axle, one spring).
    """
    from ._kernels import ElementOutputs, ElementSpring, ride_element_rk4
    from leafspring.vehicle._kernels import rail_velocity_half_steps
    from leafspring.vehicle.comfort import ride_summary_head, ride_timing
    from leafspring.vehicle.track import GRID_SPACING, RandomTrack

    track.slope(np.array([0.0]))
    model, system = element_system(config.params)
    t_wall, t_cpu = time.perf_counter(), time.thread_time()
    p = config.params
    V, dt = float(config.speed), float(config.dt)
    stride = output_stride(config.output_rate, dt)
    if duration is None:
        duration = (track.length - p.length) / V
    n = int(math.floor(duration / dt + 1e-9))
    if n < 1:
        raise ValueError(f"track of {track.length} m is too short for the {p.length:.1f} m wagon at {V} m/s")
    k_stuck = element.stuck_stiffness
    lam = float(np.max(np.abs(np.linalg.eigvals(model.A(np.full(N_AXLES, k_stuck), np.full(N_AXLES, element.damping))))))
    if config.initial == "preloaded":
        s0, offset = element.preloaded(-1.0)          # the ride's q is the extension: the weight compressed it
    else:
        s0, offset = np.zeros(element.stiffness.size), 0.0
    spring = ElementSpring(float(element.elastic_stiffness), np.ascontiguousarray(element.stiffness, dtype=float),
                           np.ascontiguousarray(element.slip, dtype=float), float(element.damping), float(offset),
                           element.slip_gain(-1.0))     # the load grows as the ride's extension falls
    chunk = max(1, int(chunk_steps))
    n_out = n // stride + 1
    keep_x, keep_xd = np.empty((n_out, N_STATES)), np.empty((n_out, N_STATES))
    keep_f = np.empty((n_out, N_AXLES))
    body = np.empty(n + 1)
    peak = np.zeros(5 + N_AXLES)
    force_sq, work, bogie_sq = np.zeros(N_AXLES), np.zeros(N_AXLES), np.zeros(2)
    out_states = np.array([P_BODY_BOUNCE, P_BODY_PITCH, *P_BOGIE_BOUNCE], dtype=np.int64)
    outs = ElementOutputs(stride, p.body_mass, p.body_half_pivot_distance, p.body_inertia, p.bogie_mass, out_states,
                          keep_x, keep_xd, keep_f, body, peak, force_sq, work, bogie_sq)
    x = np.zeros(N_STATES)
    s = np.tile(s0, (N_AXLES, 1))
    delays = np.ascontiguousarray(p.axle_delays, dtype=float)
    fast_rail = isinstance(track, RandomTrack)
    grid = track.samples() if fast_rail else None
    u_half = np.empty((2 * min(chunk, n) + 1, N_AXLES))
    if not ride_element_rk4.signatures:      # load the compiled kernel outside the timings
        t_jit, c_jit = time.perf_counter(), time.thread_time()
        ride_element_rk4(system, spring, x.copy(), s.copy(), ElementOutputs(
            stride, p.body_mass, p.body_half_pivot_distance, p.body_inertia, p.bogie_mass, out_states,
            np.empty((1, N_STATES)), np.empty((1, N_STATES)), np.empty((1, N_AXLES)), np.empty(1), np.zeros(9),
            np.zeros(N_AXLES), np.zeros(N_AXLES), np.zeros(2)), np.zeros((1, N_AXLES)), dt, 0, 0)
        t_wall += time.perf_counter() - t_jit
        t_cpu += time.thread_time() - c_jit
    kernel = [0.0, 0.0]
    for g0 in range(0, n, chunk):
        nc = min(chunk, n - g0)
        uh = u_half[:2 * nc + 1]
        if fast_rail:
            rail_velocity_half_steps(grid["x0"], GRID_SPACING, grid["d1"], grid["d2"], V, dt, g0, nc, delays, uh)
        else:
            th = 0.5 * dt * np.arange(2 * g0, 2 * (g0 + nc) + 1)
            uh[:] = track.slope(V * th[:, None] + p.axle_delays[None, :]) * V
        if not np.all(np.isfinite(uh)):
            raise ValueError("rail slope not finite along the run (track shorter than the run?)")
        tk, ck = time.perf_counter(), time.thread_time()
        ride_element_rk4(system, spring, x, s, outs, uh, dt, g0, nc)
        kernel[0] += time.perf_counter() - tk
        kernel[1] += time.thread_time() - ck
        if not (np.all(np.isfinite(x)) and np.max(np.abs(x[system.axle_states])) < DIVERGED_EXTENSION):
            raise RideDiverged(
                f"the element ride diverged by t = {(g0 + nc) * dt:.1f} s: dt = {dt:g} s is too large for the "
                f"stiffest mode with the element's stuck stiffness {k_stuck:.3g} N/m (|lambda| dt = {lam * dt:.2f}, "
                f"RK4 is stable below {RK4_REAL_LIMIT}); give a smaller --dt, e.g. {0.8 * RK4_REAL_LIMIT / lam:.1g}")
    lw = p.body_half_pivot_distance
    b1, b2 = P_BOGIE_BOUNCE
    xd = keep_xd
    outputs = {
        "body_centre": xd[:, P_BODY_BOUNCE] / p.body_mass,
        "body_pivot1": xd[:, P_BODY_BOUNCE] / p.body_mass + lw * xd[:, P_BODY_PITCH] / p.body_inertia,
        "body_pivot2": xd[:, P_BODY_BOUNCE] / p.body_mass - lw * xd[:, P_BODY_PITCH] / p.body_inertia,
        "bogie1": xd[:, b1] / p.bogie_mass,
        "bogie2": xd[:, b2] / p.bogie_mass,
    }
    for a in range(N_AXLES):
        outputs[f"deflection_axle{a + 1}"] = keep_x[:, Q_AXLE[a]]
    t = dt * stride * np.arange(n_out)
    rail = track.profile(V * t[:, None] + p.axle_delays[None, :])
    nan = np.full((n_out, N_AXLES), np.nan)
    names = list(outputs)
    peaks = dict(zip(names, (float(v) for v in peak)))
    wall, cpu = time.perf_counter() - t_wall, time.thread_time() - t_cpu
    dur = float(dt * n)
    f_rms = np.sqrt(force_sq / (n + 1))
    summary = ride_summary_head("element", V, dt, n, stride, body, output_samples=t.size)
    summary.update({
        "bogie1_accel_max_m_per_s2": peaks["bogie1"],
        "bogie2_accel_max_m_per_s2": peaks["bogie2"],
        "body_pivot_accel_max_m_per_s2": max(peaks["body_pivot1"], peaks["body_pivot2"]),
        "deflection_max_m": max(peaks[f"deflection_axle{a + 1}"] for a in range(N_AXLES)),
        "bogie1_accel_rms_m_per_s2": float(np.sqrt(bogie_sq[0] / (n + 1))),
        "bogie2_accel_rms_m_per_s2": float(np.sqrt(bogie_sq[1] / (n + 1))),
        "spring_force_rms_N": [float(v) for v in f_rms],
        "spring_force_rms_mean_N": float(np.mean(f_rms)),
        "slider_work_J": [float(v) for v in work],
        "element_stuck_stiffness_N_per_m": k_stuck,
        "element_sliders": int(spring.stiffness.size),
        "stiffest_rate_dt": lam * dt,
    })
    summary.update(ride_timing(dur, wall, cpu, kernel))
    summary.update({"element": config.element or None, "element_spring_digest": element.info.get("spring_digest")})
    for arr in (t, keep_x, keep_f, rail, nan, *outputs.values()):
        arr.setflags(write=False)
    res = RideResult(config, t, outputs, nan, nan, rail, keep_x, np.zeros(0), np.zeros((0, N_AXLES)),
                     np.zeros((0, N_AXLES)), None, summary)
    object.__setattr__(res, "spring_force", keep_f)
    return res


def write_element_ride(result: RideResult, track, out_dir) -> dict:
    """ride.csv (the outputs of :func:`leafspring.vehicle.outputs.write_ride` plus the force of one spring per
    axle), track.csv, summary.json, ride_body.png and ride_element.png (force against deflection per axle)."""
    from pathlib import Path

    from leafspring.io import save_figure, write_csv, write_json

    from leafspring.vehicle.outputs import describe_track
    from leafspring.vehicle.plots import plot_long

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    r = result
    cols = ["t_s"] + [f"{k}_m" if k.startswith("deflection_") else f"{k}_accel_m_per_s2" for k in r.outputs]
    cols += [f"spring_force_axle{a + 1}_N" for a in range(N_AXLES)]
    write_csv(out / "ride.csv", cols, [r.t] + list(r.outputs.values()) + [r.spring_force[:, a] for a in range(N_AXLES)])
    from leafspring.vehicle.track import GRID_SPACING

    spacing = max(GRID_SPACING, r.config.speed * float(r.t[1] - r.t[0])) if r.t.size > 1 else GRID_SPACING
    xs = np.arange(0.0, track.length, spacing)
    write_csv(out / "track.csv", ["x_m", "irregularity_m"], [xs, track.profile(xs)])
    summary = dict(r.summary)
    summary["config"] = asdict(r.config)
    summary["track"] = describe_track(track)
    write_json(out / "summary.json", summary)
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.6))
    plot_long(ax, r.t, r.outputs["body_centre"], lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("body vertical acceleration [m/s$^2$]")
    ax.set_title(f"Wagon body centre, V = {r.config.speed:g} m/s (element)")
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.14, top=0.91)
    save_figure(fig, out / "ride_body.png", tight=False)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    m = min(r.t.size, 20000)
    for a in range(N_AXLES):
        ax.plot(1e3 * r.outputs[f"deflection_axle{a + 1}"][:m], 1e-3 * r.spring_force[:m, a], lw=0.5,
                label=f"axle {a + 1}", alpha=0.7)
    ax.set_xlabel("spring deflection about the preload [mm] (bogie point minus rail, < 0 compressed)")
    ax.set_ylabel("force of one spring [kN]")
    ax.set_title("Element force against extension (first samples)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    save_figure(fig, out / "ride_element.png")
    return summary
