"""How sensitive a ride is to the spring element's stiffness and damping, beside the FE spring's ride.

Not a test; a minute. Run::

    python benchmarks/element_sensitivity.py [--class 5] [--speed 10] [--duration 60]
        [--element leafspring/data/reference-element.toml] [--out benchmarks/results/element_sensitivity.md]

The element ride of one case of ``benchmarks/ride_comparison.py`` (the same rail: class C at V m/s, seed 0,
for the same ride time) is ridden again with every stiffness of the element (k_inf and each slider's k_j; the
slip displacements kept, so the slip forces scale too) times a factor, and with its structural damping c_s
times a factor. Body acceleration RMS, Sperling Wz and spring-force RMS are given against the FE spring in
the loop on that rail (its stored run, ``benchmarks/results/ride_comparison_runs/CASE_d.json``). A ride whose
body RMS moves by several per cent for a 1 % change of the spring's stiffness cannot hold any spring model to
3 % unless the model's stiffness is right to a fraction of a per cent at every frequency the ride drives.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("element_sensitivity.md",)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402
from ride_comparison import RUNS, _ride_element  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STIFFNESS_FACTORS = (0.97, 0.99, 1.0, 1.01, 1.03, 1.06)
DAMPING_FACTORS = (0.0, 0.5, 2.0, 4.0)
SHOWN = (("body_accel_rms_m_per_s2", "body RMS"), ("sperling_wz", "Wz"), ("spring_force_rms_N", "force RMS"))


def main(argv=None) -> int:
    from leafspring.vehicle.element import read_element

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class", dest="track_class", type=int, default=5)
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--element", default=str(ROOT / "leafspring" / "data" / "reference-element.toml"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "element_sensitivity.md"))
    a = ap.parse_args(argv)
    name = f"class{a.track_class}_v{a.speed:g}_{a.duration:g}s"
    fe_path = RUNS / f"{name}_d.json"
    if not fe_path.is_file():
        ap.error(f"{fe_path} is missing: ride that case with benchmarks/ride_comparison.py first")
    fe = json.loads(fe_path.read_text())
    case = {"kind": "random", "class": a.track_class, "speed": a.speed, "duration": a.duration}
    base = read_element(a.element)

    rows = []
    for f in STIFFNESS_FACTORS:
        el = dataclasses.replace(base, elastic_stiffness=base.elastic_stiffness * f,
                                 stiffness=np.asarray(base.stiffness) * f)
        rows.append((f"stiffness x {f:g}", _ride_element(case, el)))
        print(rows[-1][0], {k: rows[-1][1][k] for k, _ in SHOWN}, file=sys.stderr, flush=True)
    for f in DAMPING_FACTORS:
        rows.append((f"damping x {f:g}", _ride_element(case, dataclasses.replace(base, damping=base.damping * f))))
        print(rows[-1][0], {k: rows[-1][1][k] for k, _ in SHOWN}, file=sys.stderr, flush=True)
    lines = [f"# The element ride's sensitivity to the element ({name})", "",
             f"Element `{Path(a.element).name}` with its stiffnesses (k_inf, every k_j; slip displacements kept) "
             "or its structural damping c_s scaled; each against the FE spring in the loop on the same rail "
             f"(`ride_comparison_runs/{fe_path.name}`).", "",
             "| element | " + " | ".join(label for _, label in SHOWN) + " |", "|---|" + "---|" * len(SHOWN),
             "| FE spring in the loop | " + " | ".join(f"{fe[k]:.4g}" for k, _ in SHOWN) + " |"]
    for label, r in rows:
        lines.append(f"| {label} | " + " | ".join(f"{r[k]:.4g} ({r[k] / fe[k] - 1:+.1%})" for k, _ in SHOWN) + " |")
    emit(lines + [""], a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
