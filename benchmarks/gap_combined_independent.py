"""Several withheld effects at once on rig data the model did not make (CalculiX base records): a blind stream.

    nice -n 10 python benchmarks/gap_combined_independent.py --out results/gap_combined_indep \\
        --table benchmarks/results/gap_combined_independent_comb1.md [--stream comb1] [--limit N] [--workers 1]

Each campaign is the reference spring's CalculiX records (``benchmarks/calculix/results/``: the static path and
the quasi-static loops about the preload, 0.5-15 mm, as :mod:`bench_gap_independent` turns them into rig
records) at friction mu 0.3, or at mu 0.2 / 0.4 for a friction effect (the friction is then CalculiX's own,
not a transform), with two or three effects withheld at once: friction off nominal plus a rig effect, or two
rig effects (one campaign in four a third rig effect), the rig effects applied to the records in the order of
the signal chain (``gap.effects.ORDER``, :func:`leafspring.gap.effects.transform_record`), magnitudes random
in ``RANGES``, then white sensor noise (2e-5 m and 50 N times a random factor 0.5..3). Two effect-free
campaigns check that the search over combinations invents nothing. Labels go to ``OUT/labels/``, outside the
campaign folders, and are read only after each diagnosis is stored (``OUT/results/ID.json``, atomically:
a rerun resumes).

The diagnosis is ``leafspring diagnose`` with the FE as the model (``gap.diagnose.run_diagnosis``, whole
library, the stored model-form budget). Scored: every withheld effect named and none extra (the verdict's
components equal the label's), each parameter within 10 % (mu within +-0.02; a delay within 10 % or 20 us; a
gain within 10 % of its distance from 1, +-0.001), and the held-out shrink of the gap beyond the floor of the
chosen combination; "above the floor" as in :mod:`bench_gap_independent` (the verdict's own none rule on the
noise-free campaign against the noise-free effect-free one).

Each stream is scored once, for one version of the diagnoser. "comb1": the first stream of combined effects
on independent records (the combined search as designed on the surrogate's own campaigns,
``gap_combined_surrogate.py`` seeds 22 and 23); nothing of comb1 seen before its run. "comb2": the same plan
on a fresh seed, for the diagnoser that checks a verdict with a Stribeck law against a Coulomb mu plus a
velocity-like rig effect (``gap.diagnose.VELOCITY_LIKE``), designed on comb1's four misses (each re-diagnosed:
two now right, two still wrong); nothing of comb2 seen before its run. "asym1": the asymmetric spring
(``leafspring/data/asymmetric-spring.toml``, meshed whole; its CalculiX full-spring records at mu 0.3 and 0.2,
``benchmarks/calculix/results/asymmetric/``, loops at 1, 5, 10 mm and the static path at mu 0.3), diagnosed
with that spring's own FE as the model and no model-form budget (none was shipped for it then: the floor is
the noise alone; ``STREAM_DIAGNOSER`` keeps it so): half of its campaigns with two or three effects at once,
the others one effect or none, for the diagnoser of comb2; nothing of asym1 seen before its run. "asym2": the same plan on a fresh seed, for the
model-form budget of the asymmetric spring's FE (``bench_gap_independent.py --budget --spring FILE``,
shipped in ``leafspring/data/model-budget/``), measured after asym1 named a friction mu 0.3017 beside a series
spring (its effect-free campaigns fitted mu 0.302 and 0.3006: the FE's model-form offset, which without a
budget stands above a noise-only floor); asym2 is diagnosed with the budget and, as the before, with
``--no-budget``; nothing of asym2 seen before its runs. "comb3" (the reference spring) and "asym3" (the
asymmetric spring, its budget): the same plans on fresh seeds, for the diagnoser whose Stribeck check puts a
Coulomb mu with any one-parameter rig effect in the Stribeck law's place and takes a set of fewer parameters
that leaves no held-out gap in excess of the noise outright (``gap.diagnose.ONE_PARAMETER_RIG``), designed on
asym2's misses (a friction off nominal with a signal delay, and with a force gain, both named a Stribeck law;
re-diagnosed: both right, the three-effect miss still wrong); each stream diagnosed with that check and, as the
before, with ``--stribeck-alternatives velocity``; nothing of comb3 or asym3 seen before their runs. "asym4":
the asymmetric spring's plan on a fresh seed with campaigns as rich as the reference's (CalculiX loops at 0.5,
1, 2.5, 5, 10 and 15 mm at both mu, ``run.py loops --spring FILE --amplitude 0.5 2.5 15``; asym1-3 had three
loops, asym3's misses were velocity-like effects trading places), the spring's budget re-measured on the six
loops; the diagnoser of comb3; nothing of asym4 seen before its run.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_gap_independent import (AMPLITUDES, NOISE_F, NOISE_X, base_records, build_campaign,  # noqa: E402
                                   params_ok, visibility)

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("gap_combined_independent_comb*.md", "gap_combined_independent_asym*.md")
STREAMS = {"comb1": 0xC0B1_0001_2026, "comb2": 0xC0B1_0002_2026, "asym1": 0xA5E1_0001_2026,
           "asym2": 0xA5E1_0002_2026, "comb3": 0xC0B1_0003_2026, "asym3": 0xA5E1_0003_2026,
           "asym4": 0xA5E1_0004_2026}
#: the spring of a stream other than the reference's (a spring file meshed whole, with CalculiX loops)
ASYMMETRIC = str(Path(__file__).resolve().parents[1] / "leafspring" / "data" / "asymmetric-spring.toml")
STREAM_SPRINGS = {"asym1": ASYMMETRIC, "asym2": ASYMMETRIC, "asym3": ASYMMETRIC, "asym4": ASYMMETRIC}
#: the loop amplitudes of a stream's campaigns (default AMPLITUDES, those of them with CalculiX loops): asym1-3
#: were made when the asymmetric spring had CalculiX loops at 1, 5 and 10 mm only
STREAM_AMPLITUDES = {"asym1": (0.001, 0.005, 0.010), "asym2": (0.001, 0.005, 0.010), "asym3": (0.001, 0.005, 0.010)}
#: how a stream was scored where that differs from today's diagnoser (``gap.verdict.DEFAULTS`` options, and
#: ``budget`` False: the noise alone as the floor), so that a rerun diagnoses as its table did; the flags below
#: add to it
STREAM_DIAGNOSER = {"comb1": {"velocity_check": False}, "comb2": {"stribeck_alternatives": "velocity"},
                    "asym1": {"stribeck_alternatives": "velocity", "budget": False},
                    "asym2": {"stribeck_alternatives": "velocity"}}
FRICTION_PAIRS = ("force_gain", "series_compliance", "signal_delay", "viscous_damping")
RIG_PAIRS = (("series_compliance", "signal_delay"), ("signal_delay", "force_gain"),
             ("viscous_damping", "force_gain"), ("series_compliance", "force_gain"))
THIRD = ("force_gain", "signal_delay", "series_compliance", "viscous_damping")
RANGES = {"force_gain": {"gain": (0.95, 1.05)}, "series_compliance": {"stiffness": (1.5e7, 8e7)},
          "signal_delay": {"delay": (3e-4, 1.5e-3)}, "viscous_damping": {"damping": (500.0, 3000.0)}}
N_NONE = 2


def plan(stream):
    """The stream's campaigns: [{id, effects [(name, params)], mu, noise_factor, seed}], in a random order."""
    from leafspring.gap.effects import compatible

    rng = np.random.default_rng(np.random.SeedSequence(STREAMS[stream]))
    items = [([], 0.3)] * N_NONE
    if stream in STREAM_SPRINGS:
        # a spring with CalculiX loops at mu 0.3 and 0.2 only: half combined (friction 0.2 plus each rig
        # effect, the four rig pairs), half single (friction 0.2 twice, each rig effect) or effect-free
        items += [([], 0.2)] * 2 + [([e], 0.3) for e in FRICTION_PAIRS]
        items += [([e], 0.2) for e in FRICTION_PAIRS] + [(list(pair), 0.3) for pair in RIG_PAIRS]
    else:
        for mu in (0.2, 0.4):
            items += [([e], mu) for e in FRICTION_PAIRS]
        for j, pair in enumerate(RIG_PAIRS * 2):
            items.append((list(pair), 0.3))
    out = []
    for j, i in enumerate(rng.permutation(len(items))):
        rig, mu = items[i]
        rig = list(rig)
        if len(rig) == 2 and rng.uniform() < 0.25:  # one in four rig pairs: a third rig effect
            extra = [e for e in THIRD if e not in rig and compatible(rig + [e])]
            rig.append(extra[int(rng.integers(len(extra)))])
        effects = [(e, {k: float(rng.uniform(*r)) for k, r in RANGES[e].items()}) for e in rig]
        out.append({"id": f"{stream}-{j:03d}", "rig_effects": effects, "mu": mu,
                    "noise_factor": float(rng.uniform(0.5, 3.0)), "seed": int(rng.integers(1 << 31))})
    return out


def truth_of(item):
    """(combined effect name, flat parameters) of an item, as the diagnosis names them (``gap.effects.join_params``)."""
    from leafspring.gap.effects import join_params

    parts = ([("friction_coefficient", {"mu": item["mu"]})] if item["mu"] != 0.3 else []) + \
        [(e, dict(p)) for e, p in item["rig_effects"]]
    if not parts:
        return "none", {}
    return join_params(parts)


def build(out, records, item, noise, seed, label_path=None, spring_file=None):
    """Campaign folder from the CalculiX records: rig effects in the signal chain's order, then noise."""
    from leafspring.gap.effects import ORDER

    name, params = truth_of(item)
    chain = sorted(item["rig_effects"], key=lambda ep: ORDER.index(ep[0]))
    build_campaign(out, records, name, params, noise, seed, label_path, base_mu=item["mu"], chain=chain,
                   spring_file=spring_file)


def params_within(truth, tp, fp):
    """Every withheld parameter within the stream's tolerance (per component, :func:`params_ok`)."""
    from leafspring.gap.effects import split_params

    if truth == "none":
        return None
    return all(params_ok(e, p, {k: fp[f"{e}.{k}"] if "+" in truth else fp[k] for k in p})
               for e, p in split_params(truth, tp))


def main(argv=None) -> int:
    from leafspring.fem.spring import load_spring
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.diagnose import run_diagnosis, within_floor
    from leafspring.gap.model import make_rig
    from leafspring.io import atomic_write, write_json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/gap_combined_indep")
    ap.add_argument("--stream", choices=tuple(STREAMS), default="comb1")
    ap.add_argument("--limit", type=int, default=None, help="the first N campaigns of the stream")
    ap.add_argument("--workers", type=int, default=1, help="processes for the FE records")
    ap.add_argument("--cache", default=None, help="FE record cache (default: leafspring's)")
    ap.add_argument("--table", default=None, help="also write the summary table (markdown) here")
    ap.add_argument("--shard", default=None, metavar="K/N",
                    help="only campaigns K, K+N, ... (0-based), to run N processes side by side; a final run "
                         "without --shard finds their results and writes the summary")
    ap.add_argument("--without-velocity-check", action="store_true",
                    help="diagnose without checking a Stribeck verdict against a Coulomb mu plus a velocity-like "
                         "rig effect (the diagnoser before comb2; give another --out)")
    ap.add_argument("--stribeck-alternatives", choices=("rig", "velocity"), default=None,
                    help="what a Stribeck verdict is checked against: a Coulomb mu with any one-parameter rig effect "
                         "(today's default) or with a viscous damping or signal delay only (the diagnoser before comb3 "
                         "and asym3; give another --out); default: as the stream was scored")
    ap.add_argument("--no-budget", action="store_true",
                    help="diagnose with the noise alone as the floor (ignore a stored or shipped model-form budget; "
                         "give another --out)")
    ap.add_argument("--stored-only", action="store_true",
                    help="the table of the campaigns diagnosed so far (OUT/results/); diagnose nothing")
    a = ap.parse_args(argv)
    out = Path(a.out)
    from bench_gap_blind import shard_items

    items = shard_items(ap, plan(a.stream)[: a.limit], a.shard)
    if a.stored_only:
        items = [it for it in items if (out / "results" / f"{it['id']}.json").exists()]
        if not items:
            ap.error(f"no campaign of {a.stream} diagnosed in {out / 'results'} yet")
    spring_file = STREAM_SPRINGS.get(a.stream)
    options = dict(STREAM_DIAGNOSER.get(a.stream, {}))
    with_budget = options.pop("budget", True) and not a.no_budget
    if a.without_velocity_check:
        options["velocity_check"] = False
    if a.stribeck_alternatives:
        options["stribeck_alternatives"] = a.stribeck_alternatives
    rig = None  # the FE rig, built when the first campaign is diagnosed (--stored-only builds none)
    bases, rows, t_start = {}, [], time.monotonic()
    ref_dir = out / "clean" / "reference-mu0.3"
    for n, it in enumerate(items):
        res_path = out / "results" / f"{it['id']}.json"
        if res_path.exists():
            rows.append(json.loads(res_path.read_text()))
            continue
        for mu in {it["mu"], 0.3}:
            if mu not in bases:
                bases[mu] = base_records(mu, STREAM_AMPLITUDES.get(a.stream, AMPLITUDES), spring_file=spring_file)
        noise = (NOISE_X * it["noise_factor"], NOISE_F * it["noise_factor"])
        cdir, ldir = out / "campaigns" / it["id"], out / "labels"
        build(cdir, bases[it["mu"]], it, noise, it["seed"], ldir / f"{it['id']}.json", spring_file)
        build(out / "clean" / it["id"], bases[it["mu"]], it, (0.0, 0.0), it["seed"], spring_file=spring_file)
        if not (ref_dir / "campaign.toml").exists():
            build(ref_dir, bases[0.3], {"rig_effects": [], "mu": 0.3}, (0.0, 0.0), 0, spring_file=spring_file)
        if rig is None:
            rig = make_rig(load_spring(spring_file), "fe", cache_dir=a.cache)
        t0 = time.monotonic()
        rep = run_diagnosis(read_campaign(cdir), rig=rig, workers=a.workers, budget="auto" if with_budget else None,
                            options=options)
        dt = time.monotonic() - t0
        best = rep["ranking"][0]
        row = {"id": it["id"], "verdict": rep["verdict"], "effects": rep["effects"], "steps": rep["steps"],
               "unexplained": rep["unexplained"], "gap_before": rep["gap_before"],
               "gap_before_noise_only": rep["gap_before_noise_only"], "best": best["effect"],
               "best_parameters": best["parameters"], "best_gap_after": best["gap_after_heldout"],
               "best_shrink": best["shrink"], "budget": rep["model_budget"] is not None, "elapsed_s": dt,
               "tests": [c.test.name for c in rep.problem.cases]}
        # --- scoring only from here on: the label is read after the diagnosis is stored ---
        label = json.loads((ldir / f"{it['id']}.json").read_text())
        vr, vz = visibility(rep.problem, out / "clean" / it["id"], ref_dir)
        row.update({"truth": label["effect"], "truth_params": label["parameters"], "noise": label["noise_m_N"],
                    "base": label["base"], "visible_rms": vr, "visible_zmax": vz, "visible": not within_floor(vr, vz)})
        right = rep["verdict"] == label["effect"]
        row["named_right"] = right
        row["params_ok"] = params_within(label["effect"], label["parameters"], best["parameters"]) if right else None
        row["shrink_of_verdict"] = best["shrink"] if right and best["effect"] == rep["verdict"] else None
        write_json(res_path, row)
        rows.append(row)
        print(f"[{n + 1}/{len(items)}] {it['id']}: {label['effect']} -> {rep['verdict']} "
              f"(gap {rep['gap_before']:.2f}; best {best['effect']} -> {best['gap_after_heldout']:.2f}; "
              f"visible {vr:.2f}/{vz:.1f}; {dt:.0f} s; {time.monotonic() - t_start:.0f} s so far)", flush=True)
    if a.shard:
        print(f"shard {a.shard}: {len(rows)} campaigns done; run again without --shard for the summary")
        return 0
    md = summary_md(rows, "nice -n 10 python benchmarks/gap_combined_independent.py "
                    + " ".join(sys.argv[1:] if argv is None else argv), n_plan=len(plan(a.stream)[: a.limit]),
                    spring=Path(spring_file).name if spring_file else "reference spring")
    write_json(out / "summary.json", {"rows": rows})
    for path in [out / "summary.md"] + ([Path(a.table)] if a.table else []):
        with atomic_write(path) as fh:
            fh.write(md)
    print(md)
    return 0


def summary_md(rows, command, n_plan=None, spring="reference spring"):
    comb = [r for r in rows if "+" in r["truth"]]
    single = [r for r in rows if r["truth"] != "none" and "+" not in r["truth"]]
    svis = [r for r in single if r["visible"]]
    sright = [r for r in svis if r["named_right"]]
    spok = [r["params_ok"] for r in sright if r["params_ok"] is not None]
    vis = [r for r in comb if r["visible"]]
    right = [r for r in vis if r["named_right"]]
    pok = [r["params_ok"] for r in right if r["params_ok"] is not None]
    shr = [r["shrink_of_verdict"] for r in right if r["shrink_of_verdict"] is not None]
    none = [r for r in rows if r["truth"] == "none"]

    def frac(k, n):
        return f"{k}/{n}" + (f" ({k / n:.0%})" if n else "")

    done = f"{len(rows)} campaigns" + (f" of the stream's {n_plan} diagnosed so far" if n_plan and n_plan > len(rows)
                                       else "")
    lines = [f"# Several withheld effects on CalculiX base records ({done}, {spring})", "",
             f"`{command}`", "",
             f"- combined campaigns above the noise-and-model floor: every withheld effect named and none extra "
             f"{frac(len(right), len(vis))} (goal >= 80 %); all combined campaigns {frac(sum(r['named_right'] for r in comb), len(comb))}",
             f"- parameters within tolerance when named right: {frac(int(sum(pok)), len(pok))} (goal >= 80 %)",
             f"- median held-out shrink of the gap beyond the floor when named right: "
             f"{(f'{np.median(shr):.0%}' if shr else '-')} (goal >= 70 %)",
             f"- effect-free campaigns with verdict none: {frac(sum(r['verdict'] == 'none' for r in none), len(none))}",
             *([f"- single-effect campaigns above the floor named right (top-1): {frac(len(sright), len(svis))} "
                f"(goal >= 85 %); parameters within tolerance when named right: {frac(int(sum(spok)), len(spok))}"]
               if single else []),
             f"- model-form budget in the floor: {frac(sum(bool(r.get('budget')) for r in rows), len(rows))} campaigns",
             f"- median diagnosis time: {np.median([r['elapsed_s'] for r in rows]):.0f} s" if rows else "", "",
             "| campaign | base | withheld | parameters | noise x | visible (rms/max z) | gap before | verdict | "
             "fitted | after (held out) | left unexplained |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        tp = ", ".join(f"{k}={v:.4g}" for k, v in r["truth_params"].items())
        fp = ", ".join(f"{k}={v:.4g}" for k, v in r["best_parameters"].items())
        un = f"{r['unexplained']['gap_after_heldout']:.2f}" if r.get("unexplained") else ""
        lines.append(f"| {r['id']} | {r['base']} | {r['truth']} | {tp} | {r['noise'][0] / NOISE_X:.2f} | "
                     f"{r['visible_rms']:.2f}/{r['visible_zmax']:.1f} | {r['gap_before']:.2f} | {r['verdict']} | "
                     f"{r['best']} {fp} | {r['best_gap_after']:.2f} | {un} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
