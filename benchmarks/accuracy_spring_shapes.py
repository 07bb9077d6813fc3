"""The whole-spring model (own free cambers, eyes, pin and shackle, unequal halves) against CalculiX.

Not a test; run::

    python benchmarks/accuracy_spring_shapes.py [--out benchmarks/results/accuracy_spring_shapes.md]

For each shipped example spring with a committed CalculiX full-spring static run (``benchmarks/calculix/``,
``run.py static --spring F``; the clamp's horizontal condition as the file's ``[supports] clamp_x``): ``leafspring.fem.rig.static_test``
(default settings) beside the same ``static_summary`` of CalculiX's curve, and the interleaf preload the
assembly leaves (``interleaf_preload_N`` against CalculiX's ``assembly_*.csv``). Goals (issue 16): secant at
the preload within 3 %, hysteresis width within 15 %.
"""
from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import replace
from pathlib import Path

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("accuracy_spring_shapes.md",)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

from accuracy_static import curve_summary  # noqa: E402
from leafspring.fem.rig import static_test  # noqa: E402
from leafspring.fem.spring import load_spring  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CCX = ROOT / "benchmarks" / "calculix" / "results"
DATA = ROOT / "leafspring" / "data"
#: (example spring, [supports] clamp_x override or None, CalculiX static curve, CalculiX assembly forces or None,
#: what the CalculiX run is)
CASES = [
    ("wagon-spring-nip-shackle.toml", None, CCX / "static_nip_shackle.csv",
     CCX / "assembly_nip_shackle.csv", "pin front, shackle rear, clamp free in x"),
    ("wagon-spring-nip-shackle.toml", "held", CCX / "checks" / "static_nip_shackle_stick1e+13_clampxheld.csv",
     CCX / "checks" / "assembly_nip_shackle_stick1e+13_clampxheld.csv",
     "the same with the clamp held in x; CalculiX converges there only with a 10x softer stick slope, 1e13"),
    ("asymmetric-spring.toml", None, CCX / "static_asymmetric.csv", None, "rollers, clamp held in x"),
]
KEYS = (("secant_stiffness_N_per_m", "secant at preload [kN/mm]", 1e-6),
        ("hysteresis_width_N", "hysteresis width [N]", 1.0),
        ("deflection_at_preload_m", "deflection at preload [mm]", 1e3),
        ("tangent_stiffness_load_N_per_m", "tangent, load [kN/mm]", 1e-6),
        ("tangent_stiffness_unload_N_per_m", "tangent, unload [kN/mm]", 1e-6))


def read_assembly(path):
    """Total normal force per interface [N], in the order of the file."""
    with open(path) as fh:
        return [float(r["normal_force_N"]) for r in csv.DictReader(fh) if r["side"] == "total"]


def compare(name, clamp_x, ccx_curve, ccx_assembly):
    spec = load_spring(DATA / name)
    if clamp_x is not None:
        spec = replace(spec, clamp_x=clamp_x)
    t0 = time.perf_counter()
    r = static_test(spec)
    wall = time.perf_counter() - t0
    ref = curve_summary(ccx_curve, spec.preload)
    rows = {k: (r.summary[k], ref[k]) for k, _, _ in KEYS}
    nip = None
    if ccx_assembly is not None and ccx_assembly.is_file():
        nip = (list(r.summary["interleaf_preload_N"]), read_assembly(ccx_assembly))
    return rows, nip, wall, r.summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "accuracy_spring_shapes.md"))
    a = ap.parse_args()
    lines = ["# Whole-spring static test against CalculiX (issue 16)", "",
             "Goals: secant within 3 %, hysteresis width within 15 %.", ""]
    for name, clamp_x, curve, assembly, what in CASES:
        if not curve.is_file():
            lines += [f"## {name}", "", f"No CalculiX curve ({curve.relative_to(ROOT)}): not compared.", ""]
            continue
        rows, nip, wall, s = compare(name, clamp_x, curve, assembly)
        lines += [f"## {name} ({what})", "",
                  f"CalculiX: `{curve.relative_to(ROOT)}`; leafspring `static_test`, default settings, "
                  f"{s['n_elements']} elements, {wall:.1f} s.", "",
                  "| figure | leafspring | CalculiX | difference |", "|---|---|---|---|"]
        for k, label, scale in KEYS:
            mine, ref = rows[k]
            lines.append(f"| {label} | {mine * scale:.4g} | {ref * scale:.4g} | {mine / ref - 1:+.2%} |")
        if nip is not None:
            for i, (mine, ref) in enumerate(zip(*nip)):
                lines.append(f"| interleaf preload, interface {i + 1}-{i + 2} [N] | {mine:.0f} | {ref:.0f} | "
                             f"{mine / ref - 1:+.2%} |")
        lines.append("")
    emit(lines, a.out)


if __name__ == "__main__":
    main()
