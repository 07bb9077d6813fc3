"""How sensitive a ride is to the spring element's stiffness and damping, beside the FE spring's ride.

Not a test; a minute. Run::

    python benchmarks/element_sensitivity.py [--class 5] [--speed 10] [--duration 60] [--seeds 0 1 2 3 4]
        [--element leafspring/data/reference-element.toml] [--out benchmarks/results/element_sensitivity.md]

The element ride of one case of ``benchmarks/ride_comparison.py`` (the same rail: class C at V m/s, seed 0,
for the same ride time) is ridden again with every stiffness of the element (k_inf and each slider's k_j; the
slip displacements kept, so the slip forces scale too) times a factor, and with its structural damping c_s
times a factor. Body acceleration RMS, Sperling Wz and spring-force RMS are given against the FE spring in
the loop on that rail (its stored run, ``benchmarks/results/ride_comparison_runs/CASE_d.json``). A ride whose
body RMS moves by several per cent for a 1 % change of the spring's stiffness cannot hold any spring model to
3 % unless the model's stiffness is right to a fraction of a per cent at every frequency the ride drives.

With ``--seeds`` the stiffness factors are ridden on every rail of those seeds too (same class, speed and ride
time; seed 0 is the rail above) and a second table gives each factor's mean over the rails, against the
element at factor 1 on the same rails and against the FE spring's mean over the rails whose FE rides are
stored (``CASE_seedK_d.json``, ``ride_comparison.py --seeds``): whether the sensitivity is one rail's (a
resonance sampling a rough realised spectrum) or the ensemble's. ``--conditioning`` adds, for every case of
the comparison's table (classes 3, 4, 5 at 10-40 m/s, seed 0, the same ride time), the element ride's body RMS
with its stiffnesses times 0.99 and 1.01: how well one rail's body RMS is conditioned on the spring's
stiffness, case by case.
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
from ride_comparison import CLASSES, RUNS, SPEEDS, _ride_element  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STIFFNESS_FACTORS = (0.97, 0.99, 1.0, 1.01, 1.03, 1.06)
ENSEMBLE_FACTORS = (0.98, 0.99, 0.995, 1.0, 1.005, 1.01, 1.02)
DAMPING_FACTORS = (0.0, 0.5, 2.0, 4.0)
SHOWN = (("body_accel_rms_m_per_s2", "body RMS"), ("sperling_wz", "Wz"), ("spring_force_rms_N", "force RMS"))


def main(argv=None) -> int:
    from leafspring.vehicle.element import read_element

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class", dest="track_class", type=int, default=5)
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--seeds", type=int, nargs="*", default=[], help="rail seeds of the ensemble table (0: the rail above)")
    ap.add_argument("--conditioning", action="store_true",
                    help="also the body RMS at stiffness x 0.99 and x 1.01 on every case of the comparison's table")
    ap.add_argument("--element", default=str(ROOT / "leafspring" / "data" / "reference-element.toml"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "element_sensitivity.md"))
    a = ap.parse_args(argv)
    name = f"class{a.track_class}_v{a.speed:g}_{a.duration:g}s"
    fe_path = RUNS / f"{name}_d.json"
    if not fe_path.is_file():
        ap.error(f"{fe_path} is missing: ride that case with benchmarks/ride_comparison.py first")
    fe = json.loads(fe_path.read_text())
    case = _rail(a.track_class, a.speed, a.duration)
    base = read_element(a.element)

    rows = []
    for f in STIFFNESS_FACTORS:
        rows.append((f"stiffness x {f:g}", _ride_scaled(base, case, f)))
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
    if a.seeds:
        lines += [""] + _ensemble(a, base, name)
    if a.conditioning:
        lines += [""] + _conditioning(a, base)
    emit(lines + [""], a.out)
    return 0


def _rail(track_class, speed, duration, seed=0):
    """A random-rail case of ``ride_comparison`` (its ``_track``, ``_case_name``)."""
    return {"kind": "rail", "class": track_class, "speed": speed, "duration": duration, "seed": seed}


_RIDES = {}   # (case, factor) -> the element ride's metrics: each ridden once per run, whichever table asks


def _ride_scaled(base, case, f):
    """The element ride of ``case`` with every stiffness of ``base`` (k_inf, each k_j) times ``f``."""
    key = (tuple(sorted(case.items())), f)
    if key not in _RIDES:
        el = dataclasses.replace(base, elastic_stiffness=base.elastic_stiffness * f,
                                 stiffness=np.asarray(base.stiffness) * f)
        _RIDES[key] = _ride_element(case, el)
    return _RIDES[key]


CONDITIONING_FACTORS = (0.99, 1.01)


def _conditioning(a, base):
    """Every case of the comparison's table (seed 0): body RMS at the stiffness factors against x 1."""
    lines = ["## Conditioning of each case (seed 0)", "",
             f"Element body RMS with every stiffness times {' and '.join(f'{f:g}' for f in CONDITIONING_FACTORS)}, "
             f"against the element as identified, {a.duration:g} s, seed 0 (the table's rails); the last column the "
             "larger of the two in magnitude per 1 % of stiffness.", "",
             "| case | body RMS x 1 | " + " | ".join(f"x {f:g}" for f in CONDITIONING_FACTORS) + " | worst per 1 % |",
             "|---|---|" + "---|" * (len(CONDITIONING_FACTORS) + 1)]
    for c in CLASSES:
        for v in SPEEDS:
            case = _rail(c, v, a.duration)
            one = _ride_scaled(base, case, 1.0)["body_accel_rms_m_per_s2"]
            rel = [_ride_scaled(base, case, f)["body_accel_rms_m_per_s2"] / one - 1 for f in CONDITIONING_FACTORS]
            worst = max(abs(r) / (100 * abs(f - 1)) for r, f in zip(rel, CONDITIONING_FACTORS))
            lines.append(f"| class{c}_v{v:g}_{a.duration:g}s | {one:.4g} | " + " | ".join(f"{r:+.1%}" for r in rel)
                         + f" | {worst:.1%} |")
            print(lines[-1], file=sys.stderr, flush=True)
    return lines + [""]


def _ensemble(a, base, name):
    """The stiffness factors on every rail of ``a.seeds``: body RMS per rail and the means."""
    seeds = sorted(set(a.seeds))
    per = {}   # factor -> [body RMS per seed]
    for f in ENSEMBLE_FACTORS:
        per[f] = []
        for sd in seeds:
            per[f].append(_ride_scaled(base, _rail(a.track_class, a.speed, a.duration, sd), f)["body_accel_rms_m_per_s2"])
        print(f"ensemble, stiffness x {f:g}:", [f"{v:.4f}" for v in per[f]], file=sys.stderr, flush=True)
    key = "body_accel_rms_m_per_s2"
    fe = {}
    for sd in seeds:
        p = RUNS / (f"{name}_seed{sd}_d.json" if sd else f"{name}_d.json")
        if p.is_file():
            fe[sd] = json.loads(p.read_text())[key]
    with_fe = [k for k, sd in enumerate(seeds) if sd in fe]
    fe_mean = np.mean([fe[seeds[k]] for k in with_fe]) if with_fe else None
    one = per[1.0]
    lines = [f"## Body RMS over {len(seeds)} rails (seeds {', '.join(map(str, seeds))})", "",
             "Each rail's element body RMS against the element at x 1 on that rail, then the mean over the rails "
             "against the mean at x 1" + (f", and the mean over the {len(with_fe)} rails with a stored FE ride "
                                          f"(seeds {', '.join(str(seeds[k]) for k in with_fe)}) against the FE "
                                          "spring's mean over them" if with_fe else "") + ".", "",
             "| stiffness | " + " | ".join(f"seed {sd}" for sd in seeds) + " | mean vs x 1 | mean vs FE |",
             "|---|" + "---|" * (len(seeds) + 2)]
    for f, vals in per.items():
        cells = [f"{v / o - 1:+.1%}" for v, o in zip(vals, one)]
        vs_fe = f"{np.mean([vals[k] for k in with_fe]) / fe_mean - 1:+.1%}" if with_fe else ""
        lines.append(f"| x {f:g} | " + " | ".join(cells) + f" | {np.mean(vals) / np.mean(one) - 1:+.1%} | {vs_fe} |")
    return lines + [""]


if __name__ == "__main__":
    sys.exit(main())
