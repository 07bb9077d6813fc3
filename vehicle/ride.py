"""Ride simulation: the wagon over a rail, linear or with k1, c1 tracked from the surfaces.

:func:`simulate` is the one public integrator (fixed-step RK4, :data:`DEFAULT_DT`); the
numba kernel :func:`leafspring.vehicle._kernels.ride_rk4` supplies the steps.

Integration step
----------------
dt = 1 ms by default. The stiffest mode (bogie pitch/bounce on springs and pivot link,
~24-26 Hz, |lambda| ~ 165 1/s) gives |lambda| dt = 0.17, well inside RK4's stability limit
(2.8) and accurate to ~1e-6 per cycle; the rail input is sampled at the half steps RK4 needs.
``tests/test_vehicle.py`` shows 4th-order convergence in dt on a class-1 track at 40 m/s.

Ride outputs
------------
Body vertical acceleration at the centre and above each pivot, bogie vertical
accelerations [m/s^2], spring extensions [m], k1/c1 per axle. ``summary``: RMS and max |.|
of the body centre acceleration and Sperling's Wz (:func:`sperling_wz`).
"""
from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .model import N_AXLES, WagonModel, WagonParams
from .tracker import SurfaceTable, TrackerSettings, constant_table, grid_coverage, stft_estimates

log = logging.getLogger(__name__)

__all__ = ["RideConfig", "RideResult", "simulate", "sperling_wz", "sperling_weighting", "sperling_wz_rms",
           "DEFAULT_DT", "run_ride"]

DEFAULT_DT = 1.0e-3       # s, RK4 step (module docstring)
FIXED_POINT_TOL = 1e-2    # RMS relative change of the k1, c1 schedules at which the offline iteration stops
#                           (on rough track it plateaus at ~0.5 %: peak-bin flips between near-equal lines)
FIXED_POINT_MAX_ITER = 30
FIXED_POINT_RELAXATION = 0.5  # under-relaxation: the peak bin can switch between two close lines, which makes
#                               the plain map jump back and forth (a 2-cycle); halving each step damps that
SPERLING_BAND = (0.5, 30.0)  # Hz, range of Sperling's weighting


@dataclass(frozen=True)
class RideConfig:
    """What a ride simulation needs besides the track (SI units).

    mode : "linear" (constant k1, c1) or "nonlinear" (k1, c1 tracked from ``surfaces``)
    k1, c1 : per spring for the linear mode; None -> the surfaces' means, or the model defaults
    fixed_point : nonlinear only: iterate offline (centred STFT windows) until k1(t), c1(t)
        change by < FIXED_POINT_TOL
    """

    speed: float = 10.0
    mode: str = "linear"
    k1: float | None = None
    c1: float | None = None
    dt: float = DEFAULT_DT
    params: WagonParams = WagonParams()
    tracker: TrackerSettings = TrackerSettings()
    fixed_point: bool = False

    def __post_init__(self):
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError(f"speed {self.speed!r} m/s must be positive")
        if self.mode not in ("linear", "nonlinear"):
            raise ValueError(f"mode {self.mode!r}: 'linear' or 'nonlinear'")
        if not self.dt > 0:
            raise ValueError(f"dt {self.dt!r} s must be positive")


@dataclass(frozen=True, eq=False)
class RideResult:
    """Histories and summary of one ride; arrays are read-only views.

    t : (n,) [s]; outputs : dict name -> (n,) (see :meth:`WagonModel.output_matrices`);
    k1, c1 : (n, 4) per-spring values in force; rail : (n, 4) rail displacement under each
    axle [m]; x : (n, 14) states; update_t (n_upd,) [s], update_amp [m] / update_freq [Hz]
    (n_upd, 4): tracker estimates per k1/c1 update (NaN where none).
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


@functools.lru_cache(maxsize=8)
def _model(params: WagonParams):
    """The generated model and the sparsity pattern of A, B (cached: generation takes ~30 ms)."""
    m = WagonModel(params)
    pa = (m.A0 != 0) | np.any(m.Ak != 0, axis=0) | np.any(m.Ac != 0, axis=0)
    pb = (m.B0 != 0) | np.any(m.Bc != 0, axis=0)
    def csr(mask):
        rows, cols = np.nonzero(mask)                  # row-major order
        rowptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=mask.shape[0]))])
        return rowptr.astype(np.int64), cols.astype(np.int64)

    object.__setattr__(m, "pattern", (*csr(pa), *csr(pb)))
    return m


def _as_table(surfaces) -> SurfaceTable | None:
    if surfaces is None or isinstance(surfaces, SurfaceTable):
        return surfaces
    return SurfaceTable.from_surfaces(surfaces)


def simulate(track, config: RideConfig, surfaces=None, *, duration: float | None = None,
             x0=None) -> RideResult:
    """Run the wagon over ``track`` at ``config.speed``.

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

    Returns
    -------
    RideResult
    """
    from ._kernels import ride_rk4

    import scipy.fft  # noqa: F401  (one-time imports stay out of the timings)

    track.slope(np.array([0.0]))   # the rail's samples are the track's, not the ride's, cost: build them first
    wc, ws = config.tracker.window_tables(config.dt)
    model = _model(config.params)   # generated from the bond graph once per parameter set (cached)
    t_wall, t_cpu = time.perf_counter(), time.thread_time()
    table = _as_table(surfaces)
    p = config.params
    if config.mode == "nonlinear" and table is None:
        raise ValueError("the nonlinear mode needs surfaces (k1, c1 over amplitude x frequency)")
    k_lin = config.k1 if config.k1 is not None else (table.mean_k1 if table is not None else p.k1)
    c_lin = config.c1 if config.c1 is not None else (table.mean_c1 if table is not None else p.c1)
    V, dt = float(config.speed), float(config.dt)
    if duration is None:
        duration = (track.length - p.length) / V
    n = int(math.floor(duration / dt + 1e-9))
    if n < 1:
        raise ValueError(f"track of {track.length} m is too short for the {p.length:.1f} m wagon at {V} m/s")
    dec, hop, nwin, kmin, kmax, df = config.tracker.discrete(dt)
    th = 0.5 * dt * np.arange(2 * n + 1)
    xs = V * th[:, None] + p.axle_delays[None, :]
    u_half = np.ascontiguousarray(track.slope(xs) * V)
    if not np.all(np.isfinite(u_half)):
        raise ValueError("rail slope not finite along the run (track shorter than the run?)")
    n_upd = n // (dec * hop) + 1
    tab = table if table is not None else constant_table(k_lin, c_lin)
    sched_k = np.full((n_upd, N_AXLES), float(k_lin))
    sched_c = np.full((n_upd, N_AXLES), float(c_lin))
    x0 = np.zeros(14) if x0 is None else np.asarray(x0, dtype=float)
    idx = np.array([10, 11, 12, 13], dtype=np.int64)

    kernel_time = [0.0, 0.0]   # wall, CPU of this thread

    def run(online, sk, sc, n=n, timed=True):
        t_k, c_k = time.perf_counter(), time.thread_time()
        out_x = np.empty((n + 1, 14))
        out_xdot = np.empty((n + 1, 14))
        out_dec = np.empty((n // dec + 1, N_AXLES))
        ok, oc, oa, of = (np.empty((n_upd, N_AXLES)) for _ in range(4))
        ride_rk4(model.A0, model.Ak, model.Ac, model.B0, model.Bc, *model.pattern, x0, u_half, dt, n, idx, dec,
                 hop, nwin, wc, ws, kmin, kmax, df, 2, tab.amplitudes, tab.frequencies, tab.k1, tab.c1, online,
                 sk, sc, out_x, out_xdot, out_dec, ok, oc, oa, of)
        if timed:
            kernel_time[0] += time.perf_counter() - t_k
            kernel_time[1] += time.thread_time() - c_k
        return out_x, out_xdot, out_dec, ok, oc, oa, of

    online = config.mode == "nonlinear"
    if not ride_rk4.signatures:        # load the compiled kernel (numba cache) outside the timings
        t_jit, c_jit = time.perf_counter(), time.thread_time()
        run(online, sched_k, sched_c, n=0, timed=False)
        t_wall += time.perf_counter() - t_jit
        t_cpu += time.thread_time() - c_jit
    out_x, xdot, out_dec, ok, oc, oa, of = run(online, sched_k, sched_c)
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
            out_x, xdot, out_dec, ok, oc, _, _ = run(False, new_k, new_c)
            oa, of = np.where(good, amp, np.nan), np.where(good, fr, np.nan)
            log.info("fixed-point iteration %d: RMS relative change of k1, c1 %.2e", iterations, change)
            if change < FIXED_POINT_TOL:
                break
        else:
            log.warning("fixed-point iteration did not converge in %d iterations", FIXED_POINT_MAX_ITER)

    t = dt * np.arange(n + 1)
    upd_of_step = np.minimum(np.arange(n + 1) // (dec * hop), n_upd - 1)
    k_hist, c_hist = ok[upd_of_step], oc[upd_of_step]
    # outputs from dx/dt at every step (the kernel stores it, with the k1, c1 in force there)
    names = list(model.output_matrices(k_lin, c_lin)[0])
    lw = p.body_half_pivot_distance
    outputs = {
        "body_centre": xdot[:, 0] / p.body_mass,
        "body_pivot1": xdot[:, 0] / p.body_mass + lw * xdot[:, 1] / p.body_inertia,
        "body_pivot2": xdot[:, 0] / p.body_mass - lw * xdot[:, 1] / p.body_inertia,
        "bogie1": xdot[:, 2] / p.bogie_mass,
        "bogie2": xdot[:, 4] / p.bogie_mass,
    }
    for a in range(N_AXLES):
        outputs[f"deflection_axle{a + 1}"] = out_x[:, 10 + a]
    assert list(outputs) == names
    rail = track.profile(V * t[:, None] + p.axle_delays[None, :])
    for arr in (t, out_x, k_hist, c_hist, rail, out_dec, *outputs.values()):
        arr.setflags(write=False)
    acc = outputs["body_centre"]
    coverage = {"outside_fraction": 0.0, "amplitude_range_m": [math.nan] * 2, "frequency_range_Hz": [math.nan] * 2,
                "advice": None}
    if online:
        coverage = grid_coverage(tab.amplitudes, tab.frequencies, oa, of)
    spec = _spectrum(acc, dt)
    sim_wall, sim_cpu = time.perf_counter() - t_wall, time.thread_time() - t_cpu
    summary = {
        "mode": config.mode,
        "speed_m_per_s": V,
        "duration_s": float(t[-1]),
        "dt_s": dt,
        "n_steps": n,
        "body_accel_rms_m_per_s2": float(np.sqrt(np.mean(acc**2))),
        "body_accel_max_m_per_s2": float(np.max(np.abs(acc))),
        "sperling_wz": sperling_wz(acc, dt, _spec=spec),
        "sperling_wz_rms_form": sperling_wz_rms(acc, dt, _spec=spec),
        "bogie1_accel_max_m_per_s2": float(np.max(np.abs(outputs["bogie1"]))),
        "bogie2_accel_max_m_per_s2": float(np.max(np.abs(outputs["bogie2"]))),
        "body_pivot_accel_max_m_per_s2": float(max(np.max(np.abs(outputs["body_pivot1"])),
                                                   np.max(np.abs(outputs["body_pivot2"])))),
        "deflection_max_m": float(max(np.max(np.abs(outputs[f"deflection_axle{a + 1}"])) for a in range(4))),
        "k1_linear_N_per_m": float(k_lin),
        "c1_linear_N_s_per_m": float(c_lin),
        "k1_mean_N_per_m": float(np.mean(k_hist)),
        "c1_mean_N_s_per_m": float(np.mean(c_hist)),
        "k1_range_N_per_m": [float(k_hist.min()), float(k_hist.max())],
        "c1_range_N_s_per_m": [float(c_hist.min()), float(c_hist.max())],
        "tracker_outside_grid_fraction": coverage["outside_fraction"],
        "tracker_amplitude_range_m": coverage["amplitude_range_m"],
        "tracker_frequency_range_Hz": coverage["frequency_range_Hz"],
        "tracker_grid_advice": coverage["advice"],
        "fixed_point_iterations": iterations,
        "fixed_point_rms_change": change,
        "wall_time_s": sim_wall,
        "real_time_factor": float(t[-1] / sim_wall) if sim_wall > 0 else float("inf"),
        "cpu_time_s": sim_cpu,
        "kernel_wall_time_s": kernel_time[0],
        "kernel_cpu_time_s": kernel_time[1],
        "kernel_real_time_factor": float(t[-1] / kernel_time[0]) if kernel_time[0] > 0 else float("inf"),
        "surfaces": None if table is None else table.source,
    }
    ut = dt * dec * hop * np.arange(n_upd)
    return RideResult(config, t, outputs, k_hist, c_hist, rail, out_x, ut, oa, of, out_dec, summary)


# ---------------------------------------------------------------------------------------------
# Sperling's ride index
# ---------------------------------------------------------------------------------------------

def sperling_weighting(f) -> np.ndarray:
    """Sperling's vertical frequency weighting B_v(f) (dimensionless), f in Hz.

    B_v(f) = 0.588 * sqrt[(1.911 f^2 + (0.25 f^2)^2) / ((1 - 0.277 f^2)^2 + (1.563 f - 0.0368 f^3)^2)]

    (Sperling & Betzhold 1956; in this form in V. K. Garg & R. V. Dukkipati, *Dynamics of
    Railway Vehicle Systems*, Academic Press 1984, ch. 11 "ride index"). It is the smooth
    form of the piecewise correction F(f) of the single-frequency formula
    Wz = 0.896 (a^3 F(f) / f)^(1/10) (F = 0.325 f^2 below 5.9 Hz, 400/f^2 to 20 Hz, 1 above):
    B = (0.896^10 F / f)^(1/3) within 3 % over 1-8 Hz and within 20 % up to 20 Hz (the F form is
    piecewise, with a corner at 5.9 Hz).
    """
    f = np.asarray(f, dtype=float)
    f2 = f * f
    num = 1.911 * f2 + (0.25 * f2) ** 2
    den = (1 - 0.277 * f2) ** 2 + (1.563 * f - 0.0368 * f2 * f) ** 2
    return 0.588 * np.sqrt(num / den)


def _spectrum(acc, dt):
    a = np.asarray(acc, dtype=float)
    a = a - a.mean()
    n = a.size
    from scipy.fft import rfft

    X = rfft(a)
    amp = 2.0 * np.abs(X) / n          # one-sided sine amplitudes of the spectral lines
    if n % 2 == 0:
        amp[-1] /= 2
    f = np.fft.rfftfreq(n, dt)
    sel = (f >= SPERLING_BAND[0]) & (f <= SPERLING_BAND[1])
    return f[sel], amp[sel]


def sperling_wz(acc, dt: float, *, _spec=None) -> float:
    """Sperling's ride index Wz, vertical, spectral form (3rd power, 10th root).

    Wz = [ sum_i (a_i B_v(f_i))^3 ]^(1/10), a_i in **cm/s^2**: the sine amplitudes of the
    spectral lines of the acceleration record (rectangular-window FFT of the whole record,
    mean removed), over 0.5-30 Hz. For one sine of amplitude a this is the classical
    Wz = (a^3 B^3)^(1/10) (Sperling & Betzhold 1956; Garg & Dukkipati 1984, ch. 11; the
    spectral sum as in M. Dumitriu & D. I. Stanica, Appl. Sci. 11 (2021) 3953). Note the sum
    of cubes depends on the record's line spacing for a broadband signal (longer records give
    smaller Wz); :func:`sperling_wz_rms` is the record-length-independent 2nd-power form.
    """
    f, amp = _spectrum(acc, dt) if _spec is None else _spec
    return float(np.sum((100.0 * amp * sperling_weighting(f)) ** 3) ** 0.1)


def sperling_wz_rms(acc, dt: float, *, _spec=None) -> float:
    """Wz from the B_v-weighted RMS acceleration: Wz = (100 sqrt(2) a_w,rms)^0.3, a_w,rms in m/s^2.

    Equal to :func:`sperling_wz` for one sine (a_w,rms = a B / sqrt 2): the "2nd power,
    6.67th root" form, i.e. Wz = 4.42 a_w,rms^0.3.
    """
    f, amp = _spectrum(acc, dt) if _spec is None else _spec
    aw_rms = np.sqrt(np.sum((amp * sperling_weighting(f)) ** 2) / 2)
    return float((100.0 * np.sqrt(2.0) * aw_rms) ** 0.3)


# ---------------------------------------------------------------------------------------------
# Writing a ride's results
# ---------------------------------------------------------------------------------------------

def write_ride(result: RideResult, track, out_dir, *, companion: RideResult | None = None) -> dict:
    """Write ride.csv, k1c1.csv, track.csv, summary.json and the plots into ``out_dir``.

    ``companion``: the linear ride on the same track, overlaid in the Fig. 23-like plot.
    Returns the summary written.
    """
    from pathlib import Path

    from leafspring.io import write_csv, write_json

    from . import plots

    out = Path(out_dir)
    r = result
    cols = ["t_s"] + [f"{k}_accel_m_per_s2" for k in list(r.outputs)[:5]] + \
        [f"{k}_m" for k in list(r.outputs)[5:]]
    write_csv(out / "ride.csv", cols, [r.t] + list(r.outputs.values()))
    write_csv(out / "k1c1.csv", ["t_s"] + [f"k1_axle{a + 1}_N_per_m" for a in range(4)]
              + [f"c1_axle{a + 1}_N_s_per_m" for a in range(4)],
              [r.t] + [r.k1[:, a] for a in range(4)] + [r.c1[:, a] for a in range(4)])
    x = np.arange(0.0, track.length, 0.05)
    write_csv(out / "track.csv", ["x_m", "irregularity_m"], [x, track.profile(x)])
    summary = dict(r.summary)
    summary["config"] = asdict(r.config)
    summary["track"] = describe_track(track)
    if companion is not None:
        summary["linear_companion"] = {k: companion.summary[k] for k in
                                       ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz")}
    write_json(out / "summary.json", summary)
    plots.ride_figures(r, track, out, companion=companion)
    return summary


def describe_track(track) -> dict:
    d = {"type": type(track).__name__, "length_m": float(track.length)}
    for k in ("track_class", "seed", "convention", "height", "bump_length", "position", "amplitude", "wavelength"):
        if hasattr(track, k):
            d[k] = getattr(track, k)
    if hasattr(track, "amplitudes"):
        d["n_lines"] = int(track.amplitudes.size)
        d["band_cycles_per_m"] = [float(track.frequencies[0]), float(track.frequencies[-1])]
    return d


def run_ride(track, config: RideConfig, surfaces=None, out_dir=None):
    """simulate (and, in the nonlinear mode, its linear companion); write if ``out_dir``."""
    res = simulate(track, config, surfaces)
    comp = None
    if config.mode == "nonlinear":
        comp = simulate(track, replace(config, mode="linear", fixed_point=False), surfaces)
    if out_dir is not None:
        write_ride(res, track, out_dir, companion=comp)
    return res, comp
