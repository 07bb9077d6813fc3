"""Accuracy of the static test against the independent CalculiX anchor, over three meshes.

Issue 3. Not a test; run::

    python benchmarks/accuracy_static.py [--sizes 0.04 0.02 0.01] [--out benchmarks/results/accuracy_static.md]

For mu = 0 and mu = 0.3 and each element size: secant stiffness at the preload, tangent stiffnesses,
hysteresis width, largest penetration, energy-balance error and wall time of ``leafspring.fem.rig.static_test``
(default settings), beside the same figures computed by the same ``static_summary`` from CalculiX's curves
(``tests/data/calculix_reference_static*.csv``, copied from shared/anchors/calculix; see its RESULTS.md).
"""
from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.rig import static_summary, static_test
from leafspring.fem.spring import load_spring
from _table import emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("accuracy_static.md",)

ROOT = Path(__file__).resolve().parents[1]
ANCHOR = {0.0: ROOT / "tests" / "data" / "calculix_reference_static_mu0.csv",
          0.3: ROOT / "tests" / "data" / "calculix_reference_static.csv"}


def curve_summary(path, preload):
    """``static_summary`` of a static-path CSV (columns displacement_m, force_N, branch)."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    x = np.array([float(r["displacement_m"]) for r in rows])
    F = np.array([float(r["force_N"]) for r in rows])
    b = np.array([r["branch"] for r in rows])
    return static_summary(x, F, b, preload)


def anchor_summary(mu, preload):
    return curve_summary(ANCHOR[mu], preload)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.04, 0.02, 0.01])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "accuracy_static.md"))
    a = ap.parse_args()
    spec = load_spring()
    lines = ["# Static test against CalculiX (reference spring)", "",
             "| mu | element [m] | secant [N/m] | vs CalculiX | tangent load / unload [N/m] | width [N] | vs CalculiX "
             "| max penetration | energy error | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for mu in (0.0, 0.3):
        ref = anchor_summary(mu, spec.preload)
        lines.append(f"| {mu} | CalculiX | {ref['secant_stiffness_N_per_m']:.5g} | | "
                     f"{ref['tangent_stiffness_load_N_per_m']:.4g} / {ref['tangent_stiffness_unload_N_per_m']:.4g} | "
                     f"{ref['hysteresis_width_N']:.0f} | | | | |")
        for h in a.sizes:
            t0 = time.perf_counter()
            s = static_test(spec.with_friction(mu), SolverSettings(element_size=h)).summary
            wall = time.perf_counter() - t0
            dk = s["secant_stiffness_N_per_m"] / ref["secant_stiffness_N_per_m"] - 1
            dw = (f"{s['hysteresis_width_N'] / ref['hysteresis_width_N'] - 1:+.1%}" if mu > 0 else
                  f"{s['hysteresis_width_N'] / spec.preload:+.2%} of preload")
            lines.append(f"| {mu} | {h} | {s['secant_stiffness_N_per_m']:.5g} | {dk:+.2%} | "
                         f"{s['tangent_stiffness_load_N_per_m']:.4g} / {s['tangent_stiffness_unload_N_per_m']:.4g} | "
                         f"{s['hysteresis_width_N']:.0f} | {dw} | {s['max_penetration_fraction']:.2%} | "
                         f"{s['energy_balance_error']:.1e} | {wall:.1f} |")
    emit(lines + [""], a.out)


if __name__ == "__main__":
    main()
