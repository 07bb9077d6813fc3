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
5. **Uncertainty.** Bootstrap over tests of the held-out gap and shrink.

This module runs those steps (:func:`diagnose`, :func:`run_diagnosis`) and turns a verdict into a
calibrated spring (:func:`calibration`); :func:`leafspring.gap.report.write_report` writes what
:func:`diagnose` returns, a :class:`DiagnosisResult`.
"""
from __future__ import annotations

import time
from collections.abc import MutableMapping
from dataclasses import dataclass

import numpy as np

from .effects import LIBRARY
from .fit import parameter_uncertainty
from .localize import localize, separating_test
from .predict import Problem, anchor_laws
from .verdict import DEFAULTS, Candidate, choose, plausibility, within_floor

__all__ = ["diagnose", "run_diagnosis", "DiagnosisResult", "Problem", "DEFAULTS", "anchor_laws", "campaign_jobs",
           "within_floor", "parameter_uncertainty", "calibration"]

N_BOOT = 300  # bootstrap resamples over tests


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


def _score(pb: Problem, eff, boots, ss_before, cnt, gap_before) -> Candidate:
    """Fit an effect on all tests and on each fold's training tests; score it on the held-out tests
    (gap, shrink and their bootstrap intervals over tests ``boots``), flag and bound its parameters."""
    n = len(pb.cases)
    all_idx = list(range(n))
    heldout_ss = np.zeros(n)
    heldout_ss_noise = np.zeros(n)
    z_after = [None] * n
    fold_params = []
    full_params, _ = pb.fit(eff, all_idx)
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
    verdict, best, ties = choice.verdict, choice.best, choice.ties

    separating = None
    if verdict not in ("none", "unexplained") and ties:
        other = next(r for r in results if r.effect == ties[0])
        separating = separating_test(pb, best.row, other.row)

    localization = localize(pb, best if verdict not in ("none",) else None)
    ranking = [dict(r.row) for r in results]
    # put the chosen effect first if parsimony moved it
    ranking.sort(key=lambda r: (r["effect"] != best.effect, r["gap_after_heldout"]))
    ss_noise = np.array([float(z @ z) for z in z_noise_before])
    report = {
        "verdict": verdict,
        "ranking": ranking,
        "gap_before": gap_before,
        "gap_before_noise_only": _rms(ss_noise.sum(), cnt.sum()),
        "zmax_before_noise_only": float(max(np.max(np.abs(z)) for z in z_noise_before)),
        "model_budget": ({"relative": pb.budget.get("relative"), "source": pb.budget.get("source"),
                          "rule": pb.budget.get("rule"), "version": pb.budget.get("version"),
                          "components": pb.budget.get("components", ["reference"]),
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


SPRING_EFFECTS = ("friction_coefficient", "stribeck_friction")  # properties of the spring itself
RIG_EFFECTS = ("series_compliance", "bushing_viscoelastic", "viscous_damping", "signal_delay", "added_mass",
               "force_gain")  # corrections of the rig (fixture, sensors), not of the spring


def calibration(rep: dict, spring) -> tuple:
    """(calibrated SpringSpec, calibration dict) from a diagnosis: the nominal spring with the fitted
    spring-level properties (friction law) of the verdict; the rig-level corrections (series compliance,
    bushing, damper, delay, fixture mass, gain) listed separately. A Stribeck law is not a spring-file
    key: the spring gets mu_kinetic (what a sliding interface carries) and the full law is returned for
    ``SolverSettings(mu_static, mu_kinetic, v_stribeck)``."""
    v = rep["verdict"]
    cal = {"verdict": v, "spring_properties": {}, "rig_corrections": {}, "solver_settings": None}
    best = next((r for r in rep["ranking"] if r["effect"] == v), None)
    spec = spring
    if best is not None and v == "friction_coefficient":
        spec = spring.with_friction(best["parameters"]["mu"])
        cal["spring_properties"] = {"contact.friction": best["parameters"]["mu"]}
    elif best is not None and v == "stribeck_friction":
        p = best["parameters"]
        spec = spring.with_friction(p["mu_kinetic"])
        cal["spring_properties"] = {"contact.friction": p["mu_kinetic"]}
        cal["solver_settings"] = {k: p[k] for k in ("mu_static", "mu_kinetic", "v_stribeck")}
    elif best is not None and v in RIG_EFFECTS:
        cal["rig_corrections"] = {f"{v}.{k}": x for k, x in best["parameters"].items()}
    if best is not None and best.get("plausibility"):
        cal["plausibility"] = best["plausibility"]
    return spec, cal
