"""Ride simulation: the wagon over a rail, linear or with k1, c1 tracked from the surfaces.

:func:`simulate` is the one public integrator (fixed-step RK4, :data:`DEFAULT_DT`); the
numba kernel :func:`leafspring.vehicle._kernels.ride_rk4` supplies the steps.

Integration step
----------------
dt = 1 ms by default. The stiffest mode (bogie pitch/bounce on springs and pivot link,
~24-26 Hz, ``|lambda|`` ~ 165 1/s) gives ``|lambda| dt`` = 0.17, well inside RK4's stability limit
(2.8) and accurate to ~1e-6 per cycle; the rail input is sampled at the half steps RK4 needs.
``tests/test_vehicle.py`` shows 4th-order convergence in dt on a class-1 track at 40 m/s.

Ride outputs
------------
Body vertical acceleration at the centre and above each pivot, bogie vertical
accelerations [m/s^2], spring extensions [m], k1/c1 per axle. ``summary``: RMS and ``max |.|``
of the body centre acceleration and Sperling's Wz (:mod:`leafspring.vehicle.comfort`).
:func:`simulate_with_companion` runs a nonlinear ride and its linear companion on the same
rail; :mod:`leafspring.vehicle.outputs` writes a ride's files.
"""
from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .comfort import ride_summary_head, ride_timing
from .model import N_AXLES, N_STATES, P_BODY_BOUNCE, P_BODY_PITCH, P_BOGIE_BOUNCE, Q_AXLE, WagonModel, WagonParams
from .tracker import PEAK_BAND, SurfaceTable, TrackerSettings, constant_table, grid_coverage, stft_estimates

log = logging.getLogger(__name__)

__all__ = ["RideConfig", "RideResult", "RideDiverged", "simulate", "simulate_with_companion", "output_stride",
           "nearest_output_rates", "DEFAULT_OUTPUT_RATE", "DEFAULT_DT"]

DEFAULT_DT = 1.0e-3       # s, RK4 step (module docstring)
FIXED_POINT_TOL = 1e-2    # RMS relative change of the k1, c1 schedules at which the offline iteration stops
#                           (on rough track it plateaus at ~0.5 %: peak-bin flips between near-equal lines)
FIXED_POINT_MAX_ITER = 30
FIXED_POINT_RELAXATION = 0.5  # under-relaxation: the peak bin can switch between two close lines, which makes
#                               the plain map jump back and forth (a 2-cycle); halving each step damps that
CHUNK_STEPS = 1 << 15     # RK4 steps per kernel call of a streamed ride (buffers of 2 x 3.7 MB)
RK4_REAL_LIMIT = 2.78    # |lambda| dt at which RK4 turns unstable on the negative real axis
DIVERGED_EXTENSION = 1.0  # m: a spring extension beyond this means the integration blew up
DEFAULT_OUTPUT_RATE = 50.0  # Hz, samples kept / written by ``leafspring ride`` unless --output-rate/--full-rate


class RideDiverged(ValueError):
    """The integration blew up (the step is too large for the stiffest mode)."""


def stiffest_rate(model, k1: float, c1: float) -> float:
    """``max |lambda|`` [1/s] of A with every spring at k1, c1."""
    return float(np.max(np.abs(np.linalg.eigvals(model.A(np.full(N_AXLES, k1), np.full(N_AXLES, c1))))))


@dataclass(frozen=True)
class RideConfig:
    """What a ride simulation needs besides the track (SI units).

    Attributes
    ----------
    mode : "linear" (constant k1, c1) or "nonlinear" (k1, c1 tracked from ``surfaces``)
    k1, c1 : per spring for the linear mode; None -> the surfaces' means, or the model defaults
    fixed_point : nonlinear only: iterate offline (centred STFT windows) until k1(t), c1(t)
        change by < FIXED_POINT_TOL
    output_rate : Hz, the rate of the histories kept in the result (every step if None); must
        divide 1/dt. The summary and the tracker always use every step.
    """

    speed: float = 10.0
    mode: str = "linear"
    k1: float | None = None
    c1: float | None = None
    dt: float = DEFAULT_DT
    params: WagonParams = WagonParams()
    tracker: TrackerSettings = TrackerSettings()
    fixed_point: bool = False
    output_rate: float | None = None

    def __post_init__(self):
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError(f"speed {float(self.speed)!r} m/s must be positive")
        if self.mode not in ("linear", "nonlinear"):
            raise ValueError(f"mode {self.mode!r}: 'linear' or 'nonlinear'")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"dt {float(self.dt)!r} s must be positive")
        output_stride(self.output_rate, self.dt)


@dataclass(frozen=True, eq=False)
class RideResult:
    """Histories and summary of one ride; arrays are read-only views.

    At the output rate (``config.output_rate``; every step if None), n samples:
    t : (n,) [s]; outputs : dict name -> (n,) (see :meth:`WagonModel.output_matrices`);
    k1, c1 : (n, 4) per-spring values in force; rail : (n, 4) rail displacement under each
    axle [m]; x : (n, 14) states. Per k1/c1 update: update_t (n_upd,) [s], update_amp [m] /
    update_freq [Hz] (n_upd, 4): tracker estimates (NaN where none), update_k1, update_c1
    (n_upd, 4): the values in force from then on. ``summary`` is over every integration step.
    """

    config: RideConfig
    t: np.ndarray
    outputs: dict
    k1: np.ndarray
    c1: np.ndarray
    rail: np.ndarray
    x: np.ndarray
    update_t: np.ndarray
    update_amp: np.ndarray
    update_freq: np.ndarray
    tracker_samples: np.ndarray = None   # (n_samples, 4) spring extensions at the tracker rate [m]
    summary: dict = field(default_factory=dict)
    update_k1: np.ndarray = None
    update_c1: np.ndarray = None


@functools.lru_cache(maxsize=8)
def _model(params: WagonParams):
    """The generated model and its kernel bundle :class:`~leafspring.vehicle._kernels.RideSystem`: the
    matrices, the sparsity pattern of A, B and the axle springs' state indices (cached: generation takes ~30 ms)."""
    from ._kernels import RideSystem

    m = WagonModel(params)
    pa = (m.A0 != 0) | np.any(m.Ak != 0, axis=0) | np.any(m.Ac != 0, axis=0)
    pb = (m.B0 != 0) | np.any(m.Bc != 0, axis=0)
    def csr(mask):
        rows, cols = np.nonzero(mask)                  # row-major order
        rowptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=mask.shape[0]))])
        return rowptr.astype(np.int64), cols.astype(np.int64)

    return m, RideSystem(m.A0, m.Ak, m.Ac, m.B0, m.Bc, *csr(pa), *csr(pb), np.array(Q_AXLE, dtype=np.int64))


def _as_table(surfaces) -> SurfaceTable | None:
    """``surfaces`` (a :class:`leafspring.fem.surfaces.Surfaces`) as the kernel's :class:`SurfaceTable`
    (a SurfaceTable or None as given)."""
    if surfaces is None or isinstance(surfaces, SurfaceTable):
        return surfaces
    return SurfaceTable.from_surfaces(surfaces)


def _round_step(dt: float) -> float:
    """The largest of 1, 2, 5 x 10^k not above dt."""
    e = math.floor(math.log10(dt))
    for m in (5, 2, 1):
        if m * 10.0**e <= dt:
            return m * 10.0**e
    return 10.0**e


def output_stride(output_rate, dt: float) -> int:
    """Integration steps per output sample for ``output_rate`` [Hz] (None: every step).

    Raises ValueError unless 0 < output_rate <= 1/dt and output_rate divides 1/dt.
    """
    if output_rate is None:
        return 1
    rate = float(output_rate)
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"output rate {rate!r} Hz must be positive")
    full = 1.0 / dt
    if rate > full * (1 + 1e-9):
        raise ValueError(f"output rate {rate:g} Hz is above the integration rate 1/dt = {full:g} Hz")
    stride = int(round(full / rate))
    if abs(stride * rate * dt - 1) > 1e-9:
        raise ValueError(f"output rate {rate:g} Hz must divide the integration rate 1/dt = {full:g} Hz "
                         f"(e.g. {' or '.join(f'{r:.12g}' for r in nearest_output_rates(rate, dt))} Hz)")
    return stride


def _divides(rate: float, dt: float) -> bool:
    """Whether ``rate`` [Hz] is 1/dt divided by a whole number (the test of :func:`output_stride`)."""
    stride = int(round(1.0 / (dt * rate)))
    return stride >= 1 and abs(stride * rate * dt - 1) <= 1e-9


def nearest_output_rates(rate: float, dt: float) -> list:
    """Accepted output rates [Hz] near ``rate``, as short decimals that pass :func:`output_stride`.

    First 1/dt divided by the whole number nearest 1/(dt rate), in the fewest digits that still pass
    (1/dt = 1000 Hz: 30.303 Hz is not accepted, 1000/33 = 30.3030303 Hz is); then, if it differs, the
    nearest rate that is a round number of at most 4 significant digits (31.25 Hz = 1000/32).
    """
    full = 1.0 / dt
    stride = max(1, int(round(full / rate)))

    def short(s, digits=12):
        for d in range(1, digits + 1):
            v = float(f"{full / s:.{d}g}")
            if _divides(v, dt) and int(round(full / v)) == s:
                return v
        return None

    out = [short(stride) or full / stride]
    for k in range(1, 4 * stride + 100):  # outward from the nearest stride: rates nearest first
        cands = [s for s in (stride - k, stride + k) if s >= 1]
        cands.sort(key=lambda s: abs(full / s - rate))
        found = [v for v in (short(s, 4) for s in cands) if v is not None]
        if found:
            if found[0] != out[0]:
                out.append(found[0])
            break
    if short(stride, 4) is not None:  # the nearest stride is itself a round number
        out = out[:1]
    return out


def simulate(track, config: RideConfig, surfaces=None, *, duration: float | None = None,
             x0=None, chunk_steps: int = CHUNK_STEPS) -> RideResult:
    """Run the wagon over ``track`` at ``config.speed``.

    The integration streams: the kernel runs ``chunk_steps`` steps at a time into reused
    buffers; the summary (RMS, maxima, Sperling) and the tracker use every step, the histories
    kept in the result are every ``config.output_rate``-th-of-a-second sample (all steps if
    None). Memory: the output samples, the tracker samples, the body-centre acceleration at
    every step (Sperling's spectrum needs it: 8 bytes a step) and one chunk.

    Parameters
    ----------
    track : a track of :mod:`leafspring.vehicle.track` (``slope(x)``, ``profile(x)``, ``length``)
    config : RideConfig
    surfaces : Surfaces or SurfaceTable, optional
        Needed for the nonlinear mode; in the linear mode its means give k1, c1 unless set.
    duration : float, optional, [s]
        Default: until the leading axle reaches the end of the track.
    x0 : ndarray (14,), optional
        Initial state about equilibrium (default 0: at rest in equilibrium on a level rail).
    chunk_steps : int
        Steps per kernel call (results do not depend on it, bit for bit).

    Returns
    -------
    RideResult
    """
    from ._kernels import (RideOutputs, RideSchedule, RideState, RideTracker, SurfaceGrid, rail_velocity_half_steps,
                           ride_rk4)
    from .track import GRID_SPACING, RandomTrack

    import scipy.fft  # noqa: F401  (one-time imports stay out of the timings)

    track.slope(np.array([0.0]))   # the rail's samples are the track's, not the ride's, cost: build them first
    wc, ws = config.tracker.window_tables(config.dt)
    model, system = _model(config.params)   # generated from the bond graph once per parameter set (cached)
    t_wall, t_cpu = time.perf_counter(), time.thread_time()
    table = _as_table(surfaces)
    p = config.params
    if config.mode == "nonlinear" and table is None:
        raise ValueError("the nonlinear mode needs surfaces (k1, c1 over amplitude x frequency)")
    k_lin = config.k1 if config.k1 is not None else (table.mean_k1 if table is not None else p.k1)
    c_lin = config.c1 if config.c1 is not None else (table.mean_c1 if table is not None else p.c1)
    V, dt = float(config.speed), float(config.dt)
    stride = output_stride(config.output_rate, dt)
    if duration is None:
        duration = (track.length - p.length) / V
    n = int(math.floor(duration / dt + 1e-9))
    if n < 1:
        raise ValueError(f"track of {track.length} m is too short for the {p.length:.1f} m wagon at {V} m/s")
    dec, hop, nwin, kmin, kmax, df = config.tracker.discrete(dt)
    per_update = dec * hop
    n_upd = n // per_update + 1
    tab = table if table is not None else constant_table(k_lin, c_lin)
    sched_k = np.full((n_upd, N_AXLES), float(k_lin))
    sched_c = np.full((n_upd, N_AXLES), float(c_lin))
    x0 = np.zeros(N_STATES) if x0 is None else np.asarray(x0, dtype=float)
    idx = system.axle_states
    chunk = max(1, int(chunk_steps))
    lw = p.body_half_pivot_distance
    names = list(model.output_matrices(k_lin, c_lin)[0])

    def outputs_of(xs, xd):
        b1, b2 = P_BOGIE_BOUNCE
        out = {
            "body_centre": xd[:, P_BODY_BOUNCE] / p.body_mass,
            "body_pivot1": xd[:, P_BODY_BOUNCE] / p.body_mass + lw * xd[:, P_BODY_PITCH] / p.body_inertia,
            "body_pivot2": xd[:, P_BODY_BOUNCE] / p.body_mass - lw * xd[:, P_BODY_PITCH] / p.body_inertia,
            "bogie1": xd[:, b1] / p.bogie_mass,
            "bogie2": xd[:, b2] / p.bogie_mass,
        }
        for a in range(N_AXLES):
            out[f"deflection_axle{a + 1}"] = xs[:, Q_AXLE[a]]
        return out

    kernel_time = [0.0, 0.0]   # wall, CPU of this thread
    n_out = n // stride + 1
    out_steps = stride * np.arange(n_out)

    fast_rail = isinstance(track, RandomTrack)
    if fast_rail:
        grid = track.samples()
    out_states = np.array([P_BODY_BOUNCE, P_BODY_PITCH, *P_BOGIE_BOUNCE], dtype=np.int64)
    tracker = RideTracker(dec, hop, nwin, wc, ws, kmin, kmax, df, PEAK_BAND)
    grid_k1c1 = SurfaceGrid(tab.amplitudes, tab.frequencies, tab.k1, tab.c1)
    delays = np.ascontiguousarray(p.axle_delays, dtype=float)

    def run(online, sk, sc, n=n, timed=True):
        """One pass over the ride, chunk by chunk; returns the kept samples and the full-rate statistics."""
        out_dec = np.empty((n // dec + 1, N_AXLES))
        ok, oc, oa, of = (np.empty((n_upd, N_AXLES)) for _ in range(4))
        x = x0.copy()
        k, c = sk[0].copy(), sc[0].copy()
        acc = np.zeros(N_AXLES)
        out_dec[0] = x[idx]
        ok[0], oc[0], oa[0], of[0] = k, c, np.nan, np.nan
        m_out = n // stride + 1
        keep_x = np.empty((m_out, N_STATES))
        keep_xd = np.empty((m_out, N_STATES))
        body = np.empty(n + 1)                       # body-centre acceleration at every step (Sperling)
        peak = np.zeros(5 + N_AXLES)
        u_half = np.empty((2 * min(chunk, max(n, 0)) + 1, N_AXLES))
        schedule = RideSchedule(online, sk, sc)
        state = RideState(x, k, c, acc)
        outs = RideOutputs(stride, p.body_mass, lw, p.body_inertia, p.bogie_mass, out_states, keep_x, keep_xd, body,
                           peak, out_dec, ok, oc, oa, of)
        for g0 in range(0, n, chunk) if n > 0 else [0]:
            nc = min(chunk, n - g0)
            uh = u_half[:2 * nc + 1]
            if fast_rail:
                rail_velocity_half_steps(grid["x0"], GRID_SPACING, grid["d1"], grid["d2"], V, dt, g0, nc, delays, uh)
            else:
                th = 0.5 * dt * np.arange(2 * g0, 2 * (g0 + nc) + 1)
                uh[:] = track.slope(V * th[:, None] + p.axle_delays[None, :]) * V
            if not np.all(np.isfinite(uh)):
                raise ValueError("rail slope not finite along the run (track shorter than the run?)")
            t_k, c_k = time.perf_counter(), time.thread_time()
            ride_rk4(system, tracker, grid_k1c1, schedule, state, outs, uh, dt, g0, nc)
            if timed:
                kernel_time[0] += time.perf_counter() - t_k
                kernel_time[1] += time.thread_time() - c_k
            if not (np.all(np.isfinite(x)) and np.max(np.abs(x[idx])) < DIVERGED_EXTENSION):
                lam = stiffest_rate(model, max(tab.k1.max(), k_lin), max(tab.c1.max(), c_lin))
                raise RideDiverged(
                    f"the ride diverged by t = {(g0 + nc) * dt:.1f} s: dt = {dt:g} s is too large for the stiffest "
                    f"mode with k1, c1 up to {max(tab.k1.max(), k_lin):.3g} N/m, {max(tab.c1.max(), c_lin):.3g} N s/m "
                    f"(|lambda| dt = {lam * dt:.2f}, RK4 is stable below {RK4_REAL_LIMIT}); give a smaller --dt, "
                    f"e.g. {_round_step(0.8 * RK4_REAL_LIMIT / lam):g}")
        peaks = dict(zip(names, (float(v) for v in peak)))
        return keep_x, keep_xd, body, peaks, out_dec, ok, oc, oa, of

    online = config.mode == "nonlinear"
    if online:
        lam = stiffest_rate(model, float(tab.k1.max()), float(tab.c1.max()))
        if lam * dt > RK4_REAL_LIMIT:
            log.warning("dt = %g s may be too large: with the surfaces' largest k1, c1 the stiffest mode has "
                        "|lambda| dt = %.2f (RK4 is stable below %.2f)", dt, lam * dt, RK4_REAL_LIMIT)
    if not ride_rk4.signatures:        # load the compiled kernel (numba cache) outside the timings
        t_jit, c_jit = time.perf_counter(), time.thread_time()
        run(online, sched_k, sched_c, n=0, timed=False)
        t_wall += time.perf_counter() - t_jit
        t_cpu += time.thread_time() - c_jit
    out_x, xdot, body, peak, out_dec, ok, oc, oa, of = run(online, sched_k, sched_c)
    iterations = 0
    change = float("nan")
    if online and config.fixed_point:
        for iterations in range(1, FIXED_POINT_MAX_ITER + 1):
            amp, fr = stft_estimates(out_dec, config.tracker, dt, alignment="centred")
            new_k, new_c = ok.copy(), oc.copy()
            good = np.isfinite(amp)
            kk, cc = tab.lookup(np.where(good, amp, 1.0), np.where(good, fr, 1.0))
            new_k[good] += FIXED_POINT_RELAXATION * (kk[good] - ok[good])
            new_c[good] += FIXED_POINT_RELAXATION * (cc[good] - oc[good])
            # RMS over the updates (a max-norm never settles: the peak bin of some window can sit
            # on the edge between two nearly equal lines and flip)
            change = max(np.sqrt(np.mean(((new_k - ok) / ok) ** 2)), np.sqrt(np.mean(((new_c - oc) / oc) ** 2)))
            out_x, xdot, body, peak, out_dec, ok, oc, _, _ = run(False, new_k, new_c)
            oa, of = np.where(good, amp, np.nan), np.where(good, fr, np.nan)
            log.info("fixed-point iteration %d: RMS relative change of k1, c1 %.2e", iterations, change)
            if change < FIXED_POINT_TOL:
                break
        else:
            log.warning("fixed-point iteration did not converge in %d iterations", FIXED_POINT_MAX_ITER)

    t = dt * out_steps
    upd_of_step = np.minimum(out_steps // per_update, n_upd - 1)
    k_hist, c_hist = ok[upd_of_step], oc[upd_of_step]
    # steps each update is in force (for the means over every step)
    weight = np.full(n_upd, float(per_update))
    weight[-1] = n + 1 - (n_upd - 1) * per_update
    # outputs from dx/dt at the kept steps (the kernel stores it, with the k1, c1 in force there)
    outputs = outputs_of(out_x, xdot)
    assert list(outputs) == names
    rail = track.profile(V * t[:, None] + p.axle_delays[None, :])
    for arr in (t, out_x, k_hist, c_hist, rail, out_dec, *outputs.values()):
        arr.setflags(write=False)
    coverage = {"outside_fraction": 0.0, "amplitude_range_m": [math.nan] * 2, "frequency_range_Hz": [math.nan] * 2,
                "advice": None}
    if online:
        coverage = grid_coverage(tab.amplitudes, tab.frequencies, oa, of)
    sim_wall, sim_cpu = time.perf_counter() - t_wall, time.thread_time() - t_cpu
    duration_s = float(dt * n)
    summary = ride_summary_head(config.mode, V, dt, n, stride, body, output_samples=t.size)
    summary.update({
        "bogie1_accel_max_m_per_s2": peak["bogie1"],
        "bogie2_accel_max_m_per_s2": peak["bogie2"],
        "body_pivot_accel_max_m_per_s2": max(peak["body_pivot1"], peak["body_pivot2"]),
        "deflection_max_m": max(peak[f"deflection_axle{a + 1}"] for a in range(N_AXLES)),
        "k1_linear_N_per_m": float(k_lin),
        "c1_linear_N_s_per_m": float(c_lin),
        "k1_mean_N_per_m": float(np.mean(weight @ ok) / (n + 1)),
        "c1_mean_N_s_per_m": float(np.mean(weight @ oc) / (n + 1)),
        "k1_range_N_per_m": [float(ok.min()), float(ok.max())],
        "c1_range_N_s_per_m": [float(oc.min()), float(oc.max())],
        "tracker_outside_grid_fraction": coverage["outside_fraction"],
        "tracker_amplitude_range_m": coverage["amplitude_range_m"],
        "tracker_frequency_range_Hz": coverage["frequency_range_Hz"],
        "tracker_grid_advice": coverage["advice"],
        "fixed_point_iterations": iterations,
        "fixed_point_rms_change": change,
    })
    summary.update(ride_timing(duration_s, sim_wall, sim_cpu, kernel_time))
    summary["surfaces"] = None if table is None else table.source
    ut = dt * per_update * np.arange(n_upd)
    for arr in (ok, oc, oa, of, ut):
        arr.setflags(write=False)
    return RideResult(config, t, outputs, k_hist, c_hist, rail, out_x, ut, oa, of, out_dec, summary,
                      update_k1=ok, update_c1=oc)


def simulate_with_companion(track, config: RideConfig, surfaces=None):
    """simulate, and in the nonlinear mode its linear companion on the same rail: (result, companion or None).

    The companion runs on a second thread at the same time (the kernels release the GIL), so on a
    machine with a free core the pair takes about the time of one ride.
    """
    track.slope(np.array([0.0]))        # build the rail's samples once, before the two rides share them
    comp = None
    if config.mode == "nonlinear":
        from concurrent.futures import ThreadPoolExecutor

        table = _as_table(surfaces)
        with ThreadPoolExecutor(1, thread_name_prefix="linear-companion") as pool:
            fut = pool.submit(simulate, track, replace(config, mode="linear", fixed_point=False), table)
            try:
                res = simulate(track, config, table)
            finally:
                comp = fut.result()
    else:
        res = simulate(track, config, surfaces)
    return res, comp
