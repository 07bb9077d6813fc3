"""Physics checks of the cyclic test on the default mesh, as numbers: quasi-static limit, damping bounds.

Issue 4. Not a test; run::

    python benchmarks/accuracy_cyclic.py [--out benchmarks/results/accuracy_cyclic.md]

* the quasi-static limit: S and E of the cyclic test at 2 Hz against the quasi-static loop of the same
  amplitude (``fem.rig.quasi_static_loop``), A = 10 mm;
* D with mu = 0 (goal |D| < 0.02) and with mu = 0.3 (Coulomb bound D <= 4) at 2, 8 and 15 Hz.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from leafspring.fem.rig import cyclic_test, quasi_static_loop
from leafspring.fem.spring import load_spring
from _table import emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("accuracy_cyclic.md",)

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "accuracy_cyclic.md"))
    a = ap.parse_args()
    spec = load_spring()
    _, _, m = quasi_static_loop(spec, 0.010)
    s = cyclic_test(spec, 0.010, 2.0).summary
    lines = ["# Cyclic test: quasi-static limit and damping bounds (reference spring, default mesh, A = 10 mm)", "",
             "| check | value |", "|---|---|",
             f"| S at 2 Hz / S quasi-static - 1 | {s['stiffness_N_per_m'] / m.stiffness - 1:+.3%} |",
             f"| E at 2 Hz / E quasi-static - 1 | {s['loop_energy_J'] / m.loop_energy - 1:+.3%} |"]
    for mu in (0.0, 0.3):
        for f in (2.0, 8.0, 15.0):
            r = cyclic_test(spec.with_friction(mu), 0.010, f).summary
            lines.append(f"| D, mu = {mu}, {f:g} Hz (cycles {r['cycles']}, steady {r['steady']}) | {r['damping_D']:.4f} |")
    emit(lines + [""], a.out)


if __name__ == "__main__":
    main()
