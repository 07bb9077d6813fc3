"""The static test's speed against CalculiX's static run of the same spring, one after the other (issue 23).

Run from the repository root (not a test; needs ``ccx``, ``apt-get install -y calculix-ccx``)::

    python benchmarks/bench_static_speed.py [--repeats 5] [--before OLD_PYTHON]

* leafspring: ``leafspring static --out DIR`` as a whole process (Python start, imports, the static test by
  dynamic relaxation, its files and plots), median of ``--repeats``; and the static test alone in a warm process
  (``fem.rig.static_test``, the numba cache warm, median), and the imports the command makes;
* CalculiX: the same load path (0 -> 41.3 -> 9.0 -> 28.0 mm, 0.25 mm increments, mu 0.3) on the coarsest mesh
  of ``benchmarks/calculix`` that is converged (the deck's default, about 10 mm along the leaves and 2 mm at the
  liner edges; the anchor's 384 / 2012 / 7750-element meshes agree within 0.05 % in this test), one ccx process,
  one thread, in a temporary folder (``benchmarks/calculix/results`` is not touched); once.

Both static curves are summarised by ``fem.rig.static_summary``, so the table also shows that they are the same
test. Goal (issue 23): leafspring's whole process >= 50x faster than the CalculiX run.

``--before PYTHON``: an interpreter with another checkout of leafspring installed (the code before a change);
its whole process and its static test alone are timed in the same run, alternating with this install's
(before, after, after, before, ...), each a median of ``--repeats``, so that a drift of the machine's speed
hits both alike. Every process runs in a scratch folder, so each interpreter imports its own install.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _table import alternate, emit, time_cli

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("static_speed.md",)
HERE = Path(__file__).resolve().parent
# the static test alone in a warm process of one install: its median wall time, DR iterations and figures
ALONE = """
import json, statistics, sys, time
from leafspring.fem.rig import static_test
from leafspring.fem.spring import load_spring
spec = load_spring()
static_test(spec)
walls = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter()
    r = static_test(spec)
    walls.append(time.perf_counter() - t0)
print(json.dumps({"wall": statistics.median(walls), "summary": r.summary}))
"""


def alone(python, repeats, cwd):
    """(median wall [s], summary) of the static test in a warm process of ``python``."""
    res = subprocess.run([python, "-c", ALONE, str(repeats)], check=True, cwd=cwd, capture_output=True, text=True)
    d = json.loads(res.stdout.strip().splitlines()[-1])
    return d["wall"], d["summary"]


def calculix_static(workdir: Path):
    """(wall [s], elements, summary) of CalculiX's static path of the reference spring."""
    sys.path.insert(0, str(HERE / "calculix"))
    import deck
    import run

    from leafspring.fem.rig import static_summary
    from leafspring.fem.spring import load_spring

    spec = load_spring()
    d1, d2, d3 = (v * 1e-3 for v in run.STATIC_PATH_MM)
    step = 2.5e-4
    legs = [run._ramp(0.0, d1, step), run._ramp(d1, d2, step), run._ramp(d2, d3, step)]
    pts = np.concatenate(legs)
    br = ["load"] * (len(legs[0]) + 1) + ["unload"] * len(legs[1]) + ["reload"] * len(legs[2])
    t0 = time.perf_counter()
    _, x, F, nel, _ = run.run_ccx(workdir, "static_speed", pts, spec, 0.3, deck.MeshOptions(), log=lambda *a: None)
    wall = time.perf_counter() - t0
    return wall, nel, static_summary(x, F, np.array(br), spec.preload)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--before", default=None, metavar="PYTHON",
                    help="an interpreter with the code before a change installed, timed alongside this one")
    ap.add_argument("--out", default="benchmarks/results/static_speed.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    sides = {"after": sys.executable}
    if args.before:
        sides = {"before": args.before, "after": sys.executable}
    whole = {k: [] for k in sides}
    walls = {k: [] for k in sides}
    with tempfile.TemporaryDirectory() as d:
        for name, py in sides.items():  # numba's cache warm
            time_cli(py, ["static"], Path(d) / f"warm_{name}", d)
        for r in range(args.repeats):
            print(f"leafspring static, repeat {r + 1}/{args.repeats} ...", flush=True)
            for name in alternate(sides, r):
                whole[name].append(time_cli(sides[name], ["static"], Path(d) / f"{name}{r}", d))
        summaries = {}
        for r in range(2):
            for name in alternate(sides, r):
                w, summaries[name] = alone(sides[name], max(args.repeats // 2, 1), d)
                walls[name].append(w)
        imports = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); "
                                  "import leafspring.fem.commands, leafspring.fem.rig, leafspring.fem.rig.plots; "
                                  "print(time.perf_counter() - t)"],
                                 check=True, capture_output=True, text=True, cwd=d)
        t_imports = float(imports.stdout.strip())
        print("CalculiX static run ...", flush=True)
        ccx_wall, nel, ccx_summary = calculix_static(Path(d) / "ccx")
    med = {k: statistics.median(v) for k, v in whole.items()}
    med_alone = {k: statistics.median(v) for k, v in walls.items()}
    keys = [("secant_stiffness_N_per_m", "secant stiffness [N/mm]", 1e-3), ("deflection_at_preload_m",
            "deflection at the preload [mm]", 1e3), ("hysteresis_width_N", "hysteresis width [N]", 1.0)]
    cols = list(sides)
    head = " | ".join(cols)
    lines = ["# The static test against CalculiX's static run, one after the other (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring", ""]
    if args.before:
        lines += ["before: the code before the change (`--before`); after: this checkout. Timed alternately in one "
                  "run (before, after, after, before, ...).", ""]
    lines += [f"| measurement | {head} |", "|---|" + "---:|" * len(cols),
              f"| `leafspring static --out DIR`, whole process (median of {args.repeats}) [s] | "
              + " | ".join(f"{med[k]:.2f}" for k in cols) + " |",
              "| of it: the static test alone, in a warm process (`fem.rig.static_test`, median) [s] | "
              + " | ".join(f"{med_alone[k]:.2f}" for k in cols) + " |",
              "| its dynamic-relaxation iterations | "
              + " | ".join(f"{summaries[k]['dr_iterations']}" for k in cols) + " |",
              f"| CalculiX static run, {nel} elements, one thread (once) [s] | "
              + " | ".join(f"{ccx_wall:.1f}" for _ in cols) + " |",
              "| ratio CalculiX / leafspring's whole process | "
              + " | ".join(f"{ccx_wall / med[k]:.1f}x" for k in cols) + " |", "",
              f"The command's imports (leafspring's FE, its rig plots; after): {t_imports:.2f} s.", "",
              "The same test in both codes (`fem.rig.static_summary` of each curve):", "",
              "| figure | " + " | ".join(f"leafspring {k}" for k in cols) + " | CalculiX |",
              "|---|" + "---:|" * (len(cols) + 1)]
    for k, label, f in keys:
        lines.append(f"| {label} | " + " | ".join(f"{summaries[c][k] * f:.4g}" for c in cols)
                     + f" | {ccx_summary[k] * f:.4g} |")
    ratio = ccx_wall / med["after"]
    lines += ["", f"Goal: >= 50x ({'met' if ratio >= 50 else 'not met'}: {ratio:.1f}x)."]
    if args.before:
        lines.append(f"Speed-up of the whole process, after against before: {med['before'] / med['after']:.2f}x; "
                     f"of the static test alone: {med_alone['before'] / med_alone['after']:.2f}x.")
    emit(lines, args.out)


if __name__ == "__main__":
    main()
