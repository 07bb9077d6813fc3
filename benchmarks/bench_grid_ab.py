"""The default grid with this install against another, whole commands alternating, and their surfaces point by point.

Issue 23. Run from the repository root (not a test)::

    python benchmarks/bench_grid_ab.py --before OLD_PYTHON [--rounds 2]

``--before PYTHON``: an interpreter with another checkout of leafspring installed (the code before a change). Each
round runs ``leafspring sweep --force-channel supports --out DIR`` (the default 12 x 17 grid, 2 workers, plots
included) once with each install, its own defaults, the order reversed every other round (before, after, after,
before, ...) so that a drift of this shared machine's speed hits both alike; each in a scratch folder, so each
interpreter imports its own install, and after one warm-up run of each (numba's on-disk cache). The wall times are
medians over the rounds. The surfaces of the two installs (supports channel) are compared point by point: the
largest relative changes of S and D, by point; then those of the actuator channel (the sweep's default channel,
which carries the spring's inertia), which each install writes from the same point files (``--force-channel
actuator`` on the first round's folder reuses its FE runs; not timed).

Goals (issue 23): the default grid < 60 s on 2 cores, with S within 0.5 % and D within 2 % of the code before.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import tempfile
from pathlib import Path

from _table import alternate, emit, time_cli
from bench_sweep_speed import compare_surfaces, difference_lines

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("grid_speed.md", "grid_speed_selective.md")
GRID = ["sweep", "--force-channel", "supports", "--workers", "2"]
ACTUATOR = ["sweep", "--force-channel", "actuator", "--workers", "2"]  # run on a folder the grid filled: reuses its points
WARM = ["sweep", "--amplitudes", "0.0004", "--frequencies", "6", "--force-channel", "supports", "--workers", "2",
        "--no-plots"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, metavar="PYTHON",
                    help="an interpreter with the code before a change installed, timed alongside this one")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/results/grid_speed.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    sides = {"before": args.before, "after": sys.executable}
    walls = {k: [] for k in sides}
    with tempfile.TemporaryDirectory() as d:
        for k, py in sides.items():
            time_cli(py, WARM, Path(d) / f"warm_{k}", d)
        for r in range(args.rounds):
            for k in alternate(sides, r):
                print(f"round {r + 1}/{args.rounds}: the default grid, {k} ...", flush=True)
                walls[k].append(time_cli(sides[k], GRID, Path(d) / f"{k}{r}", d))
        rows = compare_surfaces(str(Path(d) / "before0"), str(Path(d) / "after0"))
        for k, py in sides.items():
            time_cli(py, ACTUATOR, Path(d) / f"{k}0", d)
        rows_act = compare_surfaces(str(Path(d) / "before0"), str(Path(d) / "after0"))
    med = {k: statistics.median(v) for k, v in walls.items()}
    ok = all(max(abs(r["dS"]) for r in rr) <= 0.005 and max(abs(r["dD"]) for r in rr) <= 0.02
             for rr in (rows, rows_act))
    lines = ["# The default grid, before and after in one run (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring, default mesh", "",
             "before: the code before the change (`--before`), its defaults; after: this checkout, its defaults. "
             f"{args.rounds} rounds, the two alternating (before, after, after, before, ...).", "",
             "| measurement | before | after | speed-up |", "|---|---:|---:|---:|",
             f"| the default grid, `leafspring sweep --force-channel supports --out DIR`, whole command, 2 workers "
             f"(median of {args.rounds}) [s] | {med['before']:.1f} | {med['after']:.1f} | "
             f"{med['before'] / med['after']:.2f}x |", "",
             "## The surfaces after against before, point by point (supports channel)", "",
             *difference_lines(rows, 8), "",
             "## The same, actuator channel (the sweep's default channel; the spring's inertia included)", "",
             *difference_lines(rows_act, 4)]
    lines += ["", f"Goals: the default grid < 60 s on 2 cores ({'met' if med['after'] < 60 else 'not met'}: "
              f"{med['after']:.1f} s); S within 0.5 % and D within 2 % of before at every point, both channels "
              f"({'met' if ok else 'not met'})."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
