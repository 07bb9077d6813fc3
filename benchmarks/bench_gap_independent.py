"""Blind benchmark of the gap diagnosis on rig data its own model did not make (the CalculiX continuum).

    python benchmarks/bench_gap_independent.py --budget              # FE vs CalculiX (mu 0.3): the model-form budget
    python benchmarks/bench_gap_independent.py --budget --spring leafspring/data/asymmetric-spring.toml  # a whole spring's
    python benchmarks/bench_gap_independent.py --five --out results/indep_five [--no-budget]
    python benchmarks/bench_gap_independent.py --out results/bench_gap_independent [--stream indep1] [--no-budget]

Base records come from the CalculiX 2-D plane-stress continuum of the reference spring
(``benchmarks/calculix/results/``: ``static_mu{mu}.csv``, the static path, and ``loop_mu{mu}_A{A}mm.csv``,
quasi-static loops about the preload, last cycle steady), turned into rig records by
``gap.reference`` (the static path on a pseudo time uniform in path length; the loops on the rig's time
base x = x_pre + A sin(2 pi 2 t), 4 steady cycles; the FE's inertia effect at 2 Hz is < 0.1 %). A
campaign holds the static test (when the CSV exists) and the loops at the amplitudes ``--amplitudes``
that exist for its mu. Effects of the library that act on a record (``gap.effects.transform_record``:
series compliance, Kelvin bushing, viscous damping, signal delay, added mass, force gain) are applied on
top, a displacement drift (outside the library) on some; friction campaigns are CalculiX at mu != 0.3
(label ``friction_coefficient``, mu = the CalculiX mu); white sensor noise last (sigma 2e-5 m and 50 N
times a random factor 0.5..3). Campaign folders go to ``OUT/campaigns/``, labels to ``OUT/labels/``;
labels are read only after each diagnosis is stored.

``--budget`` measures the model-form budget (``gap.budget``): the FE at the nominal spring against the
CalculiX records at mu 0.3 (static and every loop amplitude present), stored with the spring's cached FE
records, so every later diagnosis of that spring and solver settings adds it to the noise. ``--spring FILE``
measures it for a spring meshed whole with CalculiX full-spring records (``benchmarks/calculix/run.py loops
--spring FILE``; its static path and loops at the file's own mu), the FE of that spring file as the model.

"Above the floor" (scored separately): the noise-free campaign against the noise-free CalculiX campaign
at mu 0.3 without the effect (same tests), in units of the diagnoser's feature sigma (noise and model
budget): visible when the diagnoser's own ``none`` rule (``gap.diagnose.within_floor``: RMS z <= 1.5 and
no feature beyond 5.5) would not call it none. Streams up to indep3 used RMS z >= 2 or a single feature
>= 5 (a second floor beside the verdict's); the summary also counts that one, for comparison.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("gap_independent_indep*.md", "gap_budget.md", "gap_budget_*.md")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
CCX = ROOT / "benchmarks" / "calculix" / "results"
FREQUENCY = 2.0
NOISE_X, NOISE_F = 2e-5, 50.0  # [m], [N] sensor noise of the campaigns
AMPLITUDES = (0.0005, 0.001, 0.0025, 0.005, 0.010, 0.015)
# Seed entropies, never shared; each stream scores one version of the diagnoser once. "indep1": the FE with
# the liner pads in the leaf section, the model-form budget by amplitude, plausibility flags and the nested
# rule; designed on the five campaigns (--five) and one mu 0.2 calibration campaign, nothing of
# indep1 seen before its run. CalculiX loops at mu 0.4 were still being computed during the run: a campaign
# holds the loops present when it was built (its result lists its tests).
# indep1 (before): none 8/8, top-1 above the floor 13/13, parameters within tolerance 10/13 (both mu 0.4
# fits stalled at 0.360, the outermost FE friction anchor 1.2 x nominal), median shrink 100 %, drift 2/2
# unexplained. "indep2": the same plan (effect library, magnitudes, noise randomisation) on a fresh seed,
# for the FE friction anchors widened to 0.6..1.4 x nominal: aborted after 5 campaigns, diagnosed without a
# model-form budget (none was stored for this spring's FE records: gap beyond noise = beyond noise and
# model); discarded, not scored, and not reused. "indep3": the same, after `--budget`; nothing of indep3
# seen before its run.
# indep3 (after): none 8/8, top-1 above the floor 11/12, parameters 10/12 (a Kelvin damping 35 % off, a
# 0.19 ms delay 23 % off), shrink 100 %. "indep4": the same plan on a fresh seed for the model-form budget
# with the FE's mesh and contact-penalty sensitivity (version 2), the parameter intervals, and the floor
# of the scoring made the verdict's none rule (gap.diagnose.within_floor); designed on indep3's two parameter
# misses (re-diagnosed for the cause), nothing of indep4 seen before its run. "indep5": the same plan and
# diagnoser on a fresh seed, for the FE with the band structural damping and the 100 Hz force channel of the
# rig (spring key [damping] upper_frequency; the budget re-measured on it); no rule of the diagnoser changed
# since indep4; nothing of indep5 seen before its run. "indep6": the same plan on a fresh seed for the
# diagnoser of several effects at once (the search over combinations, gap.diagnose's velocity check of a
# Stribeck verdict): do single effects and effect-free campaigns stay right with it? Nothing of indep6 seen
# before its run.
STREAMS = {"indep1": 0x1DE9_0001_2026, "indep2": 0x1DE9_0002_2026, "indep3": 0x1DE9_0003_2026,
           "indep4": 0x1DE9_0004_2026, "indep5": 0x1DE9_0005_2026, "indep6": 0x1DE9_0006_2026,
           "indep-tune": 0x1DE9_7E57}
TRANSFORMS = ("series_compliance", "bushing_viscoelastic", "viscous_damping", "signal_delay", "added_mass",
              "force_gain")
N_NONE, N_PER_EFFECT, N_DRIFT = 8, 3, 2
FRICTION_MUS = (0.2, 0.4)
N_PER_FRICTION = 2
VISIBLE_RMS_FORMER, VISIBLE_ZMAX_FORMER = 2.0, 5.0  # the floor up to indep3 (for comparison only)


def ccx_tag(spring_file):
    """The CalculiX results' name of a spring file (``benchmarks/calculix/run.py``: asymmetric-spring.toml ->
    asymmetric)."""
    sys.path.insert(0, str(ROOT / "benchmarks" / "calculix"))
    from run import spring_tag

    return spring_tag(spring_file)


def calculix_paths(mu, amplitudes, folder=CCX, spring_file=None):
    """(static path, [(amplitude, loop path)]) of the CalculiX records at friction ``mu``, present or not
    (``benchmarks/calculix/run.py``'s names): the reference's in ``folder``; a whole spring's (``spring_file``)
    loops in ``folder/<tag>/``, its static path ``folder/static_<tag>.csv`` at the file's own friction and
    ``folder/<tag>/static_mu<mu>.csv`` at another."""
    from leafspring.fem.spring import load_spring

    folder = Path(folder)
    static = folder / f"static_mu{mu:g}.csv"
    if spring_file is not None:
        tag = ccx_tag(spring_file)
        own = abs(mu - load_spring(spring_file).friction) < 1e-12
        static = folder / (f"static_{tag}.csv" if own else f"{tag}/static_mu{mu:g}.csv")
        folder = folder / tag
    return static, [(a, folder / f"loop_mu{mu:g}_A{a * 1e3:g}mm.csv") for a in amplitudes]


def base_records(mu, amplitudes=AMPLITUDES, folder=CCX, spring_file=None):
    """[(conditions, Record)] of the CalculiX records at friction mu (static if present, loops present;
    :func:`calculix_paths`; ``spring_file``: a spring meshed whole)."""
    from leafspring.fem.spring import load_spring
    from leafspring.gap.reference import loop_record, read_loop_csv, read_static_csv, static_record

    spring = load_spring(spring_file)
    out = []
    sp, loops = calculix_paths(mu, amplitudes, folder, spring_file)
    if sp.exists():
        out.append(({"name": "static", "kind": "static", "preload": spring.preload}, static_record(*read_static_csv(sp))))
    for a, lp in loops:
        if lp.exists():
            x, F = read_loop_csv(lp)
            out.append(({"name": f"cyclic_A{a * 1e3:g}_f{FREQUENCY:g}", "kind": "cyclic", "preload": spring.preload,
                         "amplitude": a, "frequency": FREQUENCY}, loop_record(x, F, a, FREQUENCY)))
    return out


def build_campaign(out, records, effect=None, params=None, noise=(NOISE_X, NOISE_F), seed=0, label_path=None,
                   base_mu=0.3, chain=None, spring_file=None):
    """Write a campaign from reference records + one transform effect + noise; the label outside.

    ``chain``: [(effect, params), ...] transforms applied in that order instead of ``effect`` (several effects at
    once; ``effect``, ``params`` then only name them in the label). ``spring_file``: the campaign's spring
    (default the reference)."""
    from leafspring.fem.spring import load_spring
    from leafspring.gap.campaign import RigTest, write_campaign
    from leafspring.gap.effects import transform_record
    from leafspring.io import write_json

    spring = load_spring(spring_file)
    rng = np.random.default_rng(seed)
    tests = []
    if chain is None:
        chain = [(effect, params)] if effect and effect != "friction_coefficient" else []
    for cond, rec in records:
        r = rec
        for e, p in chain:
            r = transform_record(r, e, p)
        x = r.displacement + noise[0] * rng.standard_normal(r.time.size)
        f = r.force + noise[1] * rng.standard_normal(r.time.size)
        tests.append(RigTest(name=cond["name"], kind=cond["kind"], time=r.time, displacement=x, force=f,
                             preload=cond.get("preload"), amplitude=cond.get("amplitude"),
                             frequency=cond.get("frequency"), file=f"{cond['name']}.csv"))
    write_campaign(out, spring, tests, description="rig campaign")
    if label_path:
        write_json(label_path, {"effect": effect or "none", "parameters": params or {}, "noise_m_N": list(noise),
                                "seed": seed, "base": f"CalculiX mu {base_mu:g}", "tests": [c["name"] for c, _ in records]})
    return Path(out)


def draw(rng, effect):
    from bench_gap_blind import draw as draw_blind

    return draw_blind(rng, effect, 0.3)


def plan(stream):
    rng = np.random.default_rng(np.random.SeedSequence(STREAMS[stream]))
    items = ([("none", 0.3)] * N_NONE + [(e, 0.3) for e in TRANSFORMS for _ in range(N_PER_EFFECT)]
             + [("displacement_drift", 0.3)] * N_DRIFT
             + [("friction_coefficient", mu) for mu in FRICTION_MUS for _ in range(N_PER_FRICTION)])
    order = rng.permutation(len(items))
    out = []
    for j, i in enumerate(order):
        e, mu = items[i]
        out.append({"id": f"{stream}-{j:03d}", "effect": e, "mu": mu, "noise_factor": float(rng.uniform(0.5, 3.0)),
                    "seed": int(rng.integers(1 << 31)), "params_rng": int(rng.integers(1 << 31))})
    return out


FIVE = [  # the five campaigns: static + loops at 5, 10, 15 mm, noise 2e-5 m and 50 N
    {"id": "five-none", "effect": "none", "mu": 0.3, "noise_factor": 1.0, "params": {}},
    {"id": "five-noise3x", "effect": "none", "mu": 0.3, "noise_factor": 3.0, "params": {}},
    {"id": "five-mu0.4", "effect": "friction_coefficient", "mu": 0.4, "noise_factor": 1.0, "params": {"mu": 0.4}},
    {"id": "five-series15e6", "effect": "series_compliance", "mu": 0.3, "noise_factor": 1.0,
     "params": {"stiffness": 15e6}},
    {"id": "five-gain1.04", "effect": "force_gain", "mu": 0.3, "noise_factor": 1.0, "params": {"gain": 1.04}},
]


def measure_and_store_budget(rig, amplitudes, mesh_size=None, penalty_factors=None, sensitivity=True,
                             spring_file=None):
    """The model-form budget of ``rig`` against the CalculiX records at mu 0.3, with the FE's mesh
    sensitivity (element size halved, or ``mesh_size``) and contact-penalty sensitivity (x
    ``penalty_factors``, default 2 and 0.5) unless ``sensitivity`` is False; stored with the rig's records.
    ``spring_file``: the rig's spring file when it is not the reference (its CalculiX records,
    :func:`base_records`)."""
    from dataclasses import replace

    from leafspring.gap.budget import PENALTY_FACTORS, measure_budget, sensitivity_settings, write_budget
    from leafspring.gap.model import FERig

    refs = base_records(0.3, amplitudes, spring_file=spring_file)
    mesh_rig, pen_rigs, note = None, [], ""
    if sensitivity:
        factors = tuple(penalty_factors or PENALTY_FACTORS)
        st = sensitivity_settings(rig.settings, factors)
        mesh_settings = replace(rig.settings, element_size=mesh_size) if mesh_size else st["mesh"]
        mesh_rig = FERig(rig.spring, settings=mesh_settings, cache_dir=rig.cache_dir)
        pen_rigs = [FERig(rig.spring, settings=s, cache_dir=rig.cache_dir) for s in st["penalty"]]
        for r in [mesh_rig, *pen_rigs]:
            r.prefetch([(c, None) for c, _ in refs], workers=2)
        note = (f"; mesh sensitivity: FE at {mesh_settings.element_size:g} m elements; penalty sensitivity: contact "
                f"penalty x {', '.join(f'{f:g}' for f in factors)}")
    what = f"{Path(spring_file).name}, meshed whole, " if spring_file else ""
    b = measure_budget(rig, refs, mesh_rig=mesh_rig, penalty_rigs=pen_rigs,
                       source=f"CalculiX 2-D plane-stress continuum, {what}mu 0.3 (benchmarks/calculix): "
                              + ", ".join(c["name"] for c, _ in refs) + note)
    return write_budget(rig, b), b


def calculix_files(mu, amplitudes, folder=CCX, spring_file=None):
    """The CalculiX result files :func:`base_records` reads at friction ``mu`` (those present)."""
    static, loops = calculix_paths(mu, amplitudes, folder, spring_file)
    return [p for p in [static] + [lp for _, lp in loops] if p.exists()]


def ship_budget(rig, b, amplitudes, spring_file=None):
    """Write the measured budget ``b`` with its inputs (``gap.budget.budget_inputs``) where a diagnosis on a
    fresh cache finds it (``gap.budget.shipped_budget_path``); returns the path."""
    from leafspring.gap.budget import budget_inputs, shipped_budget_path
    from leafspring.io import write_json

    p = shipped_budget_path(rig)
    write_json(p, {**b, "inputs": budget_inputs(rig, calculix_files(0.3, amplitudes, spring_file=spring_file)),
                   "amplitudes_m": list(amplitudes)})
    return p


def budget_md(b, command, spring="reference spring's"):
    """The stored budget as tables: per test, the combined budget and its parts (percent of the feature scale)."""
    from leafspring.gap.features import FEATURES

    lines = [f"# Model-form budget of the {spring} FE (stored with its cached FE records)", "",
             f"`{command}`", "", f"Source: {b['source']}", "", f"Rule: {b['rule']}.", ""]
    for kind in ("static", "cyclic"):
        tests = [(n, t) for n, t in b["per_test"].items() if t["kind"] == kind]
        if not tests:
            continue
        feats = [k for k in FEATURES[kind] if any(k in t["relative_error"] for _, t in tests)]
        lines += [f"## {kind}: combined budget (FE - CalculiX signed, then mesh / penalty parts), % of the feature scale",
                  "", "| test | " + " | ".join(feats) + " |", "| --- |" + " --- |" * len(feats)]
        for n, t in tests:
            cells = []
            for k in feats:
                c = t.get("components", {})
                cells.append(f"**{100 * t['relative_error'].get(k, 0):.2f}** ({100 * t['reference_signed'].get(k, 0):+.2f}"
                             + "".join(f" / {100 * c[p].get(k, 0):.2f}" for p in ("mesh", "penalty") if p in c) + ")")
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def visibility(pb, clean_dir, ref_dir):
    """RMS / max z of the noise-free campaign against the noise-free effect-free reference (mu 0.3)."""
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.features import FEATURES, record_features

    clean, ref = read_campaign(clean_dir), read_campaign(ref_dir)
    names = {t.name for t in ref.tests}
    zs = []
    for i, c in enumerate(pb.cases):
        if c.test.name not in names:
            continue
        t, r = clean.test(c.test.name), ref.test(c.test.name)
        c_meas, c.meas = c.meas, record_features(t.kind, t, c.cond)
        fr = record_features(r.kind, r, c.cond)
        zs.append(np.array([(c.meas[k] - fr[k]) / c.sigma[k] if np.isfinite(c.meas[k] - fr[k]) else 0.0
                            for k in FEATURES[c.test.kind]]))
        c.meas = c_meas
    z = np.concatenate(zs) if zs else np.zeros(1)
    return float(np.sqrt(np.mean(z ** 2))), float(np.max(np.abs(z)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/bench_gap_independent")
    ap.add_argument("--stream", choices=tuple(STREAMS), default="indep1")
    ap.add_argument("--five", action="store_true", help="the issue's five campaigns instead of the stream")
    ap.add_argument("--budget", action="store_true", help="measure and store the model-form budget, then stop")
    ap.add_argument("--ship", action="store_true",
                    help="with --budget: also write it, with the inputs it was measured from, to "
                         "leafspring/data/model-budget/ (the budget a fresh cache's diagnosis uses)")
    ap.add_argument("--mesh", type=float, default=None, metavar="SIZE",
                    help="with --budget: the finer mesh of the mesh sensitivity, SIZE [m] elements (default: half the "
                         "FE's element size)")
    ap.add_argument("--penalty", default=None, metavar="F[,F...]",
                    help="with --budget: contact-penalty factors of the penalty sensitivity (default 2,0.5)")
    ap.add_argument("--no-sensitivity", action="store_true",
                    help="with --budget: the CalculiX difference alone (no mesh / penalty sensitivity)")
    ap.add_argument("--spring", default=None, metavar="FILE",
                    help="with --budget: a spring meshed whole (its CalculiX full-spring records) instead of the "
                         "reference")
    ap.add_argument("--no-budget", action="store_true", help="diagnose with noise only (ignore a stored budget)")
    ap.add_argument("--amplitudes", default=None, help="loop amplitudes [mm], comma-separated (default 0.5,1,2.5,5,10,15;"
                                                       " --five: 5,10,15)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--shard", default=None, metavar="K/N")
    ap.add_argument("--table", default=None)
    ap.add_argument("--cache", default=None)
    args = ap.parse_args(argv)

    from leafspring.fem.spring import load_spring
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.diagnose import run_diagnosis, within_floor
    from leafspring.gap.model import make_rig
    from leafspring.io import atomic_write, write_json

    if args.spring and not args.budget:
        ap.error("--spring: only with --budget (the streams are the reference spring's; "
                 "gap_combined_independent.py --stream asym1 diagnoses a whole spring)")
    spring = load_spring(args.spring)
    rig = make_rig(spring, "fe", cache_dir=args.cache)
    amps = (tuple(float(a) * 1e-3 for a in args.amplitudes.split(",")) if args.amplitudes
            else ((0.005, 0.010, 0.015) if args.five else AMPLITUDES))
    if args.budget:
        pen = tuple(float(v) for v in args.penalty.split(",")) if args.penalty else None
        path, b = measure_and_store_budget(rig, amps, args.mesh, pen, sensitivity=not args.no_sensitivity,
                                           spring_file=args.spring)
        print(f"model-form budget -> {path}")
        if args.ship:
            print(f"shipped model-form budget -> {ship_budget(rig, b, amps, args.spring)}")
        md = budget_md(b, "python benchmarks/bench_gap_independent.py " + " ".join(sys.argv[1:] if argv is None else argv),
                       f"{Path(args.spring).name}" if args.spring else "reference spring's")
        if args.table:
            with atomic_write(Path(args.table)) as fh:
                fh.write(md)
        print(md)
        return 0
    out = Path(args.out)
    items = FIVE if args.five else plan(args.stream)[: args.limit]
    from bench_gap_blind import shard_items

    items = shard_items(ap, items, args.shard)
    bases = {}
    ref_dir = out / "clean" / "reference-mu0.3"
    rows, t_start = [], time.monotonic()
    for it in items:
        res_path = out / "results" / f"{it['id']}.json"
        if res_path.exists():
            rows.append(json.loads(res_path.read_text()))
            continue
        if it["mu"] not in bases:
            bases[it["mu"]] = base_records(it["mu"], amps)
        if 0.3 not in bases:
            bases[0.3] = base_records(0.3, amps)
        recs = bases[it["mu"]]
        if len(recs) < 2:
            print(f"{it['id']}: CalculiX records at mu {it['mu']:g} missing ({len(recs)} test); skipped")
            continue
        eff = None if it["effect"] == "none" else it["effect"]
        params = it.get("params")
        if params is None:
            params = ({"mu": it["mu"]} if eff == "friction_coefficient" else
                      draw(np.random.default_rng(it["params_rng"]), eff) if eff else {})
        noise = (NOISE_X * it["noise_factor"], NOISE_F * it["noise_factor"])
        cdir, ldir = out / "campaigns" / it["id"], out / "labels"
        seed = it.get("seed", 7)
        build_campaign(cdir, recs, eff, params, noise, seed, ldir / f"{it['id']}.json", base_mu=it["mu"])
        build_campaign(out / "clean" / it["id"], recs, eff, params, (0.0, 0.0), seed)
        if not (ref_dir / "campaign.toml").exists():
            build_campaign(ref_dir, bases[0.3], None, {}, (0.0, 0.0), 0)
        t0 = time.monotonic()
        rep = run_diagnosis(read_campaign(cdir), rig=rig, workers=args.workers, budget=None if args.no_budget else "auto")
        dt = time.monotonic() - t0
        best = rep["ranking"][0]
        row = {"id": it["id"], "verdict": rep["verdict"], "gap_before": rep["gap_before"],
               "gap_before_noise_only": rep["gap_before_noise_only"], "zmax_before": rep["zmax_before"],
               "budget": rep["model_budget"] is not None, "plausibility": rep["plausibility"],
               "ranking": [{k: r[k] for k in ("effect", "parameters", "gap_after_heldout", "shrink", "zmax_after",
                                              "gap_after_heldout_noise_only", "plausibility", "parameter_uncertainty")}
                           for r in rep["ranking"]], "ties": rep["ties"], "elapsed_s": dt,
               "worst_after": rep["localization"]["summary"], "tests": [c.test.name for c in rep.problem.cases]}
        # --- scoring only from here on: the label is read after the diagnosis is stored ---
        label = json.loads((ldir / f"{it['id']}.json").read_text())
        vr, vz = visibility(rep.problem, out / "clean" / it["id"], ref_dir)
        row.update({"truth": label["effect"], "truth_params": label["parameters"], "noise": label["noise_m_N"],
                    "base": label["base"], "visible_rms": vr, "visible_zmax": vz,
                    "visible": not within_floor(vr, vz),
                    "visible_former": bool(vr >= VISIBLE_RMS_FORMER or vz >= VISIBLE_ZMAX_FORMER)})
        row["shrink_of_verdict"] = best["shrink"] if best["effect"] == rep["verdict"] else None
        row["params_ok"] = params_ok(row["truth"], row["truth_params"], best["parameters"]) \
            if best["effect"] == row["truth"] == rep["verdict"] else None
        pu = best.get("parameter_uncertainty") or {}
        row["params_in_interval"] = (all(pu[k]["interval"][0] <= v <= pu[k]["interval"][1]
                                         for k, v in row["truth_params"].items() if k in pu) if pu else None) \
            if row["params_ok"] is not None else None
        row["params_weak"] = any(u["weakly_identified"] for u in pu.values()) if row["params_ok"] is not None else None
        write_json(res_path, row)
        rows.append(row)
        print(f"{it['id']}: {label['effect']} {label['parameters']} -> {rep['verdict']} "
              f"(gap {rep['gap_before_noise_only']:.2f} beyond noise, {rep['gap_before']:.2f} beyond noise+model; "
              f"best {best['effect']} {best['parameters']} -> {best['gap_after_heldout']:.2f}; "
              f"visible {vr:.2f}/{vz:.1f}; {dt:.0f} s)", flush=True)
    if args.shard:
        return 0
    s = summarize(rows)
    s["elapsed_s"] = time.monotonic() - t_start
    s["command"] = "python benchmarks/bench_gap_independent.py " + " ".join(sys.argv[1:] if argv is None else argv)
    write_json(out / "summary.json", s)
    md = summary_md(s, rows)
    for path in [out / "summary.md"] + ([Path(args.table)] if args.table else []):
        with atomic_write(path) as fh:
            fh.write(md)
    print(md)
    return 0


def params_ok(truth, tp, fp):
    """Fitted parameters within 10 % of the truth (mu within +-0.02; a delay within 10 % or 2e-5 s)."""
    if truth == "friction_coefficient":
        return abs(fp["mu"] - tp["mu"]) <= 0.02
    ok = True
    for k, v in tp.items():
        if k == "delay":
            ok &= abs(fp[k] - v) <= max(0.1 * abs(v), 2e-5)
        elif k == "gain":
            ok &= abs(fp[k] - v) <= 0.1 * abs(v - 1.0) + 1e-3
        else:
            ok &= abs(fp[k] - v) <= 0.1 * abs(v)
    return bool(ok)


def summarize(rows):
    lib = [r for r in rows if r["truth"] not in ("none", "displacement_drift")]
    vis = [r for r in lib if r["visible"]]
    vis_former = [r for r in lib if r.get("visible_former", r["visible"])]
    none = [r for r in rows if r["truth"] == "none"]
    drift = [r for r in rows if r["truth"] == "displacement_drift"]
    right = [r for r in lib if r["verdict"] == r["truth"]]
    shr = [r["shrink_of_verdict"] for r in right if r["shrink_of_verdict"] is not None]
    pok = [r["params_ok"] for r in right if r["params_ok"] is not None]
    pin = [r["params_in_interval"] for r in right if r.get("params_in_interval") is not None]
    miss = [r for r in right if r["params_ok"] is False]
    return {"n_campaigns": len(rows), "n_effect_free": len(none), "n_library": len(lib), "n_visible": len(vis),
            "none_rate_on_effect_free": sum(r["verdict"] == "none" for r in none) / max(len(none), 1),
            "top1_visible": sum(r["verdict"] == r["truth"] for r in vis) / max(len(vis), 1),
            "n_right_visible": sum(r["verdict"] == r["truth"] for r in vis),
            "n_visible_former": len(vis_former),
            "n_right_visible_former": sum(r["verdict"] == r["truth"] for r in vis_former),
            "n_params": len(pok), "n_params_ok": int(sum(pok)),
            "params_in_interval": (sum(pin) / len(pin)) if pin else None, "n_params_in_interval": int(sum(pin)),
            "n_params_interval": len(pin),
            "misses_params_weak_flagged": sum(bool(r.get("params_weak")) for r in miss), "n_params_misses": len(miss),
            "top1_all": len(right) / max(len(lib), 1),
            "params_within_tolerance": (sum(pok) / len(pok)) if pok else None,
            "median_shrink_when_right": float(np.median(shr)) if shr else None,
            "drift_verdicts": [r["verdict"] for r in drift],
            "below_floor_verdicts": {v: sum(r["verdict"] == v for r in lib if not r["visible"])
                                     for v in sorted({r["verdict"] for r in lib if not r["visible"]})},
            "median_diagnosis_s": float(np.median([r["elapsed_s"] for r in rows])) if rows else None}


def summary_md(s, rows):
    def pct(v):
        return "-" if v is None else f"{v:.0%}"

    lines = [f"# Independent blind gap benchmark (CalculiX base records, {s['n_campaigns']} campaigns)", "",
             f"`{s.get('command', '')}`", "",
             f"- effect-free campaigns with verdict none: {pct(s['none_rate_on_effect_free'])} ({s['n_effect_free']})",
             f"- top-1, library effects above the noise-and-model floor (the verdict's none rule on the noise-free "
             f"campaign): {pct(s['top1_visible'])} ({s.get('n_right_visible', '?')}/{s['n_visible']}); "
             f"all: {pct(s['top1_all'])} ({s['n_library']})",
             f"- the same under the former floor (RMS z >= 2 or a feature >= 5): "
             f"{s.get('n_right_visible_former', '?')}/{s.get('n_visible_former', '?')}",
             f"- parameters within tolerance when right: {pct(s['params_within_tolerance'])} "
             f"({s.get('n_params_ok', '?')}/{s.get('n_params', '?')}); truth inside the reported interval: "
             f"{s.get('n_params_in_interval', '?')}/{s.get('n_params_interval', '?')}; misses flagged weakly identified: "
             f"{s.get('misses_params_weak_flagged', '?')}/{s.get('n_params_misses', '?')}",
             f"- median held-out shrink of the gap beyond the floor when right: {pct(s['median_shrink_when_right'])}",
             f"- displacement drift (outside the library): {s['drift_verdicts']}",
             f"- library effects below the floor, verdicts: {s.get('below_floor_verdicts', '?')}",
             f"- median diagnosis time: {s['median_diagnosis_s'] or 0:.1f} s", "",
             "| campaign | base | truth | parameters | noise x | visible (rms/max z) | gap beyond noise | "
             "beyond noise+model | verdict | best fit | interval (2 noise sd + model-form bound) | after | flags |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        b = r["ranking"][0]
        tp = ", ".join(f"{k}={v:.4g}" for k, v in r["truth_params"].items())
        fp = ", ".join(f"{k}={v:.4g}" for k, v in b["parameters"].items())
        iv = ", ".join(f"{k} {u['interval'][0]:.4g}..{u['interval'][1]:.4g}" + (" (weak)" if u["weakly_identified"] else "")
                       for k, u in (b.get("parameter_uncertainty") or {}).items())
        lines.append(f"| {r['id']} | {r['base']} | {r['truth']} | {tp} | {r['noise'][0] / NOISE_X:.2f} | "
                     f"{r['visible_rms']:.2f}/{r['visible_zmax']:.1f} | {r['gap_before_noise_only']:.2f} | "
                     f"{r['gap_before']:.2f} | {r['verdict']} | {b['effect']} {fp} | {iv} | {b['gap_after_heldout']:.2f} | "
                     f"{'; '.join(r['plausibility']) if r['plausibility'] else ''} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
