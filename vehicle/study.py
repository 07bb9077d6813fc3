"""Parametric ride study: speeds x track classes x {linear, nonlinear}, on local processes or Dask.

Every class uses one rail realisation (same seed and length) for all speeds and both modes,
so the curves against speed differ only by speed and suspension model. The rides run through
:func:`leafspring.executor.run_tasks`, the executor of the surfaces sweep: in this process,
on local 'spawn' worker processes (which die with their parent), or on a Dask cluster. Each
ride keeps only its summary (the histories are sampled at ~1 Hz and dropped).
"""
from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["StudyCase", "run_study", "STUDY_COLUMNS", "DEFAULT_SPEEDS"]

DEFAULT_SPEEDS = tuple(float(v) for v in range(5, 41, 5))   # m/s
STUDY_COLUMNS = ("track_class", "speed_m_per_s", "mode", "body_accel_rms_m_per_s2", "body_accel_max_m_per_s2",
                 "sperling_wz", "sperling_wz_rms_form", "body_pivot_accel_max_m_per_s2",
                 "bogie1_accel_max_m_per_s2", "bogie2_accel_max_m_per_s2", "deflection_max_m",
                 "k1_mean_N_per_m", "c1_mean_N_s_per_m", "tracker_outside_grid_fraction",
                 "tracker_amplitude_p1_m", "tracker_amplitude_p99_m", "tracker_frequency_p1_Hz",
                 "tracker_frequency_p99_Hz", "duration_s", "wall_time_s", "real_time_factor")


@dataclass(frozen=True)
class StudyCase:
    """One ride of the study (plain data: it travels to a worker process)."""

    track_class: int
    speed: float
    mode: str
    length: float
    seed: int
    surfaces: str | None
    k1: float | None = None
    c1: float | None = None
    dt: float = 1e-3
    class_constants: str = "paper"


@functools.lru_cache(maxsize=8)
def _track(track_class, length, seed, constants="paper"):
    from .track import random_track

    return random_track(track_class, length, seed, constants=constants)


@functools.lru_cache(maxsize=2)
def _surfaces(path):
    from leafspring.fem.surfaces import load

    from .tracker import SurfaceTable

    return SurfaceTable.from_surfaces(load(path))


def run_case(case: StudyCase) -> dict:
    """Simulate one case; returns its row (:data:`STUDY_COLUMNS`)."""
    from .ride import RideConfig, simulate

    surf = _surfaces(case.surfaces) if case.surfaces else None
    keep_rate = 1.0 / (case.dt * max(1, round(1.0 / case.dt)))     # ~1 Hz: only the summary is used
    cfg = RideConfig(speed=case.speed, mode=case.mode, k1=case.k1, c1=case.c1, dt=case.dt, output_rate=keep_rate)
    res = simulate(_track(case.track_class, case.length, case.seed, case.class_constants), cfg, surf)
    s = res.summary
    row = {"track_class": case.track_class, "speed_m_per_s": case.speed, "mode": case.mode}
    (s["tracker_amplitude_p1_m"], s["tracker_amplitude_p99_m"]) = s["tracker_amplitude_range_m"]
    (s["tracker_frequency_p1_Hz"], s["tracker_frequency_p99_Hz"]) = s["tracker_frequency_range_Hz"]
    row.update({k: s[k] for k in STUDY_COLUMNS[3:]})
    return row


def coverage_advice(rows, surfaces) -> str | None:
    """One warning for a study whose nonlinear rides spend more than 5 % of their time outside the grid:
    which rides, and the amplitudes and frequencies to add (from the rows' tracked 1st-99th percentiles)."""
    from .tracker import COVERAGE_WARN_FRACTION, grid_coverage

    bad = [r for r in rows if r["mode"] == "nonlinear" and r["tracker_outside_grid_fraction"] > COVERAGE_WARN_FRACTION]
    if not bad:
        return None
    tab = _surfaces(str(surfaces))
    amp = [r[k] for r in bad for k in ("tracker_amplitude_p1_m", "tracker_amplitude_p99_m")]
    freq = [r[k] for r in bad for k in ("tracker_frequency_p1_Hz", "tracker_frequency_p99_Hz")]
    cov = grid_coverage(tab.amplitudes, tab.frequencies, amp, freq)
    worst = max(bad, key=lambda r: r["tracker_outside_grid_fraction"])
    head = (f"{len(bad)} of the nonlinear rides spend more than {100 * COVERAGE_WARN_FRACTION:.0f} % of their tracked "
            f"time outside the surfaces' grid (worst: class {worst['track_class']} at {worst['speed_m_per_s']:g} m/s, "
            f"{100 * worst['tracker_outside_grid_fraction']:.0f} %), held at its edge values")
    (a0, a1), (f0, f1) = cov["amplitude_range_m"], cov["frequency_range_Hz"]
    return (head + f"; those rides tracked A {a0:.2g}-{a1:.2g} m, f {f0:.2g}-{f1:.2g} Hz (1st-99th percentile)"
            + (f": add {', '.join(cov['add'])} to the sweep." if cov["add"] else "."))


def run_study(classes=(1, 2, 3, 4, 5, 6), speeds=DEFAULT_SPEEDS, modes=("linear", "nonlinear"), *,
              length=1000.0, seed=0, surfaces=None, k1=None, c1=None, dt=1e-3, workers=None,
              scheduler=None, class_constants="paper", progress=None) -> list:
    """Run the study; returns rows sorted by (class, mode, speed).

    Parameters
    ----------
    surfaces : str or Path, optional
        A sweep folder or surfaces.csv; required for the nonlinear mode (its means are then the
        linear k1, c1 unless ``k1``/``c1`` are given). Workers read it by path (a Dask cluster's
        workers must see the same file system).
    workers : int, optional
        Local worker processes (default: the cores available); 1 runs in this process.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (or Client) to run the rides on instead; exclusive with workers.
    progress : callable(done, total), optional
    """
    from leafspring.executor import run_tasks

    if "nonlinear" in modes and surfaces is None:
        raise ValueError("the nonlinear mode needs surfaces; give surfaces= or modes=('linear',)")
    if workers is not None and scheduler is not None:
        raise ValueError("give either workers (local processes) or scheduler (Dask cluster), not both")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers {workers!r} must be a positive integer")
    if not (length > 0 and math.isfinite(length)):
        raise ValueError(f"track length {float(length)!r} m must be positive")
    cases = [StudyCase(int(c), float(v), m, float(length), int(seed), None if surfaces is None else str(surfaces),
                       k1, c1, dt, class_constants) for c in classes for m in modes for v in speeds]
    total = len(cases)
    if progress:
        progress(0, total)
    rows = []

    def finished(case, outcome):
        rows.append(outcome())
        if progress:
            progress(len(rows), total)

    executor = run_tasks([(c, run_case, (c,), None) for c in cases], finished, workers=workers,
                         scheduler=scheduler)
    log.info("ride-study: %d rides on %s", total, executor)
    rows.sort(key=lambda r: (r["track_class"], r["mode"], r["speed_m_per_s"]))
    return rows


def write_study(rows, out_dir, meta: dict) -> None:
    """study.csv, study.json and the plots."""
    from pathlib import Path

    from leafspring.io import write_csv, write_json

    from .plots import study_figures

    out = Path(out_dir)
    cols = [np.array([r[c] for r in rows], dtype=object if c == "mode" else float) for c in STUDY_COLUMNS]
    cols[0] = np.array([str(r["track_class"]) for r in rows])
    cols[2] = np.array([r["mode"] for r in rows])
    write_csv(out / "study.csv", list(STUDY_COLUMNS), cols)
    write_json(out / "study.json", {"meta": meta, "rows": rows})
    study_figures(rows, out)
