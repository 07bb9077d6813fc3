"""The gap diagnosis of a spring meshed whole, on rig data the model did not make (CalculiX full-spring records).

Not a test; a few minutes on 2 cores the first time (the spring's FE records), seconds after. Run::

    python benchmarks/gap_whole_spring.py [--spring leafspring/data/asymmetric-spring.toml]
        [--out results/gap_whole_spring] [--table benchmarks/results/gap_whole_spring_asymmetric.md]

For every friction mu with CalculiX loops of the spring (``benchmarks/calculix/results/<tag>/``, ``run.py loops
--spring FILE``), one campaign: the spring's CalculiX records at that mu (its static path where one exists, the
loops about the preload; :func:`bench_gap_independent.base_records`) as rig records, with white sensor noise
(2e-5 m, 50 N, the independent streams' levels). At the spring file's own mu the campaign has no effect (label
``none``); at any other mu the withheld effect is ``friction_coefficient`` at CalculiX's mu. Labels go to
``OUT/labels/``, outside the campaign folders, and are read after each diagnosis. The diagnosis is
``leafspring diagnose`` with the FE of that spring as the model (``gap.diagnose.run_diagnosis``, whole library);
with the model-form budget stored or shipped for that spring if there is one (the asymmetric spring's:
``bench_gap_independent.py --budget --spring FILE --ship``; with none the floor is the noise alone). The
table gives each verdict, the fitted law, the gap before and after, and each diagnosis's wall time (the first
includes the spring's FE records; a cache given by --cache, default leafspring's, keeps them).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402
from bench_gap_independent import (CCX, NOISE_F, NOISE_X, base_records, build_campaign,  # noqa: E402
                                   ccx_tag)

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("gap_whole_spring_*.md",)
ROOT = Path(__file__).resolve().parents[1]
MU_TOL = 0.02  # the tolerance on a fitted mu
LOOP_AMPLITUDES = (0.001, 0.005, 0.010)  # the campaigns' loops (those with CalculiX loops at every mu of the table)


def mus_of(tag):
    """The friction coefficients with CalculiX loops of the spring ``tag``."""
    import csv

    with open(CCX / tag / "loops_summary.csv") as fh:
        return sorted({float(r["mu"]) for r in csv.DictReader(fh)})


def main(argv=None) -> int:
    from leafspring.fem.spring import load_spring
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.diagnose import run_diagnosis
    from leafspring.gap.model import make_rig
    from leafspring.io import write_json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spring", default=str(ROOT / "leafspring" / "data" / "asymmetric-spring.toml"))
    ap.add_argument("--out", default="results/gap_whole_spring")
    ap.add_argument("--workers", type=int, default=2, help="processes for the FE records")
    ap.add_argument("--cache", default=None, help="FE record cache (default: leafspring's)")
    ap.add_argument("--table", default=None, help="markdown table (default benchmarks/results/gap_whole_spring_<tag>.md)")
    a = ap.parse_args(argv)
    spring = load_spring(a.spring)
    if not spring.needs_full_model:
        ap.error(f"{a.spring} is meshed as a symmetric half; this benchmark is for springs meshed whole")
    tag = ccx_tag(a.spring)
    if not (CCX / tag / "loops_summary.csv").is_file():
        ap.error(f"no CalculiX loops of {a.spring}: make them with python benchmarks/calculix/run.py loops "
                 f"--spring {a.spring}")
    out = Path(a.out)
    rig = make_rig(spring, "fe", cache_dir=a.cache)
    rows = []
    for k, mu in enumerate(mus_of(tag)):
        cid = f"{tag}-mu{mu:g}"
        cdir, label_path = out / "campaigns" / cid, out / "labels" / f"{cid}.json"
        records = base_records(mu, LOOP_AMPLITUDES, spring_file=a.spring)
        nominal = abs(mu - spring.friction) < 1e-12
        build_campaign(cdir, records, None if nominal else "friction_coefficient", None if nominal else {"mu": mu},
                       (NOISE_X, NOISE_F), 1000 + k, label_path, base_mu=mu, spring_file=a.spring)
        t0 = time.monotonic()
        rep = run_diagnosis(read_campaign(cdir), rig=rig, workers=a.workers, budget="auto")
        dt = time.monotonic() - t0
        label = json.loads(label_path.read_text())  # read only now that the diagnosis is done
        best = rep["ranking"][0]
        right = rep["verdict"] == label["effect"]
        mu_ok = (abs(best["parameters"]["mu"] - mu) <= MU_TOL) if right and label["effect"] == "friction_coefficient" \
            else None
        rows.append({"campaign": cid, "truth": label["effect"], "mu": mu, "tests": [c["name"] for c, _ in records],
                     "verdict": rep["verdict"], "best": best["effect"], "parameters": best["parameters"],
                     "gap_before": rep["gap_before"], "gap_after": best["gap_after_heldout"], "right": right,
                     "mu_within_tolerance": mu_ok, "budget": rep["model_budget"] is not None, "elapsed_s": dt})
        write_json(out / "results" / f"{cid}.json", rows[-1])
        print(f"{cid}: {label['effect']} -> {rep['verdict']} ({dt:.0f} s)", file=sys.stderr, flush=True)
    lines = [f"# The gap diagnosis of `{Path(a.spring).name}` (meshed whole) on CalculiX full-spring records", "",
             f"Campaigns: the spring's CalculiX records at each mu with loops (`benchmarks/calculix/results/{tag}/`), "
             f"sensor noise {NOISE_X:g} m and {NOISE_F:g} N; the model is leafspring's FE of the same spring file; "
             "model-form budget: " + ("stored or shipped for it" if any(r["budget"] for r in rows) else
                                      "none for this spring (the floor is the noise alone)") + ".", "",
             "| campaign | tests | withheld | verdict | best fit | gap before -> after (held out) | right | "
             f"mu within {MU_TOL:g} | wall [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fit = ", ".join(f"{k}={v:.4g}" for k, v in r["parameters"].items())
        truth = r["truth"] + (f" (mu {r['mu']:g})" if r["truth"] != "none" else "")
        mu_ok = "" if r["mu_within_tolerance"] is None else ("yes" if r["mu_within_tolerance"] else "no")
        lines.append(f"| {r['campaign']} | {', '.join(r['tests'])} | {truth} | {r['verdict']} | {r['best']} {fit} | "
                     f"{r['gap_before']:.2f} -> {r['gap_after']:.2f} | {'yes' if r['right'] else 'no'} | {mu_ok} | "
                     f"{r['elapsed_s']:.0f} |")
    lines += ["", "Wall time: the first diagnosis includes computing the spring's FE records (unless the cache "
              "holds them); the later ones read them from the cache."]
    emit(lines + [""], a.table or str(ROOT / "benchmarks" / "results" / f"gap_whole_spring_{tag}.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
