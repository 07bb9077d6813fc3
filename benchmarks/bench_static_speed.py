"""The static test's speed against CalculiX's static run of the same spring, one after the other (issue 23).

Run from the repository root (not a test; needs ``ccx``, ``apt-get install -y calculix-ccx``)::

    python benchmarks/bench_static_speed.py [--repeats 3]

* leafspring: ``leafspring static --out DIR`` as a whole process (Python start, imports, the static test by
  dynamic relaxation, its files and plot), median of ``--repeats``; and, in this process, the static test alone
  (``fem.rig.static_test``, the numba cache warm) and the imports the command makes;
* CalculiX: the same load path (0 -> 41.3 -> 9.0 -> 28.0 mm, 0.25 mm increments, mu 0.3) on the coarsest mesh
  of ``benchmarks/calculix`` that is converged (the deck's default, about 10 mm along the leaves and 2 mm at the
  liner edges; the anchor's 384 / 2012 / 7750-element meshes agree within 0.05 % in this test), one ccx process,
  one thread, in a temporary folder (``benchmarks/calculix/results`` is not touched); once.

Both static curves are summarised by ``fem.rig.static_summary``, so the table also shows that they are the same
test. Goal (issue 23): leafspring's whole process >= 50x faster than the CalculiX run.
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

import numpy as np

from _table import emit

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("static_speed.md",)
HERE = Path(__file__).resolve().parent
LEAFSPRING = [sys.executable, "-c", "import sys; from leafspring.cli import main; sys.exit(main())"]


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
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/static_speed.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(LEAFSPRING + ["static", "--out", os.path.join(d, "warm")], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # numba's cache warm
        whole = []
        for r in range(args.repeats):
            print(f"leafspring static, repeat {r + 1}/{args.repeats} ...", flush=True)
            t0 = time.perf_counter()
            subprocess.run(LEAFSPRING + ["static", "--out", os.path.join(d, f"s{r}")], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            whole.append(time.perf_counter() - t0)
        imports = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); "
                                  "import leafspring.fem.commands, leafspring.fem.rig, leafspring.fem.rig.plots, "
                                  "matplotlib.pyplot; print(time.perf_counter() - t)"],
                                 check=True, capture_output=True, text=True)
        t_imports = float(imports.stdout.strip())
        from leafspring.fem.rig import static_test
        from leafspring.fem.spring import load_spring

        spec = load_spring()
        static_test(spec)
        alone = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = static_test(spec)
            alone.append(time.perf_counter() - t0)
        print("CalculiX static run ...", flush=True)
        ccx_wall, nel, ccx_summary = calculix_static(Path(d) / "ccx")
    med = statistics.median(whole)
    ls = res.summary
    keys = [("secant_stiffness_N_per_m", "secant stiffness [N/mm]", 1e-3), ("deflection_at_preload_m",
            "deflection at the preload [mm]", 1e3), ("hysteresis_width_N", "hysteresis width [N]", 1.0)]
    lines = ["# The static test against CalculiX's static run, one after the other (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring", "",
             "| measurement | time [s] |", "|---|---:|",
             f"| `leafspring static --out DIR`, whole process (median of {args.repeats}) | {med:.2f} |",
             f"| of it: the static test alone, in a warm process (`fem.rig.static_test`, median of {args.repeats}) | "
             f"{statistics.median(alone):.2f} |",
             f"| of it: the command's imports (leafspring's FE and plots, matplotlib) | {t_imports:.2f} |",
             f"| CalculiX static run, {nel} elements, one thread (once) | {ccx_wall:.1f} |",
             f"| ratio CalculiX / leafspring's whole process | {ccx_wall / med:.1f}x |", "",
             "The same test in both codes (`fem.rig.static_summary` of each curve):", "",
             "| figure | leafspring | CalculiX |", "|---|---:|---:|"]
    for k, label, f in keys:
        lines.append(f"| {label} | {ls[k] * f:.4g} | {ccx_summary[k] * f:.4g} |")
    lines += ["", f"Goal: >= 50x ({'met' if ccx_wall / med >= 50 else 'not met'}: {ccx_wall / med:.1f}x)."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
