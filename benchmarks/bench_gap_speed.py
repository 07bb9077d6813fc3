"""Wall time of the gap diagnosis with the FE as the model: a first campaign of a spring, later ones.

Issue 6. Run from the repository root::

    python benchmarks/bench_gap_speed.py [--workers 2] [--repeats 3] [--out benchmarks/results/gap_speed.md]

Measured in one run, on this machine, each step as a user runs it (``leafspring ...`` in a fresh
process, so imports and loading numba's compiled kernels are counted):

1. two synthetic campaigns of the reference spring (the standard programme: a static test, 12 cyclic
   tests, 4 impacts) are written with ``leafspring make-campaign --model fe`` into a scratch cache
   (not timed);
2. **first campaign of a spring**: ``leafspring diagnose`` of the first campaign with an *empty* FE
   cache: every test at the nominal law and at the 12 anchor laws (221 FE runs, on ``--workers``
   processes), the surrogate fit, the 8 candidates' cross-validated fits, the report with plots;
3. **later campaign of the same spring**: ``leafspring diagnose`` of the second campaign (another
   effect, noise and seed) with that cache: median of ``--repeats``.

Goals (issue 6): the first campaign < 10 min here, later ones < 2 min.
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
from pathlib import Path

from _table import emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("gap_speed.md",)


def _cli(args, cache):
    env = dict(os.environ, LEAFSPRING_CACHE=str(cache))
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "leafspring.cli", *args], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    return time.monotonic() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/gap_speed.md")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="leafspring_gap_speed_") as tmp:
        tmp = Path(tmp)
        make_cache, cache = tmp / "make_cache", tmp / "cache"
        camps = [(tmp / "c1", ["--effect", "series_compliance", "--param", "stiffness=3e8", "--noise", "0.002",
                               "--seed", "1"]),
                 (tmp / "c2", ["--effect", "force_gain", "--param", "gain=1.01", "--noise", "0.001", "--seed", "2"])]
        for path, a in camps:
            print(f"writing campaign {path.name} ...", flush=True)
            _cli(["make-campaign", *a, "--model", "fe", "--out", str(path)], make_cache)
        print("first campaign, empty cache ...", flush=True)
        first = _cli(["diagnose", str(camps[0][0]), "--model", "fe", "--workers", str(args.workers),
                      "--out", str(tmp / "r1")], cache)
        print(f"  {first:.0f} s", flush=True)
        later = []
        for k in range(args.repeats):
            later.append(_cli(["diagnose", str(camps[1][0]), "--model", "fe", "--workers", str(args.workers),
                               "--out", str(tmp / f"r2_{k}")], cache))
            print(f"later campaign {k + 1}/{args.repeats}: {later[-1]:.0f} s", flush=True)
        n_cached = sum(1 for _ in (cache / "gap").rglob("*.npz"))

    med = statistics.median(later)
    lines = [
        "# Gap diagnosis with the FE model: wall time (issue 6)",
        "",
        f"{datetime.date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{args.workers} workers, load average {os.getloadavg()[0]:.1f} at the end",
        "",
        "| measurement | value | goal |",
        "|---|---|---|",
        f"| first campaign of the spring (17 tests; empty cache: {n_cached} FE records computed) | "
        f"{first / 60:.1f} min | < 10 min |",
        f"| later campaign of the same spring (median of {len(later)}) | {med:.0f} s "
        f"(min {min(later):.0f}, max {max(later):.0f}) | < 2 min |",
        "",
        "Both are `leafspring diagnose CAMPAIGN --model fe --out DIR` in a fresh process (imports, kernel "
        "loading, fits of 8 candidates over 4 folds, report and plots included).",
        "",
    ]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
