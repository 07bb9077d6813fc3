"""Sweep speed, before and after the preload reuse and the mass scaling of slow points, side by side in one run.

Issue 23. Run from the repository root (not a test)::

    python benchmarks/bench_sweep_speed.py [--repeats 3] [--point-repeats 5] [--full [--full-before]]

Measured in one run, on this machine, each pair alternating (before, after, before, after, ...) so that a
change of load hits both:

* one cyclic point, reference spring, default mesh, exactly 3 cycles at 5 Hz, A = 10 mm, in this process
  (one core): from a fresh preload (the preload cache emptied before each run: the code as it was) and from a
  reused one (a sweep's second and later points in a worker); median of ``--point-repeats``;
* README's main job as a whole command (``leafspring sweep --amplitudes 0.00005 0.0004 0.0012 0.02
  --frequencies 0.7 6 --force-channel supports --out DIR``, 2 workers, plots included), before
  (``LEAFSPRING_PRELOAD_CACHE=0`` and ``--mass-scaling-frequency 0``: every point preloads afresh and runs
  unscaled, which is the code as it was, bit for bit) and after (the defaults); median of ``--repeats``;
* with ``--full``: the default grid (``leafspring sweep --force-channel supports --out DIR``, 12 x 17
  points), once after; with ``--full-before`` also once before (about twice as long).

What the scaling changes in S and D is measured apart, point by point: ``benchmarks/mass_scaling.py``.

Goals (issue 23): the default grid < 60 s on 2 cores; one point < 0.4 s on one core.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import leafspring.fem.dynamic_run as dynamic_run
from leafspring.fem.rig import cyclic_test
from leafspring.fem.spring import load_spring
from _table import emit

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("sweep_speed.md",)
MAIN_JOB = ["sweep", "--amplitudes", "0.00005", "0.0004", "0.0012", "0.02", "--frequencies", "0.7", "6",
            "--force-channel", "supports"]
LEAFSPRING = [sys.executable, "-c", "import sys; from leafspring.cli import main; sys.exit(main())"]


def time_points(spec, repeats):
    cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3)  # compile / load the cache; fills the preload cache
    fresh, reused = [], []
    for _ in range(repeats):
        dynamic_run._PRELOADS.clear()
        t0 = time.perf_counter()
        cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3)
        fresh.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3)
        reused.append(time.perf_counter() - t0)
    return fresh, reused


def time_command(args, env_extra):
    env = {**os.environ, **env_extra}
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(LEAFSPRING + args + ["--workers", "2", "--out", os.path.join(d, "s")], check=True, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--point-repeats", type=int, default=5)
    ap.add_argument("--full", action="store_true", help="also time the default grid (after)")
    ap.add_argument("--full-before", action="store_true", help="with --full: the default grid before, too")
    ap.add_argument("--out", default="benchmarks/results/sweep_speed.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    spec = load_spring()
    print("one point, fresh and reused preload ...", flush=True)
    fresh, reused = time_points(spec, args.point_repeats)
    before_env = {"LEAFSPRING_PRELOAD_CACHE": "0"}
    time_command(MAIN_JOB + ["--no-plots"], {})  # numba's on-disk cache warm for the workers
    mj_before, mj_after = [], []
    for r in range(args.repeats):
        print(f"main job, repeat {r + 1}/{args.repeats} ...", flush=True)
        mj_before.append(time_command(MAIN_JOB + ["--mass-scaling-frequency", "0"], before_env))
        mj_after.append(time_command(MAIN_JOB, {}))
    full = full_before = None
    if args.full:
        if args.full_before:
            print("default grid, before ...", flush=True)
            full_before = time_command(["sweep", "--force-channel", "supports", "--mass-scaling-frequency", "0"],
                                       before_env)
        print("default grid ...", flush=True)
        full = time_command(["sweep", "--force-channel", "supports"], {})
    med = statistics.median

    def cell(ts):
        return f"{med(ts):.2f} s (min {min(ts):.2f}, max {max(ts):.2f})"

    lines = ["# Sweep speed before and after (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring, default mesh", "",
             "| measurement | before | after | speed-up |", "|---|---:|---:|---:|",
             f"| one point: 3 cycles at 5 Hz, A = 10 mm, one core (median of {args.point_repeats}); before = a fresh "
             f"preload, after = the preload reused | {cell(fresh)} | {cell(reused)} | {med(fresh) / med(reused):.2f}x |",
             f"| README's main job, whole command, 2 workers (median of {args.repeats}); before = "
             f"`LEAFSPRING_PRELOAD_CACHE=0 ... --mass-scaling-frequency 0` | {cell(mj_before)} | {cell(mj_after)} | "
             f"{med(mj_before) / med(mj_after):.2f}x |"]
    if full is not None:
        b = "-" if full_before is None else f"{full_before:.0f} s"
        ratio = "-" if full_before is None else f"{full_before / full:.2f}x"
        lines.append(f"| the default grid, `leafspring sweep --force-channel supports --out DIR`, whole command, "
                     f"2 workers (once each) | {b} | {full:.0f} s | {ratio} |")
    lines += ["", "Goals: the default grid < 60 s on 2 cores "
              + ("(not timed in this run)" if full is None else f"({'met' if full < 60 else 'not met'}: {full:.0f} s)")
              + f"; one point < 0.4 s on one core ({'met' if med(reused) < 0.4 else 'not met'}: {med(reused):.2f} s "
              f"with the preload reused)."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
