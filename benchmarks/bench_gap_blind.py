"""Blind benchmark of the gap diagnosis: synthetic campaigns with random effects, diagnosed without the label.

    python benchmarks/bench_gap_blind.py --out results/bench_gap_blind [--model surrogate|fe] [--grid full]
                                         [--shard K/N]   (N processes side by side, then once without)

Each campaign gets one effect from the library (3 per effect), none (10 campaigns) or a slow
drift of the displacement sensor (4 campaigns, an effect *outside* the library), with a
random magnitude from barely to clearly visible and random sensor noise (0.05 %..0.5 % of
full scale). Campaign folders go to ``OUT/campaigns/``, labels to ``OUT/labels/`` (outside
them); the diagnosis reads only the campaign folder, and the labels are opened only after
every diagnosis is written, to score it.

Independence from tuning: the diagnoser's thresholds (``gap.diagnose.DEFAULTS``) were set on
the ``tune`` stream only (``--stream tune``). The blind stream draws from a different seed
entropy and is never used to tune anything. Both streams draw magnitudes from the same
documented ranges (``RANGES``): the ranges define the task, the seeds the instances.

"Above the noise floor" (scored separately): an oracle measure computed from the label side —
the same campaign generated without noise, compared with the model in units of the
feature noise the diagnoser estimates from the noisy data (and the model-form budget, as the
diagnoser's sigma); visible when the diagnoser's own ``none`` rule (``gap.diagnose.within_floor``:
RMS z <= 1.5 and no feature beyond 5.5 sigma) would not call the noise-free campaign none. Up to
blind9 the floor was RMS z >= 2 or a single feature >= 5 sigma, a second definition beside the
verdict's (an effect at max z 5.1 counted as visible although the verdict calls anything within 5.5
none); the summary also counts that one, for comparison.

Reports: confusion matrix, top-1 accuracy (all / above floor), median held-out shrink when the
verdict is right, false-alarm rate on effect-free campaigns, verdicts on the drift campaigns.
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
RESULTS = ("gap_blind*_fe.md",)

# Seed entropies, never shared. "blind" replaces a first blind stream (0xB11D_5EED_2026) retired after
# one of its campaigns had been looked at during development (the verdict rule for gaps at noise level
# was then fixed, on the tune stream's evidence); nothing of the current blind stream was seen before
# its run. "blind3" is a fresh stream for re-scoring after a model change made in response to blind
# results (FE friction anchors): "blind" keeps the honest before-figures, "blind3" the after-figures.
# "blind4" is fresh again, for scoring the FE Stribeck anchors (made after blind3's friction misses;
# checked on "tune" only). "blind5" is fresh for scoring the blended anchors with their bridging
# uncertainty and the tie rule (made after looking at blind4's one visible miss and at the FE "tune"
# stream); blind4 keeps the before-figures. blind5 scored that at 15/18 (three low-noise friction
# campaigns "unexplained"); looking at them led to the per-family pooling of the bridging variance, the
# floor on the static unload stiffness and the one-noise-model tie test, all then checked on "tune"
# and scored on the fresh "blind6": 15/18 again, and a drift given a name (force_gain). Looking at
# blind6's three misses led to the rule that of a nested pair the simpler wins when it leaves no excess
# gap, to dropping the one-noise-model tie test again, and to requiring a candidate that explains a
# noise-level gap to bring its worst feature down by a sigma; scored on the fresh "blind7".
# "blind8" is fresh for the FE with the liner pads in the leaf section (bonded_liners), the model-form
# budget (FE accuracy against the CalculiX continuum, in quadrature with the noise), the plausibility
# flags and the nested rule "the richer must beat the simpler by more than the tie margin"; designed
# on the independent CalculiX campaigns (bench_gap_independent.py), nothing of blind8 seen before.
# "blind9" is fresh for the FE friction anchors widened to 0.6..1.4 x nominal (made after the independent
# stream indep1's mu 0.4 fits stalled at the outermost anchor 1.2), all 38 campaigns; nothing of blind9
# seen before its run.
# blind9 (before): top-1 above the floor 16/18 (a 40 us delay and a 0.96 kg mass, noise-free max z 5.1 and
# 5.2, called none: inside the verdict's none rule, max z <= 5.5, yet counted above the former floor, max
# z >= 5), none 10/10, drift 3/3 above the floor unexplained. "blind10" is fresh for the model-form budget
# with the FE's mesh and contact-penalty sensitivity, the parameter intervals, and the scoring floor made the
# verdict's none rule (gap.diagnose.within_floor) instead of a second definition; nothing of blind10 seen
# before its run. "blind11": the same plan and diagnoser on a fresh seed, for the FE with the band structural
# damping and the rig's 100 Hz force channel; no rule of the diagnoser changed since blind10; nothing of
# blind11 seen before its run.
STREAMS = {"blind": 0xB11D_0002_2026, "blind3": 0xB11D_0003_2026, "blind4": 0xB11D_0004_2026,
           "blind5": 0xB11D_0005_2026, "blind6": 0xB11D_0006_2026, "blind7": 0xB11D_0007_2026,
           "blind8": 0xB11D_0008_2026, "blind9": 0xB11D_0009_2026, "blind10": 0xB11D_0010_2026,
           "blind11": 0xB11D_0011_2026, "tune": 0x7E57_0001}
N_NONE, N_DRIFT, N_PER_EFFECT = 10, 4, 3
VISIBLE_RMS_FORMER, VISIBLE_ZMAX_FORMER = 2.0, 5.0  # the floor up to blind9 (for comparison only)


def _logu(rng, lo, hi):
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def draw(rng, effect, mu_nom):
    """Random parameters of an effect, log-uniform from barely to clearly visible."""
    if effect == "friction_coefficient":
        return {"mu": mu_nom * (1 + rng.choice([-1, 1]) * _logu(rng, 0.01, 0.3))}
    if effect == "stribeck_friction":
        mu_s = mu_nom * (1 + rng.uniform(-0.1, 0.1))
        return {"mu_static": mu_s, "mu_kinetic": mu_s * (1 - _logu(rng, 0.05, 0.5)), "v_stribeck": _logu(rng, 0.01, 0.3)}
    if effect == "series_compliance":
        return {"stiffness": _logu(rng, 3e7, 3e9)}
    if effect == "bushing_viscoelastic":
        k = _logu(rng, 2e7, 1e9)
        return {"stiffness": k, "damping": float(np.clip(k * _logu(rng, 3e-3, 5e-2), 1e3, 1e8))}
    if effect == "viscous_damping":
        return {"damping": _logu(rng, 30.0, 1e4)}
    if effect == "signal_delay":
        return {"delay": (1 if rng.uniform() < 0.8 else -1) * _logu(rng, 2e-5, 2e-3)}
    if effect == "added_mass":
        return {"mass": _logu(rng, 0.3, 60.0)}
    if effect == "force_gain":
        return {"gain": 1 + rng.choice([-1, 1]) * _logu(rng, 1e-3, 0.05)}
    if effect == "displacement_drift":
        return {"rate": rng.choice([-1, 1]) * _logu(rng, 3e-6, 1e-4)}
    return {}


def plan(stream: str, n_per_effect=N_PER_EFFECT, n_none=N_NONE, n_drift=N_DRIFT):
    from leafspring.gap.effects import LIBRARY

    rng = np.random.default_rng(np.random.SeedSequence(STREAMS[stream]))
    effects = [e for e in LIBRARY for _ in range(n_per_effect)] + ["none"] * n_none + ["displacement_drift"] * n_drift
    order = rng.permutation(len(effects))
    out = []
    for j, i in enumerate(order):
        e = effects[i]
        out.append({"id": f"{stream}{j:03d}", "effect": e, "noise": _logu(rng, 5e-4, 5e-3),
                    "seed": int(rng.integers(1 << 31)), "params_rng": int(rng.integers(1 << 31))})
    return out


def oracle_visibility(camp_dir, clean_dir, rig, surrogate):
    """RMS and max z of the noise-free campaign against the model, with the noisy data's feature noise."""
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.features import record_features
    from leafspring.gap.predict import Problem

    pb = Problem(read_campaign(camp_dir), rig, surrogate)
    clean = read_campaign(clean_dir)
    zs = []
    for i, c in enumerate(pb.cases):
        t = clean.test(c.test.name)
        c.meas = record_features(t.kind, t, c.cond)
        zs.append(pb.z(i, pb.base_feats[i]))
    z = np.concatenate(zs)
    return float(np.sqrt(np.mean(z ** 2))), float(np.max(np.abs(z)))


def shard_items(ap, items, shard):
    """``items`` K, K+N, K+2N, ... (0-based) for ``shard`` "K/N" (None: all); a malformed one is the parser's error."""
    if not shard:
        return items
    try:
        k, n = (int(v) for v in shard.split("/"))
        assert 0 <= k < n
    except (ValueError, AssertionError):
        ap.error(f"--shard {shard!r}: expected K/N with 0 <= K < N, e.g. 0/2")
    return items[k::n]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/bench_gap_blind")
    ap.add_argument("--stream", choices=tuple(STREAMS), default="blind")
    ap.add_argument("--model", choices=("auto", "fe", "surrogate"), default="surrogate")
    ap.add_argument("--grid", choices=("full", "small"), default="full")
    ap.add_argument("--n-per-effect", type=int, default=N_PER_EFFECT)
    ap.add_argument("--n-none", type=int, default=N_NONE)
    ap.add_argument("--n-drift", type=int, default=N_DRIFT)
    ap.add_argument("--limit", type=int, default=None, help="only the first N campaigns of the plan")
    ap.add_argument("--only", default=None, metavar="EFFECT[,EFFECT...]",
                    help="only the plan's campaigns with these true effects (e.g. none,friction_coefficient): "
                         "a subset when CPU is short; the plan itself is unchanged")
    ap.add_argument("--shard", default=None, metavar="K/N",
                    help="only campaigns K, K+N, K+2N, ... (0-based), e.g. to run N processes side by side; "
                         "a final run without --shard finds their results and writes the summary")
    ap.add_argument("--table", default=None, help="also write the summary table here (e.g. benchmarks/results/...md)")
    ap.add_argument("--cache", default=None)
    args = ap.parse_args(argv)

    from leafspring.fem.spring import load_spring
    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.diagnose import run_diagnosis, within_floor
    from leafspring.gap.effects import LIBRARY
    from leafspring.gap.model import fitted_surrogate, make_rig
    from leafspring.gap.synth import campaign_grid, make_campaign
    from leafspring.io import atomic_write, write_json
    from leafspring.progress import Progress

    out = Path(args.out)
    spring = load_spring()
    rig = make_rig(spring, args.model, cache_dir=args.cache)
    surrogate, _ = fitted_surrogate(rig, campaign_grid(spring, args.grid))
    items = plan(args.stream, args.n_per_effect, args.n_none, args.n_drift)
    if args.only:
        items = [it for it in items if it["effect"] in args.only.split(",")]
    items = shard_items(ap, items[: args.limit], args.shard)
    pr = Progress(len(items), f"bench {args.stream}")
    rows = []
    t_start = time.monotonic()
    for it in items:
        cdir, ldir = out / "campaigns" / it["id"], out / "labels"
        res_path = out / "results" / f"{it['id']}.json"
        if res_path.exists():  # resumable
            rows.append(json.loads(res_path.read_text()))
            pr.update(1, it["id"])
            continue
        params = draw(np.random.default_rng(it["params_rng"]), it["effect"], spring.friction)
        eff = None if it["effect"] == "none" else it["effect"]
        make_campaign(spring, cdir, rig, surrogate, effect=eff, params=params, noise=it["noise"], seed=it["seed"],
                      grid=args.grid, label_path=ldir / f"{it['id']}.json")
        make_campaign(spring, out / "clean" / it["id"], rig, surrogate, effect=eff, params=params, noise=0.0,
                      seed=it["seed"], grid=args.grid, label_path=out / "clean" / f"{it['id']}.label.json")
        t0 = time.monotonic()
        rep = run_diagnosis(read_campaign(cdir), rig=rig)
        dt = time.monotonic() - t0
        row = {"id": it["id"], "verdict": rep["verdict"], "gap_before": rep["gap_before"],
               "zmax_before": rep["zmax_before"],
               "ranking": [{k: r[k] for k in ("effect", "parameters", "gap_after_heldout", "shrink", "zmax_after",
                                              "parameter_uncertainty")}
                           for r in rep["ranking"]], "ties": rep["ties"], "elapsed_s": dt}
        # --- scoring only from here on: the label is read after the diagnosis is stored ---
        label = json.loads((ldir / f"{it['id']}.json").read_text())
        vis_rms, vis_zmax = oracle_visibility(cdir, out / "clean" / it["id"], rig, surrogate)
        row.update({"truth": label["effect"], "truth_params": label["parameters"], "noise": label["noise"],
                    "visible_rms": vis_rms, "visible_zmax": vis_zmax,
                    "visible": not within_floor(vis_rms, vis_zmax),
                    "visible_former": bool(vis_rms >= VISIBLE_RMS_FORMER or vis_zmax >= VISIBLE_ZMAX_FORMER)})
        best = rep["ranking"][0]
        row["shrink_of_verdict"] = best["shrink"] if best["effect"] == rep["verdict"] else None
        write_json(res_path, row)
        rows.append(row)
        pr.update(1, f"{it['id']} {label['effect']} -> {rep['verdict']}")
    pr.close()
    if args.shard:
        print(f"shard {args.shard}: {len(rows)} campaigns done; run again without --shard for the summary")
        return 0
    summary = summarize(rows, LIBRARY)
    summary["elapsed_s"] = time.monotonic() - t_start
    summary["stream"], summary["model"], summary["grid"] = args.stream, rig.name, args.grid
    summary["command"] = "python benchmarks/bench_gap_blind.py " + " ".join(
        a for a in (sys.argv[1:] if argv is None else argv))
    write_json(out / "summary.json", summary)
    for path in [out / "summary.md"] + ([Path(args.table)] if args.table else []):
        with atomic_write(path) as fh:
            fh.write(summary_md(summary))
    print(summary_md(summary))
    return 0


def summarize(rows, library):
    classes = list(library) + ["none", "displacement_drift"]
    verdicts = list(library) + ["none", "unexplained"]
    M = {t: {v: 0 for v in verdicts} for t in classes}
    for r in rows:
        M[r["truth"]][r["verdict"]] += 1
    lib = [r for r in rows if r["truth"] in library]
    vis = [r for r in lib if r["visible"]]
    vis_former = [r for r in lib if r.get("visible_former", r["visible"])]
    right = [r for r in lib if r["verdict"] == r["truth"]]
    none = [r for r in rows if r["truth"] == "none"]
    drift = [r for r in rows if r["truth"] == "displacement_drift"]
    shr = [r["shrink_of_verdict"] for r in right if r["shrink_of_verdict"] is not None]
    return {
        "n_campaigns": len(rows),
        "confusion": M,
        "top1_all": len(right) / max(len(lib), 1),
        "top1_visible": sum(r["verdict"] == r["truth"] for r in vis) / max(len(vis), 1),
        "n_visible": len(vis), "n_library": len(lib),
        "n_right_visible": sum(r["verdict"] == r["truth"] for r in vis),
        "n_visible_former": len(vis_former), "n_right_visible_former": sum(r["verdict"] == r["truth"] for r in vis_former),
        "median_shrink_when_right": float(np.median(shr)) if shr else None,
        "none_rate_on_effect_free": sum(r["verdict"] == "none" for r in none) / max(len(none), 1),
        "false_alarm_rate": sum(r["verdict"] != "none" for r in none) / max(len(none), 1),
        "drift_verdicts": [r["verdict"] for r in drift],
        "below_floor_verdicts": {v: sum(r["verdict"] == v for r in lib if not r["visible"])
                                 for v in sorted({r["verdict"] for r in lib if not r["visible"]})},
        "drift_unexplained_rate": sum(r["verdict"] == "unexplained" for r in drift) / max(len(drift), 1),
        "misses": [{k: r.get(k) for k in ("id", "truth", "verdict", "truth_params", "visible_rms", "visible_zmax",
                                          "visible", "noise")}
                   for r in rows if r["verdict"] != r["truth"] and not (r["truth"] == "displacement_drift"
                                                                      and r["verdict"] == "unexplained")],
        "median_diagnosis_s": float(np.median([r["elapsed_s"] for r in rows])) if rows else None,
    }


def summary_md(s):
    verdicts = list(next(iter(s["confusion"].values())))
    lines = [f"# Blind gap benchmark ({s['stream']} stream, {s['model']} model, {s['grid']} grid, "
             f"{s['n_campaigns']} campaigns)", "",
             *([f"`{s['command']}`", ""] if s.get("command") else []),
             f"- top-1 accuracy, library effects above the noise floor (the verdict's none rule on the noise-free "
             f"campaign): {s['top1_visible']:.1%} ({s.get('n_right_visible', '?')}/{s['n_visible']} campaigns); "
             f"all library effects: {s['top1_all']:.1%} ({s['n_library']})",
             f"- the same under the former floor (RMS z >= 2 or a feature >= 5): "
             f"{s.get('n_right_visible_former', '?')}/{s.get('n_visible_former', '?')}",
             f"- median held-out shrink when the verdict is right: "
             f"{s['median_shrink_when_right'] if s['median_shrink_when_right'] is None else format(s['median_shrink_when_right'], '.1%')}",
             f"- effect-free campaigns with verdict none: {s['none_rate_on_effect_free']:.1%} "
             f"(false-alarm rate {s['false_alarm_rate']:.1%})",
             f"- displacement drift (outside the library): {s['drift_verdicts']}",
             f"- library effects below the floor, verdicts: {s.get('below_floor_verdicts', '?')}",
             f"- median diagnosis time: {s['median_diagnosis_s']:.1f} s", "",
             "Confusion matrix (rows: truth, columns: verdict):", "",
             "| truth \\ verdict | " + " | ".join(v[:12] for v in verdicts) + " |",
             "| --- |" + " --- |" * len(verdicts)]
    for t, row in s["confusion"].items():
        if sum(row.values()):
            lines.append(f"| {t} | " + " | ".join(str(row[v]) if row[v] else "." for v in verdicts) + " |")
    if s["misses"]:
        lines += ["", "Misses:", ""] + [f"- {m['id']}: {m['truth']} {m['truth_params']} -> {m['verdict']} "
                                       f"(visibility {m['visible_rms']:.2f}"
                                       + (f"/{m['visible_zmax']:.1f}, {'above' if m['visible'] else 'below'} the floor"
                                          if m.get('visible_zmax') is not None else "")
                                       + f", noise {m['noise']:.4f})"
                                       for m in s["misses"]]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
