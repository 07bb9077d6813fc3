"""Diagnosis of the sim-to-real gap: where it lies, which effect causes it, how far it shrinks.

Method
------
1. **Prediction** (:mod:`leafspring.gap.predict`). Every test is repeated on the virtual rig (the FE,
   cached; or the surrogate) at its manifest conditions. Features (:mod:`leafspring.gap.features`) of the
   measured and predicted records are compared.
2. **Noise** (:mod:`leafspring.gap.predict`). Each channel's white-noise level is estimated from the data
   (robust second differences, :func:`~leafspring.gap.features.noise_sigma`); the features' standard
   deviations follow by Monte Carlo (the predicted record plus that noise, ``N_MC`` times), plus a
   modelling floor ``FLOOR`` x the feature's scale. Gaps are RMS z-scores: 1 means "as far apart as the
   noise makes them".
3. **Candidates** (:mod:`leafspring.gap.fit`). Each effect of :data:`~leafspring.gap.effects.LIBRARY`
   predicts features as follows: transform effects act exactly on the predicted (FE) record; friction
   effects and the impact response are *surrogate-corrected*: features = FE features + (surrogate with
   effect - surrogate nominal), so the surrogate's own error cancels to first order. Parameters are fitted
   (coarse grid, then bounded least squares) on the training folds of a K-fold split of the tests and
   scored on the held-out fold; every test is held out once.
4. **Verdict** (:mod:`leafspring.gap.verdict`). ``none`` when the gap before is within the noise (RMS z and
   max ``|z|`` small); else the best-ranked effect if it explains the held-out data (gap after near the noise
   or shrunk enough), otherwise ``unexplained`` with the residual localised
   (:mod:`leafspring.gap.localize`). Nested candidates (Coulomb mu inside Stribeck; series spring inside
   the Kelvin bushing) that tie go to the simpler one; among other tied candidates the one with fewest
   parameters is the verdict and the ties are reported with the test that would separate them. Only
   candidates that explain the data tie with one that does. Of a nested pair the simpler wins outright
   when it leaves no held-out gap in excess of the noise.
5. **Several effects** (:func:`_combinations`). Unless one effect leaves no held-out gap in excess of the
   noise, combinations of up to three effects are fitted jointly (starting from their parts' fits) and
   scored the same way: pairs of each of the best-ranked single effects with every other, then the best
   pair with every third. A richer set is taken only when it beats each of its nested subsets and the
   verdict so far by more than the tie margin (:func:`~leafspring.gap.verdict.beats_subsets`, the rule of
   nested friction laws); among pairs (triples) the verdict's Occam, nested and tie rules apply as among
   single effects. The verdict is the set's names joined by ``+``, or ``unexplained`` if even the chosen
   set does not explain the held-out data; ``steps`` gives the gap after each addition and
   ``unexplained`` what stays above the floor. A verdict with a Stribeck law (three parameters) is then
   checked against the sets that put a Coulomb mu and a one-parameter rig effect (viscous damping, signal
   delay, series spring, added mass, force gain) in its place, or the rig effect alone
   (:func:`_velocity_alternatives`): the same tie and Occam rules choose, so that the Stribeck law stays only
   when it beats them by more than the tie margin, and, as of a nested pair, a set with fewer parameters that
   explains the data and leaves no held-out gap in excess of the noise (RMS z <= 1) is taken outright
   (option ``stribeck_alternatives``: ``"rig"``, the default; ``"velocity"``, the check before the asym2
   stream: viscous damping and signal delay only, the tie and Occam rules only).
6. **Uncertainty.** Bootstrap over tests of the held-out gap and shrink.

This module runs those steps (:func:`diagnose`, :func:`run_diagnosis`) and turns a verdict into a
calibrated spring (:func:`calibration`); :func:`leafspring.gap.report.write_report` writes what
:func:`diagnose` returns, a :class:`DiagnosisResult`.
"""
from __future__ import annotations

import time
from collections.abc import MutableMapping
from dataclasses import dataclass

import numpy as np

from .effects import LIBRARY, MAX_COMBINED, SPRING_LEVEL, combined_name, compatible, components, effect_def, \
    join_params, nominal_params, split_params
from .fit import parameter_uncertainty
from .localize import localize, separating_test
from .predict import Problem, anchor_laws
from .verdict import DEFAULTS, NOISE_RMS, Candidate, Choice, beats_subsets, choose, explains, plausibility, \
    simpler_of, within_floor

__all__ = ["diagnose", "run_diagnosis", "DiagnosisResult", "Problem", "DEFAULTS", "anchor_laws", "campaign_jobs",
           "within_floor", "parameter_uncertainty", "calibration"]

N_BOOT = 300  # bootstrap resamples over tests
N_SEEDS = 2  # best-ranked single effects each paired with every other effect
N_SCORED = 3  # combinations of one size scored by K-fold: the best by their fit on all tests (and nested simpler)


@dataclass(eq=False)
class DiagnosisResult(MutableMapping):
    """What :func:`diagnose` finds.

    ``report``: the findings as data, keyed as ``report.json`` (verdict, ranking, gaps, ties, separating
    test, localisation, noise, folds, thresholds, rig, ...); the result reads and writes like that dict
    (``result["verdict"]``; :func:`run_diagnosis` adds ``surrogate_error`` and ``campaign``, the CLI
    ``calibration``). ``problem``: the prepared campaign (records, features, sigmas) and ``best``: the
    chosen candidate with its held-out z-scores, which the report's figures draw."""

    report: dict
    problem: Problem
    best: Candidate

    def __getitem__(self, key):
        return self.report[key]

    def __setitem__(self, key, value):
        self.report[key] = value

    def __delitem__(self, key):
        del self.report[key]

    def __iter__(self):
        return iter(self.report)

    def __len__(self):
        return len(self.report)


def _rms(sum_sq, n):
    return float(np.sqrt(sum_sq / max(n, 1)))


def _shrink(before, after):
    """Noise-corrected shrink: fraction of the gap in excess of the noise (E z^2 = 1) removed."""
    eb, ea = max(before ** 2 - 1.0, 0.0), max(after ** 2 - 1.0, 0.0)
    return float(1.0 - np.sqrt(ea / eb)) if eb > 0 else float("nan")


def _score(pb: Problem, eff, boots, ss_before, cnt, gap_before, seeds=None) -> Candidate:
    """Fit an effect (or a combination, from ``seeds``: parameter sets to start from) on all tests and on
    each fold's training tests; score it on the held-out tests (gap, shrink and their bootstrap intervals
    over tests ``boots``), flag and bound its parameters."""
    n = len(pb.cases)
    all_idx = list(range(n))
    heldout_ss = np.zeros(n)
    heldout_ss_noise = np.zeros(n)
    z_after = [None] * n
    fold_params = []
    full_params, _ = pb.fit(eff, all_idx) if seeds is None else pb.fit(eff, all_idx, seeds=seeds)
    for k in range(pb.n_folds):
        train = [i for i in all_idx if pb.cases[i].fold != k]
        test = [i for i in all_idx if pb.cases[i].fold == k]
        if not test:
            continue
        params, _ = pb.fit(eff, train, start=full_params)
        fold_params.append(params)
        for i in test:
            pred = pb.predict(i, eff, params)
            z = pb.z(i, pred, eff, params)
            z_after[i] = z
            heldout_ss[i] = float(z @ z)
            zn = pb.z(i, pred, eff, params, noise_only=True)
            heldout_ss_noise[i] = float(zn @ zn)
    gap_after = _rms(heldout_ss.sum(), cnt.sum())
    b_before = np.sqrt(ss_before[boots].sum(1) / cnt[boots].sum(1))
    b_after = np.sqrt(heldout_ss[boots].sum(1) / cnt[boots].sum(1))
    b_shrink = np.array([_shrink(b, a) for b, a in zip(b_before, b_after)])
    row = {
        "effect": eff, "parameters": full_params, "fold_parameters": fold_params,
        "gap_before": gap_before, "gap_after_heldout": gap_after,
        "shrink": _shrink(gap_before, gap_after),
        "shrink_raw": float(1 - gap_after / gap_before) if gap_before > 0 else float("nan"),
        "gap_after_ci90": [float(np.percentile(b_after, 5)), float(np.percentile(b_after, 95))],
        "shrink_ci90": [float(np.nanpercentile(b_shrink, 5)), float(np.nanpercentile(b_shrink, 95))]
        if np.isfinite(b_shrink).any() else [float("nan")] * 2,
        "zmax_after": float(max(np.max(np.abs(z)) for z in z_after if z is not None)),
        "gap_after_heldout_noise_only": _rms(heldout_ss_noise.sum(), cnt.sum()),
        "plausibility": plausibility(eff, full_params, pb.mu_nom, len(pb.anchor_sets[
            "friction_coefficient"]) > 1),
        "parameter_uncertainty": parameter_uncertainty(pb, eff, full_params, all_idx),
    }
    return Candidate(row, heldout_ss, z_after)


def diagnose(campaign, rig, surrogate, n_folds=None, effects=LIBRARY, progress=None, options=None,
             budget="auto") -> DiagnosisResult:
    """Run the diagnosis (see module docstring); returns a :class:`DiagnosisResult`.

    ``budget``: the model-form budget (``gap.budget``): "auto" (the one stored with the rig's FE
    records, if any), a budget dict, or None (noise only)."""
    opt = dict(DEFAULTS, **(options or {}))
    unknown = sorted(set(opt) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"diagnosis options {', '.join(map(repr, unknown))}: not among {', '.join(sorted(DEFAULTS))}")
    if opt["stribeck_alternatives"] not in ("rig", "velocity"):
        raise ValueError(f"diagnosis option stribeck_alternatives={opt['stribeck_alternatives']!r}: give 'rig' (a "
                         "Coulomb mu with any one-parameter rig effect) or 'velocity' (viscous damping, signal delay)")
    t0 = time.monotonic()
    pb = Problem(campaign, rig, surrogate, n_folds, budget=budget)
    n = len(pb.cases)
    all_idx = list(range(n))
    z_noise_before = [pb.z(i, pb.base_feats[i], noise_only=True) for i in all_idx]
    z_before = [pb.z(i, pb.base_feats[i]) for i in all_idx]
    ss_before = np.array([float(z @ z) for z in z_before])
    cnt = np.array([z.size for z in z_before])
    gap_before = _rms(ss_before.sum(), cnt.sum())
    zmax_before = float(max(np.max(np.abs(z)) for z in z_before))
    rng = np.random.default_rng(0)
    boots = rng.integers(0, n, size=(N_BOOT, n))

    results = []
    for eff in effects:
        results.append(_score(pb, eff, boots, ss_before, cnt, gap_before))
        if progress:
            progress.update(1, eff)
    results.sort(key=lambda r: r.row["gap_after_heldout"])
    choice = choose(results, boots, gap_before, zmax_before, opt)
    combos, chain = [], [choice.best]
    if choice.verdict != "none" and len(effects) > 1:
        choice, combos, chain = _combinations(pb, results, choice, effects, boots, ss_before, cnt, gap_before,
                                              zmax_before, opt)
    if choice.verdict != "none" and opt["velocity_check"]:
        choice, alts, chain = _velocity_alternatives(pb, choice, chain, results, boots, ss_before, cnt, gap_before,
                                                     zmax_before, opt)
        combos += [a for a in alts if a not in results]  # a single effect is in the ranking already
    verdict, best, ties = choice.verdict, choice.best, choice.ties

    separating = None
    if verdict not in ("none", "unexplained") and ties and "+" not in verdict and "+" not in ties[0]:
        other = next(r for r in results if r.effect == ties[0])
        separating = separating_test(pb, best.row, other.row)

    localization = localize(pb, best if verdict not in ("none",) else None)
    ranking = [dict(r.row) for r in results + sorted(combos, key=lambda r: r.row["gap_after_heldout"])]
    # put the chosen effect first if parsimony moved it
    ranking.sort(key=lambda r: (r["effect"] != best.effect, r["gap_after_heldout"]))
    ss_noise = np.array([float(z @ z) for z in z_noise_before])
    last = chain[-1].row
    report = {
        "verdict": verdict,
        "effects": _effects_of(best.row) if verdict not in ("none", "unexplained") else [],
        "steps": [] if verdict == "none" else [
            {"effects": list(components(c.effect)), "added": components(c.effect)[-1] if k else c.effect,
             "parameters": c.row["parameters"], "gap_after_heldout": c.row["gap_after_heldout"],
             "gap_after_heldout_noise_only": c.row["gap_after_heldout_noise_only"], "shrink": c.row["shrink"],
             "zmax_after": c.row["zmax_after"]} for k, c in enumerate(chain)],
        "unexplained": None if verdict == "none" or within_floor(last["gap_after_heldout"], last["zmax_after"], opt)
        else {"after": last["effect"], "gap_after_heldout": last["gap_after_heldout"],
              "zmax_after": last["zmax_after"],
              "note": "held-out gap left above the noise-and-model floor after the effects found; where it lies: "
                      "localization"},
        "ranking": ranking,
        "gap_before": gap_before,
        "gap_before_noise_only": _rms(ss_noise.sum(), cnt.sum()),
        "zmax_before_noise_only": float(max(np.max(np.abs(z)) for z in z_noise_before)),
        "model_budget": ({"relative": pb.budget.get("relative"), "source": pb.budget.get("source"),
                          "rule": pb.budget.get("rule"), "version": pb.budget.get("version"),
                          "components": pb.budget.get("components", ["reference"]),
                          "origin": pb.budget.get("origin"), "path": pb.budget.get("path"),
                          **({"stale": pb.budget["stale"]} if pb.budget.get("stale") else {})} if pb.budget else None),
        "plausibility": best.row["plausibility"] if verdict not in ("none", "unexplained") else [],
        "zmax_before": zmax_before,
        "ties": ties if verdict not in ("none", "unexplained") else [],
        "separating_test": separating,
        "localization": localization,
        "noise": pb.noise,
        "n_folds": pb.n_folds,
        "folds": {c.test.name: c.fold for c in pb.cases},
        "thresholds": opt,
        "rig": rig.describe(),
        "elapsed_s": time.monotonic() - t0,
        "gap_unit": "RMS z-score over features and tests (1 = noise level)",
    }
    return DiagnosisResult(report, pb, best)


def _effects_of(row) -> list[dict]:
    """The ``effects`` list of report.json: each effect of a candidate's row with its parameters, their
    intervals and weakly-identified flags."""
    pu = row.get("parameter_uncertainty") or {}
    out = []
    for e, p in split_params(row["effect"], row["parameters"]):
        key = (lambda k: k) if "+" not in row["effect"] else (lambda k, e=e: f"{e}.{k}")
        u = {k: pu.get(key(k), {}) for k in p}
        out.append({"effect": e, "parameters": p, "interval": {k: u[k].get("interval") for k in p},
                    "weakly_identified": {k: u[k].get("weakly_identified") for k in p}})
    return out


#: rig effects whose force follows the clamp velocity: with the friction off nominal, either can be fitted by a
#: Stribeck law (a velocity-dependent friction force), so a verdict with a Stribeck law is checked against them
VELOCITY_LIKE = ("viscous_damping", "signal_delay")
#: the rig effects of one parameter: with a Coulomb mu, two parameters against a Stribeck law's three
ONE_PARAMETER_RIG = tuple(e for e in LIBRARY if e not in SPRING_LEVEL and len(effect_def(e).params) == 1)


def _velocity_alternatives(pb, choice, chain, singles, boots, ss_before, cnt, gap_before, zmax_before, opt):
    """A verdict holding ``stribeck_friction`` against the sets that replace that law by a Coulomb mu and a
    one-parameter rig effect (:data:`ONE_PARAMETER_RIG`, those this diagnosis considers; option
    ``stribeck_alternatives="velocity"``: :data:`VELOCITY_LIKE`), or by the rig effect alone: all are scored and
    :func:`~leafspring.gap.verdict.choose` picks among them with its tie and Occam rules, so that the Stribeck
    law (three parameters) stays only when it beats a set with fewer parameters by more than the tie margin;
    with the one-parameter effects, a set of fewer parameters that explains the data within the noise
    (:data:`~leafspring.gap.verdict.NOISE_RMS`) is taken outright. Returns (choice, the scored alternatives,
    the chain of accepted sets)."""
    best = choice.best
    parts = components(best.effect)
    if "stribeck_friction" not in parts:
        return choice, [], chain
    by = {r.effect: r for r in singles}
    fitted = dict(split_params(best.effect, best.row["parameters"]))
    st = fitted["stribeck_friction"]
    rest = [e for e in parts if e != "stribeck_friction"]
    alts = []
    rig_check = opt["stribeck_alternatives"] == "rig"
    # the rig effects this diagnosis considers (the "velocity" check: both, as before)
    for v in [e for e in ONE_PARAMETER_RIG if e in by] if rig_check else VELOCITY_LIKE:
        for head in (("friction_coefficient", v), (v,)):
            cand = tuple(rest) + head
            if v in rest or not compatible(cand):
                continue
            name = combined_name(cand)
            if name in by:  # a single effect: scored already
                alts.append(by[name])
                continue
            seeds = []
            for mu in (st["mu_kinetic"], st["mu_static"]):
                items = [(e, fitted[e]) for e in rest] + [(e, {"mu": mu} if e == "friction_coefficient" else
                                                            by[e].row["parameters"] if e in by else
                                                            nominal_params(e, pb.mu_nom)) for e in head]
                seeds.append(join_params(items)[1])
            alts.append(_score(pb, name, boots, ss_before, cnt, gap_before, seeds=seeds))
    if not alts:
        return choice, [], chain
    pool = sorted([best] + alts, key=lambda r: r.row["gap_after_heldout"])
    ch = choose(pool, boots, gap_before, zmax_before, opt)
    if rig_check and "stribeck_friction" in components(ch.best.effect):
        # Occam across sets that are not nested, by the nested pair's rule: a set of fewer parameters that
        # explains the data and leaves no held-out gap in excess of the noise cannot be beaten by more
        n_best = len(effect_def(ch.best.effect).params)
        quiet = [r for r in alts if len(effect_def(r.effect).params) < n_best
                 and r.row["gap_after_heldout"] <= NOISE_RMS and explains(r, gap_before, zmax_before, opt)]
        if quiet:
            pick = min(quiet, key=lambda r: (len(effect_def(r.effect).params), r.row["gap_after_heldout"]))
            ch = Choice(pick.effect, pick, [])
    if ch.best is best:
        return choice, alts, chain
    return ch, alts, chain[:-1] + [ch.best]


def _combinations(pb, singles, choice, effects, boots, ss_before, cnt, gap_before, zmax_before, opt):
    """The search over sets of up to ``MAX_COMBINED`` effects (module docstring, step 5); returns (choice,
    the scored combinations, the chain of accepted sets from the single effect on)."""
    by = {r.effect: r for r in singles}
    chain = [choice.best]

    def settled(c):  # explains the data and leaves nothing above the floor: no richer set can beat it by more
        return explains(c, gap_before, zmax_before, opt) and within_floor(c.row["gap_after_heldout"],
                                                                          c.row["zmax_after"], opt)

    if settled(choice.best):
        return choice, [], chain
    scored = {}

    def fitted(e):
        return by[e].row["parameters"] if e in by else nominal_params(e, pb.mu_nom)

    screened = {}

    def screen(parts, seed_items):
        """(name, seeds, sum z^2 of the fit on all tests): the cheap first look at a combination."""
        name = combined_name(parts)
        if name not in screened:
            seeds = [join_params(items)[1] for items in seed_items]
            params, cost = pb.fit(name, list(range(len(pb.cases))), seeds=seeds)
            screened[name] = (name, [params] + seeds, cost)
        return screened[name]

    def score(parts, seed_items):
        name = combined_name(parts)
        if name not in scored:
            _, seeds, _ = screen(parts, seed_items)
            scored[name] = _score(pb, name, boots, ss_before, cnt, gap_before, seeds=seeds)
        return scored[name]

    n_feat = max(int(cnt.sum()), 1)

    def score_best(looks):
        """K-fold scores of the best-fitting combinations (the fit on all tests within the tie margin of the
        best's, at most ``N_SCORED``) and of their nested simpler ones."""
        looks = sorted(looks, key=lambda x: x[2])
        g0 = np.sqrt(looks[0][2] / n_feat) if looks else 0.0
        names = [x[0] for x in looks[:N_SCORED]
                 if np.sqrt(x[2] / n_feat) <= max(g0 * (1 + opt["tie_rel"]), g0 + opt["tie_abs"])]
        for n in list(names):  # the nested simpler set too (fitted here if it was not a candidate), so that
            s = simpler_of(n)  # the nested rule can prefer it
            if s and s not in names:
                rich = dict(split_params(n, screened[n][1][0]))
                screen(components(s), [[(e, rich.get(e, fitted(e))) for e in components(s)],
                                       [(e, fitted(e)) for e in components(s)]])
                names.append(s)
        return [score(components(n), []) for n in names]

    def pair_seeds(a, b):
        return [[(a, fitted(a)), (b, fitted(b))], [(a, fitted(a)), (b, nominal_params(b, pb.mu_nom))],
                [(a, nominal_params(a, pb.mu_nom)), (b, fitted(b))]]

    def step(cands, subsets_of):
        cands = sorted(cands, key=lambda r: r.row["gap_after_heldout"])
        ch = choose(cands, boots, gap_before, zmax_before, opt)
        rich, prev = ch.best, chain[-1]
        subs = subsets_of(rich) + [prev]
        ok = beats_subsets(rich, subs, gap_before, zmax_before, opt) and (
            explains(rich, gap_before, zmax_before, opt) or not explains(prev, gap_before, zmax_before, opt))
        return ch, ok

    seeds = [r.effect for r in singles[:N_SEEDS]]
    seeds += [choice.best.effect] if choice.best.effect not in seeds else []
    pairs = score_best([screen((a, b), pair_seeds(a, b)) for a in seeds for b in effects
                        if b != a and compatible((a, b))])
    if not pairs:
        return choice, list(scored.values()), chain
    pc, ok = step(pairs, lambda r: [by[e] for e in components(r.effect) if e in by])
    if not ok:
        return choice, list(scored.values()), chain
    chain.append(pc.best)
    current = pc
    if MAX_COMBINED >= 3 and not settled(pc.best):
        P = pc.best
        pp = split_params(P.effect, P.row["parameters"])
        triples = score_best([screen(components(P.effect) + (c,), [pp + [(c, fitted(c))],
                                                                     pp + [(c, nominal_params(c, pb.mu_nom))]])
                              for c in effects if c not in components(P.effect)
                              and compatible(components(P.effect) + (c,))])

        def subsets3(r):
            parts = components(r.effect)
            subs = [by[e] for e in parts if e in by]
            for drop in parts:
                rest = tuple(e for e in parts if e != drop)
                subs.append(score(rest, [[(e, p) for e, p in split_params(r.effect, r.row["parameters"]) if e != drop],
                                         [(e, fitted(e)) for e in rest]]))
            return subs

        if triples:
            tc, ok = step(triples, subsets3)
            if ok:
                chain.append(tc.best)
                current = tc
    best = current.best
    verdict = best.effect if explains(best, gap_before, zmax_before, opt) else "unexplained"
    return Choice(verdict, best, current.ties), list(scored.values()), chain


def campaign_jobs(campaign) -> list[tuple]:
    """(conditions, friction law) of every FE record a diagnosis of ``campaign`` reads: each test at the
    nominal law and at the anchor laws."""
    conds = campaign.conditions()
    return [(c, law) for law in [None] + anchor_laws(campaign.spring.friction) for c in conds]


def run_diagnosis(campaign, model: str = "auto", element_size=None, cache_dir=None, n_folds=None, progress=None,
                  rig=None, options=None, workers=None, budget="auto") -> DiagnosisResult:
    """Build the rig (FE cached / surrogate), fit the surrogate to it, diagnose; the :class:`DiagnosisResult`.

    With the FE, the records the diagnosis needs (every test at the nominal law and at the anchor
    laws) are first computed on ``workers`` local processes (default: all cores) where not cached."""
    from .model import fitted_surrogate, make_rig

    if rig is None:
        rig = make_rig(campaign.spring, model, element_size, cache_dir)
    conds = campaign.conditions()
    if hasattr(rig, "prefetch"):
        rig.prefetch(campaign_jobs(campaign), workers=workers)
    surrogate, err = fitted_surrogate(rig, conds)
    if progress:
        progress.update(1, "model + surrogate")
    rep = diagnose(campaign, rig, surrogate, n_folds=n_folds, progress=progress, options=options, budget=budget)
    rep["surrogate_error"] = err
    rep["campaign"] = str(campaign.path) if campaign.path else None
    return rep


SPRING_EFFECTS = SPRING_LEVEL  # properties of the spring itself
RIG_EFFECTS = ("series_compliance", "bushing_viscoelastic", "viscous_damping", "signal_delay", "added_mass",
               "force_gain")  # corrections of the rig (fixture, sensors), not of the spring


def calibration(rep: dict, spring) -> tuple:
    """(calibrated SpringSpec, calibration dict) from a diagnosis: the nominal spring with the fitted
    spring-level properties (friction law) of the verdict, one effect or several; the rig-level corrections
    (series compliance, bushing, damper, delay, fixture mass, gain) listed separately. A Stribeck law is not a
    spring-file key: the spring gets mu_kinetic (what a sliding interface carries) and the full law is returned
    for ``SolverSettings(mu_static, mu_kinetic, v_stribeck)``."""
    v = rep["verdict"]
    cal = {"verdict": v, "spring_properties": {}, "rig_corrections": {}, "solver_settings": None}
    best = next((r for r in rep["ranking"] if r["effect"] == v), None)
    spec = spring
    for e, p in (split_params(v, best["parameters"]) if best is not None else []):
        if e == "friction_coefficient":
            spec = spring.with_friction(p["mu"])
            cal["spring_properties"] = {"contact.friction": p["mu"]}
        elif e == "stribeck_friction":
            spec = spring.with_friction(p["mu_kinetic"])
            cal["spring_properties"] = {"contact.friction": p["mu_kinetic"]}
            cal["solver_settings"] = {k: p[k] for k in ("mu_static", "mu_kinetic", "v_stribeck")}
        elif e in RIG_EFFECTS:
            cal["rig_corrections"].update({f"{e}.{k}": x for k, x in p.items()})
    if best is not None and best.get("plausibility"):
        cal["plausibility"] = best["plausibility"]
    return spec, cal
