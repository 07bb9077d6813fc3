"""Why a parameter comes out biased on CalculiX base records: the fit, or the model it is fitted with?

    python benchmarks/gap_param_bias.py [--stream indep3] [--ids indep3-027,indep3-013,...]

For campaigns of an independent stream (``bench_gap_independent.plan``; rebuilt exactly as the stream
built them, and once more with the noise x 0.01), the true effect's parameters are fitted on all tests by
``gap.diagnose.Problem.fit``, the diagnoser's own fit (same objective, weighting, bounds and stored
model-form budget), with two models:

* the FE (the diagnoser's model): its records differ from the CalculiX base records by the FE's
  model-form error;
* the CalculiX base records themselves as the model (a rig whose record of a test is the CalculiX
  record of that test at mu 0.3): no model-form error, everything else the same.

If the bias goes with the FE and not with the fit, it is the model-form error's; the table also gives
the parameter interval the diagnoser reports (``gap.diagnose.parameter_uncertainty``) with the FE.
Streams used here must be scored already (nothing of a fresh stream is looked at).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("gap_param_bias.md",)

sys.path.insert(0, str(Path(__file__).resolve().parent))

DEFAULT_IDS = "indep3-027,indep3-013,indep3-024,indep3-019,indep3-002,indep3-012"


class ReferenceRig:
    """The CalculiX base records (mu 0.3) as the virtual rig: no model-form error (no friction anchors)."""

    name = "reference"

    def __init__(self, spring, records):
        self.spring = spring
        self._by_name = {c["name"]: r for c, r in records}

    def record(self, cond, friction=None, fixture_mass=0.0):
        return self._by_name[cond["name"]]

    def describe(self):
        return {"model": "CalculiX base records at mu 0.3"}


def main(argv=None) -> int:
    import bench_gap_independent as B
    from _table import emit

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stream", default="indep3")
    ap.add_argument("--ids", default=DEFAULT_IDS)
    ap.add_argument("--out", default="benchmarks/results/gap_param_bias.md")
    ap.add_argument("--work", default="results/gap_param_bias", help="folder for the rebuilt campaigns")
    args = ap.parse_args(argv)

    from leafspring.fem.spring import load_spring
    from leafspring.gap.budget import load_budget
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.fit import parameter_uncertainty
    from leafspring.gap.predict import Problem
    from leafspring.gap.model import fitted_surrogate, make_rig

    spring = load_spring()
    fe = make_rig(spring, "fe")
    budget = load_budget(fe)
    ref = ReferenceRig(spring, B.base_records(0.3))
    items = {it["id"]: it for it in B.plan(args.stream)}
    lines = ["# Parameter bias on CalculiX base records: the fit against the model", "",
             f"`python benchmarks/gap_param_bias.py {' '.join(sys.argv[1:] if argv is None else argv)}`", "",
             f"Model-form budget: version {budget.get('version') if budget else '-'}, parts "
             f"{', '.join(budget.get('components', ['reference'])) if budget else 'none'}"
             + (f" ({budget['stale']})" if budget and budget.get("stale") else "") + ".", "",
             "| campaign | effect | noise x | truth | fit with the FE | off | fit with CalculiX as the model | off | "
             "interval reported with the FE | truth inside |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for iid in args.ids.split(","):
        it = items[iid]
        eff = it["effect"]
        recs = B.base_records(it["mu"])
        params = ({"mu": it["mu"]} if eff == "friction_coefficient"
                  else B.draw(np.random.default_rng(it["params_rng"]), eff))
        for scale in (1.0, 0.01):
            nf = it["noise_factor"] * scale
            cdir = B.build_campaign(Path(args.work) / f"{iid}-x{scale:g}", recs, eff, params,
                                    (B.NOISE_X * nf, B.NOISE_F * nf), it["seed"])
            camp = read_campaign(cdir)
            sur, _ = fitted_surrogate(fe, camp.conditions())
            fits, unc = {}, None
            for name, rig in (("fe", fe), ("reference", ref)):
                pb = Problem(camp, rig, sur, budget=budget)
                idx = list(range(len(pb.cases)))
                fits[name], _ = pb.fit(eff, idx)
                if name == "fe":
                    unc = parameter_uncertainty(pb, eff, fits[name], idx)

            def fmt(p):
                return ", ".join(f"{k}={v:.4g}" for k, v in p.items())

            def off(p):
                return ", ".join((f"{p[k] - v:+.4f}" if k == "mu" else f"{(p[k] - v) / abs(v):+.1%}")
                                 for k, v in params.items())

            inside = all(unc[k]["interval"][0] <= v <= unc[k]["interval"][1] for k, v in params.items())
            iv = ", ".join(f"{k} {u['interval'][0]:.4g}..{u['interval'][1]:.4g}"
                           + (" (weak)" if u["weakly_identified"] else "") for k, u in unc.items())
            lines.append(f"| {iid} | {eff} | {nf:.3g} | {fmt(params)} | {fmt(fits['fe'])} | {off(fits['fe'])} | "
                         f"{fmt(fits['reference'])} | {off(fits['reference'])} | {iv} | {'yes' if inside else 'no'} |")
    lines += ["", "off: relative (mu: absolute). Same fit (objective, weighting by noise and budget, bounds) in both "
                  "columns; only the model differs."]
    emit(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
