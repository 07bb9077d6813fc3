"""Wall time of cyclic points and sweeps, 2 workers against 1.

Issue 4. Run from the repository root (not a test)::

    python benchmarks/bench_sweep.py [--repeats 5] [--grid-amplitudes 3] [--out benchmarks/results/sweep.md]

Measured in one run, on this machine:

* one cyclic point, reference spring, default mesh, exactly 3 cycles at 5 Hz after the preload
  (``cyclic_test(..., min_cycles=3, max_cycles=3)``), in this process (one core): median of ``--repeats``;
  the first, compiling call is not counted (numba's cache makes it a load on later runs);
* a small sweep (``--grid-amplitudes`` x 4 frequencies, 5 Hz to 14 Hz) with ``workers=1`` and then
  ``workers=2``: the speed-up of 2 workers over 1 (each worker process loads the compiled kernels once);
* an estimate of the default surface (``leafspring sweep``'s default grid) on 2 cores from the per-point times
  of the small sweep scaled by simulated time (a point costs about preload + cycles / f);
* with ``--full``: the default surface itself, ``run_sweep`` on the default grid with 2 workers (as
  ``leafspring sweep --workers 2 --out DIR``), its wall time and how many points came out steady.

Goals: one point < 5 s on one core; the default surface < 10 min on 2 cores.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import tempfile
import time

import numpy as np

from leafspring.fem.rig import cyclic_test
from leafspring.fem.spring import load_spring
from leafspring.fem.surfaces.sweep import run_sweep
from leafspring.fem.sweep_commands import DEFAULT_AMPLITUDES, DEFAULT_FREQUENCIES, parse_grid
from _table import emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("sweep.md",)


def time_point(spec, repeats):
    cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3)  # compile / load the cache
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3)
        times.append(time.perf_counter() - t0)
    return times


def time_sweep(amps, freqs, workers, point_kwargs=None):
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        s = run_sweep(None, amps, freqs, d, point_kwargs={"max_cycles": 3} if point_kwargs is None else point_kwargs,
                      workers=workers)
        return time.perf_counter() - t0, s


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--grid-amplitudes", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="also run the default surface on 2 workers")
    ap.add_argument("--out", default="benchmarks/results/sweep.md")
    args = ap.parse_args()
    spec = load_spring()
    pt = time_point(spec, args.repeats)
    amps = list(np.linspace(0.005, 0.015, args.grid_amplitudes))
    freqs = [5.0, 8.0, 11.0, 14.0]
    t1, _ = time_sweep(amps, freqs, 1)
    t2, _ = time_sweep(amps, freqs, 2)
    n = len(amps) * len(freqs)
    # default surface estimate: the 1-worker sweep's cost per simulated second (3 cycles / f a point)
    # scaled to the default grid (8 amplitudes x f = 2..15 Hz), divided by the measured 2-worker speed-up
    sim_small = sum(3.0 / f for f in freqs) * len(amps)
    med = statistics.median(pt)
    d_amps = parse_grid(DEFAULT_AMPLITUDES, "amplitudes", "m")
    d_freqs = parse_grid(DEFAULT_FREQUENCIES, "frequencies", "Hz")
    sim_default = len(d_amps) * sum(3.0 / f for f in d_freqs)
    est_default_2 = sim_default * (t1 / sim_small) / (t1 / t2)
    lines = [
        "# Cyclic points and sweeps (issues 4, 10)",
        "",
        f"{datetime.date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f} at the end",
        "",
        "| measurement | value |",
        "|---|---|",
        f"| one point: 3 cycles at 5 Hz, A = 10 mm, default mesh, one core (median of {len(pt)}) | "
        f"{med:.2f} s (min {min(pt):.2f}, max {max(pt):.2f}) |",
        f"| sweep of {n} points (A = {', '.join(f'{a * 1e3:g}' for a in amps)} mm x f = 5, 8, 11, 14 Hz), 1 worker | "
        f"{t1:.1f} s |",
        f"| same sweep, 2 workers | {t2:.1f} s |",
        f"| speed-up of 2 workers over 1 | {t1 / t2:.2f}x |",
        f"| default surface ({len(d_amps)} x {len(d_freqs)} points, 3 cycles each) on 2 cores, estimated from "
        f"the above | {est_default_2 / 60:.1f} min |",
    ]
    if args.full:
        t_full, surf = time_sweep(d_amps, d_freqs, 2, point_kwargs={})
        steady = int(np.sum(surf.grids["steady"]))
        lines.append(f"| default surface measured: `leafspring sweep --workers 2` grid ({len(d_amps)} x {len(d_freqs)} "
                     f"points, until steady or the rig's cycle limit) | {t_full / 60:.1f} min, "
                     f"{steady}/{surf.grids['steady'].size} points steady |")
    lines += [
        "",
        "Goals: one point < 5 s on one core; default surface < 10 min on 2 cores. The estimate scales the "
        "1-worker sweep's cost per simulated second to the default grid's simulated time (3 cycles / f per "
        "point) and divides by the measured speed-up; `leafspring sweep --out DIR` runs the real thing and "
        "records its wall time in surfaces.json.",
        "",
        f"Command: `python {' '.join(__import__('sys').argv)}`",
        "",
    ]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
