"""Where the gap lies, and which test would separate two tied candidates.

:func:`localize` breaks the gap down per test, per feature, per regime (cyclic amplitude and frequency,
impact preload) and per phase of a cyclic loop (load, unload, reversal) or branch of the static test,
before and (held out) after the chosen candidate. :func:`separating_test` picks from a standard menu of
tests the one whose features differ most, in noise units, between two fitted candidates.
"""
from __future__ import annotations

import numpy as np

from .effects import IMPACT_NEUTRAL, surrogate_with, transform_record
from .features import FEATURES, feature_scales, fold_loop, monotone_branches, record_features
from .synth import TONNE

__all__ = ["localize", "separating_test", "aligned_loop", "SEPARATING_CANDIDATES"]


def _loop_zones(xl):
    """Phase-bin labels of a folded loop: 'reversal' within 15 % of the stroke's ends, else load/unload."""
    x0 = 0.5 * np.ptp(xl)
    mid = 0.5 * (xl.max() + xl.min())
    dx = np.roll(xl, -1) - np.roll(xl, 1)
    zones = np.where(dx > 0, "load", "unload").astype(object)
    zones[np.abs(xl - mid) > 0.7 * x0] = "reversal"
    return zones


def aligned_loop(rec, freq):
    """The steady loop of a cyclic record folded over one period, (x, F), rolled so that x ~ -cos (its phase
    origin at the displacement's first harmonic), so that loops of different records line up."""
    ph, xl, fl, _ = fold_loop(rec.time, rec.displacement, rec.force, freq)
    c1 = np.fft.rfft(xl)[1]
    shift = int(round((np.angle(c1) + np.pi / 2) / (2 * np.pi) * xl.size))  # x ~ -cos -> sin origin
    return np.roll(xl, shift), np.roll(fl, shift)


def localize(pb, best) -> dict:
    """Where the gap lies: per test, per feature, per regime, per loop phase (before / after ``best``, a
    scored :class:`~leafspring.gap.verdict.Candidate`, or None: the model as it is)."""
    eff = best.effect if best else None
    per_test, per_feature, per_feature_after = {}, {}, {}
    for i, c in enumerate(pb.cases):
        zb = pb.z(i, pb.base_feats[i])
        za = best.z_after[i] if best else None
        names = FEATURES[c.test.kind]
        per_test[c.test.name] = {
            "kind": c.test.kind, **{k: c.cond[k] for k in ("preload", "amplitude", "frequency") if k in c.cond},
            "gap_before": float(np.sqrt(np.mean(zb ** 2))),
            "gap_after_heldout": float(np.sqrt(np.mean(za ** 2))) if za is not None else None,
            "worst_feature": names[int(np.argmax(np.abs(zb)))],
            "z_before": dict(zip(names, map(float, zb))),
            "relative_gap_before": {k: float((c.meas.get(k, np.nan) - pb.base_feats[i].get(k, np.nan)) / c.scale[k])
                                    for k in names},
        }
        for k, v in zip(names, zb):
            per_feature.setdefault(f"{c.test.kind}.{k}", []).append(float(v) ** 2)
        if za is not None:
            per_test[c.test.name]["z_after"] = dict(zip(names, map(float, za)))
            for k, v in zip(names, za):
                per_feature_after.setdefault(f"{c.test.kind}.{k}", []).append(float(v) ** 2)
    per_feature = {k: float(np.sqrt(np.mean(v))) for k, v in per_feature.items()}
    per_feature_after = {k: float(np.sqrt(np.mean(v))) for k, v in per_feature_after.items()}
    regimes = {}
    for key in ("amplitude", "frequency"):
        groups = {}
        for name, d in per_test.items():
            if d["kind"] == "cyclic":
                groups.setdefault(f"{d[key]:g}", []).append(d["gap_before"] ** 2)
        regimes[f"cyclic_by_{key}"] = {g: float(np.sqrt(np.mean(v))) for g, v in sorted(groups.items(),
                                                                                     key=lambda kv: float(kv[0]))}
    groups = {}
    for name, d in per_test.items():
        if d["kind"] == "impact":
            groups.setdefault(f"{d['preload']:g}", []).append(d["gap_before"] ** 2)
    regimes["impact_by_preload"] = {g: float(np.sqrt(np.mean(v))) for g, v in groups.items()}
    # loop phases of the cyclic tests (force residual relative to F0) and branches of the static test
    phases = {}
    for i, c in enumerate(pb.cases):
        if c.test.kind == "cyclic":
            f = c.cond["frequency"]
            xm, fm = aligned_loop(c.test, f)
            xp, fp = aligned_loop(c.base, f)
            zones = _loop_zones(xp)
            F0 = 0.5 * np.ptp(fp)
            d = {}
            for zname in ("load", "unload", "reversal"):
                sel = zones == zname
                d[zname] = float(np.sqrt(np.mean((fm[sel] - fp[sel]) ** 2)) / F0) if sel.any() else None
            phases[c.test.name] = d
        elif c.test.kind == "static":
            phases[c.test.name] = _static_branch_gap(c.test, c.base)
    agg = {}
    for d in phases.values():
        for k, v in d.items():
            if v is not None:
                agg.setdefault(k, []).append(v ** 2)
    out = {"per_test": per_test, "per_feature": per_feature, "per_feature_after": per_feature_after or None,
           "regimes": regimes,
           "loop_phases": {"per_test": phases, "overall": {k: float(np.sqrt(np.mean(v))) for k, v in agg.items()}},
           "residual_of": eff or "model"}
    worst_t = max(per_test, key=lambda k: per_test[k]["gap_after_heldout"] or per_test[k]["gap_before"])
    pf = per_feature_after or per_feature
    worst_f = max(pf, key=pf.get)
    out["summary"] = {"worst_test": worst_t, "worst_feature": worst_f,
                      "worst_loop_phase": max(out["loop_phases"]["overall"], key=out["loop_phases"]["overall"].get)
                      if agg else None}
    return out


def _static_branch_gap(meas, base):
    """RMS force residual per branch (load, unload, reload) of a static test, relative to the model's force range."""
    sm, sb = monotone_branches(meas.displacement), monotone_branches(base.displacement)
    names = ["load", "unload", "reload"]
    out = {}
    for j, (a, b) in enumerate(zip(sm[:3], sb[:3])):
        xm, fm = meas.displacement[a[0]:a[1]], meas.force[a[0]:a[1]]
        xb, fb = base.displacement[b[0]:b[1]], base.force[b[0]:b[1]]
        o = np.argsort(xb)
        fi = np.interp(xm, xb[o], fb[o])
        inside = (xm >= xb.min()) & (xm <= xb.max())
        P = np.ptp(fb) + 1e-300
        out["static_" + names[j]] = float(np.sqrt(np.mean((fm[inside] - fi[inside]) ** 2)) / P) if inside.any() else None
    return out


# ------------------------------------------------------------------------------------------
SEPARATING_CANDIDATES = (
    [{"name": "static", "kind": "static"}]
    + [{"name": f"cyclic_A{a * 1e3:g}_f{f:g}", "kind": "cyclic", "amplitude": a, "frequency": f}
       for a in (0.005, 0.010, 0.015) for f in (2.0, 5.0, 10.0, 15.0, 20.0)]
    + [{"name": f"impact_{t:g}t", "kind": "impact", "preload_t": t} for t in (2.0, 3.0, 4.0, 5.0, 6.5)]
)


def separating_test(pb, a: dict, b: dict) -> dict:
    """The test (from a standard menu) whose features differ most between two fitted candidates (their
    ranking entries ``a`` and ``b``), in noise units (relative feature noise of the campaign's tests of that
    kind)."""
    spring = pb.campaign.spring
    rel_sigma = {}
    for c in pb.cases:
        for k in FEATURES[c.test.kind]:
            if c.scale[k] > 0:
                rel_sigma.setdefault((c.test.kind, k), []).append(c.sigma[k] / c.scale[k])
    rel_sigma = {k: float(np.median(v)) for k, v in rel_sigma.items()}
    best = None
    for cand in SEPARATING_CANDIDATES:
        cond = {"kind": cand["kind"], "name": cand["name"],
                "preload": cand.get("preload_t", 0) * TONNE if cand["kind"] == "impact" else spring.preload}
        cond.update({k: cand[k] for k in ("amplitude", "frequency") if k in cand})
        feats = []
        for r in (a, b):
            e, p = r["effect"], r["parameters"]
            if cond["kind"] == "impact" or e in ("friction_coefficient", "stribeck_friction"):
                rec = surrogate_with(pb.surrogate, e, p).run(cond) if not (
                    cond["kind"] == "impact" and e in IMPACT_NEUTRAL) else pb.surrogate.run(cond)
            else:
                rec = transform_record(pb.surrogate.run(cond), e, p)
            f = record_features(cond["kind"], rec, cond)
            feats.append(f)
        f0 = dict(feats[0], _P=cond["preload"])
        scale = feature_scales(cond["kind"], f0)
        zs = []
        for k in FEATURES[cond["kind"]]:
            s = rel_sigma.get((cond["kind"], k), 1e-3) * scale[k]
            d = feats[0].get(k, np.nan) - feats[1].get(k, np.nan)
            if np.isfinite(d) and s > 0:
                zs.append(d / s)
        score = float(np.sqrt(np.mean(np.square(zs)))) if zs else 0.0
        if best is None or score > best["separation_z"]:
            best = {"test": {k: v for k, v in cond.items()}, "separation_z": score,
                    "candidates": [a["effect"], b["effect"]]}
    return best

