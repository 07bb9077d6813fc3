"""Several withheld effects at once, on the surrogate's own campaigns: named right, parameters, time.

    nice -n 10 python benchmarks/gap_combined_surrogate.py --out results/gap_combined_surrogate \
        --table benchmarks/results/gap_combined_surrogate.md [--n 8] [--seed 22]

Each campaign (the short programme, ``make-campaign --grid small``, with the surrogate as the model)
withholds two effects of one of the ``PAIRS`` (friction off nominal plus a rig effect, or two rig effects)
with random magnitudes from ``RANGES`` and random sensor noise (0.1..0.3 % of full scale); one in four
campaigns gets a third effect. Labels go to ``OUT/labels/``, outside the campaign folders, and are read
only after every diagnosis is written. The diagnosis uses the whole library and the surrogate.

This is an *own-model* check (the surrogate made the data and predicts it): it measures the search over
combinations and its rules, not the accuracy against an independent model (CalculiX streams).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("gap_combined_surrogate_seed*.md",)

PAIRS = [("friction_coefficient", "force_gain"), ("friction_coefficient", "series_compliance"),
         ("series_compliance", "signal_delay"), ("signal_delay", "force_gain"),
         ("friction_coefficient", "signal_delay"), ("viscous_damping", "force_gain")]
THIRD = ("force_gain", "signal_delay", "series_compliance")
RANGES = {"friction_coefficient.mu": (0.2, 0.4), "force_gain.gain": (0.95, 1.05),
          "series_compliance.stiffness": (1.5e7, 8e7), "signal_delay.delay": (3e-4, 1.5e-3),
          "viscous_damping.damping": (500.0, 3000.0)}


def _draw(rng, i):
    from leafspring.gap.effects import combined_name, compatible

    parts = list(PAIRS[i % len(PAIRS)])
    if i % 4 == 3:
        extra = [e for e in THIRD if e not in parts and compatible(parts + [e])]
        parts.append(extra[int(rng.integers(len(extra)))])
    name = combined_name(parts)
    params = {}
    for e in parts:
        for key, (lo, hi) in RANGES.items():
            if key.startswith(e + "."):
                v = float(rng.uniform(lo, hi))
                if key == "friction_coefficient.mu" and abs(v - 0.3) < 0.04:  # off nominal (0.3) by >= 0.04
                    v = 0.3 + np.copysign(0.04, v - 0.3)
                params[key] = v
    return name, params


def main(argv=None) -> int:
    from leafspring.fem.spring import load_spring
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.diagnose import diagnose
    from leafspring.gap.model import SurrogateRig
    from leafspring.gap.synth import make_campaign
    from leafspring.io import write_json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--seed", type=int, default=22)
    ap.add_argument("--table", default=None, help="also write the summary table (markdown) here")
    a = ap.parse_args(argv)
    out = Path(a.out)
    rig = SurrogateRig(load_spring())
    rng = np.random.default_rng(a.seed)
    rows = []
    for i in range(a.n):
        name, params = _draw(rng, i)
        noise = float(rng.uniform(0.001, 0.003))
        camp = out / "campaigns" / f"c{i:02d}"
        row_path = out / "diagnoses" / f"c{i:02d}.json"
        if not row_path.exists():  # resumable: one diagnosis per file, written atomically
            make_campaign(rig.spring, camp, rig, rig.surrogate, effect=name, params=params, noise=noise,
                          seed=int(rng.integers(1 << 31)), grid="small", label_path=out / "labels" / f"c{i:02d}.json")
            t0 = time.monotonic()
            rep = diagnose(read_campaign(camp), rig, rig.surrogate)
            write_json(row_path, {"verdict": rep["verdict"], "effects": rep["effects"], "steps": rep["steps"],
                                  "gap_before": rep["gap_before"], "elapsed_s": time.monotonic() - t0})
        else:
            rng.integers(1 << 31)
        d = json.loads(row_path.read_text())
        label = json.loads((out / "labels" / f"c{i:02d}.json").read_text())
        fitted = {f"{e['effect']}.{k}": v for e in d["effects"] for k, v in e["parameters"].items()}
        ok_p = {k: abs(fitted[k] - v) <= (0.02 if k.endswith(".mu") else 0.1 * abs(v))
                for k, v in label["parameters"].items() if k in fitted}
        rows.append({"id": f"c{i:02d}", "truth": label["effect"], "params": label["parameters"], "noise": noise,
                     "verdict": d["verdict"], "fitted": fitted, "params_ok": all(ok_p.values()) if ok_p else None,
                     "gap_before": d["gap_before"], "gap_after": d["steps"][-1]["gap_after_heldout"] if d["steps"]
                     else None, "elapsed_s": d["elapsed_s"]})
        print(f"{rows[-1]['id']} {label['effect']} -> {d['verdict']} ({d['elapsed_s']:.0f} s)", flush=True)
    right = [r for r in rows if r["verdict"] == r["truth"]]
    summary = {"n": len(rows), "named_right": len(right), "params_within": sum(bool(r["params_ok"]) for r in right),
               "median_elapsed_s": float(np.median([r["elapsed_s"] for r in rows])), "rows": rows}
    write_json(out / "summary.json", summary)
    if a.table:
        lines = ["# Several withheld effects, surrogate campaigns (own model)", "",
                 f"`nice -n 10 python benchmarks/gap_combined_surrogate.py --out {a.out} --table {a.table} --n {a.n} "
                 f"--seed {a.seed}`", "",
                 f"Named right (every withheld effect, none extra): {len(right)}/{len(rows)}; parameters within 10 % "
                 f"(mu within 0.02) when right: {summary['params_within']}/{len(right)}; median diagnosis "
                 f"{summary['median_elapsed_s']:.0f} s (whole library, one process).", "",
                 "| campaign | withheld | verdict | fitted | gap before -> after (held out) | time |",
                 "| --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            tr = ", ".join(f"{k}={v:.4g}" for k, v in r["params"].items())
            ft = ", ".join(f"{k}={v:.4g}" for k, v in r["fitted"].items())
            ga = f"{r['gap_after']:.2f}" if r["gap_after"] is not None else "-"
            lines.append(f"| {r['id']} | {r['truth']} ({tr}) | {r['verdict']} | {ft or '-'} | "
                         f"{r['gap_before']:.2f} -> {ga} | {r['elapsed_s']:.0f} s |")
        Path(a.table).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
