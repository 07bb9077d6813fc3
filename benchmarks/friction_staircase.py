"""How smoothly the FE's static-test features depend on mu (the gap diagnosis's floors).

Issue 6.

    python benchmarks/friction_staircase.py [--mu 0.27:0.33:0.005] [--out benchmarks/results/friction_staircase.md]

Runs the static rig test of the reference spring (default mesh) at each mu and tabulates the features
the gap diagnosis compares (``leafspring.gap.features.static_features``) with their step-to-step change.
The unload (stick) stiffness moves in steps set by which contact points stick at the reversal; the
secant stiffness and the loop width move smoothly. ``gap.predict.FLOOR_REL["k_unload"]`` comes from here.
"""
from __future__ import annotations

import argparse

import numpy as np

from leafspring.fem.rig import static_test
from leafspring.fem.spring import load_spring
from leafspring.gap.features import static_features
from _table import emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("friction_staircase.md",)


def _range(text):
    a, b, h = (float(v) for v in text.split(":"))
    return np.round(np.arange(a, b + 0.5 * h, h), 6)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mu", default="0.27:0.33:0.005", help="START:STOP:STEP")
    ap.add_argument("--out", default="benchmarks/results/friction_staircase.md")
    args = ap.parse_args(argv)
    spring = load_spring()
    rows = []
    for mu in _range(args.mu):
        r = static_test(spring.with_friction(float(mu)))
        t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(r.displacement)))])
        f = static_features(t, np.asarray(r.displacement), np.asarray(r.force), spring.preload)
        rows.append((mu, f["k_secant"], f["k_unload"], f["width_mid"]))
        print(f"mu {mu:.3f}: k_secant {f['k_secant']:.5g}  k_unload {f['k_unload']:.5g}  width {f['width_mid']:.5g}",
              flush=True)
    lines = ["# Static-test features of the FE against mu (reference spring, default mesh)", "",
             f"`python benchmarks/friction_staircase.py --mu {args.mu}`", "",
             "| mu | k_secant [N/m] | step | k_unload [N/m] | step | width at x(P) [N] | step |", "|---|---|---|---|---|---|---|"]
    for j, (mu, ks, ku, w) in enumerate(rows):
        st = ["", "", ""] if j == 0 else [f"{100 * (v / rows[j - 1][c] - 1):+.2f} %" for c, v in ((1, ks), (2, ku), (3, w))]
        lines.append(f"| {mu:.3f} | {ks:.5g} | {st[0]} | {ku:.5g} | {st[1]} | {w:.5g} | {st[2]} |")
    steps = np.diff(np.log([r[2] for r in rows])) * 100
    lines += ["", f"k_unload steps: median {np.median(np.abs(steps)):.2f} %, largest {np.max(np.abs(steps)):.2f} %; "
              f"k_secant steps: largest {np.max(np.abs(np.diff(np.log([r[1] for r in rows])))) * 100:.2f} %.", ""]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
