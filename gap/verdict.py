"""The verdict policy: which scored candidate, if any, explains the campaign, and which ones tie with it.

``none`` when the gap before is within the noise-and-model floor (:func:`within_floor`: RMS z and max
``|z|`` small); else the best-ranked effect if it explains the held-out data (gap after near the noise or
shrunk enough), otherwise ``unexplained``. Nested candidates (Coulomb mu inside Stribeck; series spring
inside the Kelvin bushing) that tie go to the simpler one; among other tied candidates the one with fewest
parameters is the verdict and the ties are reported (with the test that would separate them,
:func:`leafspring.gap.localize.separating_test`). Only candidates that explain the data tie with one that
does. Of a nested pair the simpler wins outright when it leaves no held-out gap in excess of the noise.
The thresholds are :data:`DEFAULTS`. :func:`plausibility` flags fitted laws that are physically doubtful.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .effects import EFFECTS, combined_name, components, effect_def, split_params
from .fit import params_to_unit
from .predict import MU_ANCHORS

__all__ = ["DEFAULTS", "NESTED", "NOISE_RMS", "Candidate", "Choice", "choose", "within_floor", "plausibility",
           "simpler_of", "beats_subsets", "explains"]

NESTED = {"stribeck_friction": "friction_coefficient", "bushing_viscoelastic": "series_compliance"}
#: held-out gap (RMS z) at or below which a candidate leaves no gap in excess of the noise: a richer law
#: (nested or with more parameters) cannot explain more than one that does
NOISE_RMS = 1.0


def simpler_of(effect):
    """The nested simpler law of an effect or of a combination (its richer parts replaced), or None."""
    if "+" not in effect:
        return NESTED.get(effect)
    parts = components(effect)
    if not any(p in NESTED for p in parts):
        return None
    return combined_name([NESTED.get(p, p) for p in parts])

DEFAULTS = dict(
    none_rms=1.5,  # gap before (RMS z) at or below which data and model agree within the noise ...
    none_zmax=5.5,  # ... provided no single feature is further off than this many sigma
    explained_shrink=0.8,  # a candidate explains the data when it removes this fraction of the excess gap ...
    explained_rms=2.0,  # ... or leaves a held-out RMS z below this while removing at least ...
    min_shrink=0.5,  # ... this fraction of the excess;
    zmax_keep=0.35,  # and its worst held-out feature is within max(1.2 none_zmax, zmax_keep x the worst before)
    tie_z=2.0,  # paired-bootstrap z (over tests) below which two candidates may tie ...
    tie_rel=0.15,  # ... if the other's held-out gap is also within 15 % of the best's ...
    tie_abs=0.5,  # ... or within 0.5 noise units of it
    velocity_check=True,  # a Stribeck verdict is checked against a Coulomb mu + a one-parameter rig effect ...
    stribeck_alternatives="rig",  # ... any of them, with the noise Occam rule ("velocity": damping, delay only)
)


@dataclass(eq=False)
class Candidate:
    """One candidate effect scored on a campaign: its ranking entry (``row``: fitted parameters, held-out gap,
    shrink, their bootstrap intervals, flags, parameter uncertainty) and, per test, its held-out sum of
    squared z-scores and held-out z-scores (None for a test no fold held out)."""

    row: dict
    heldout_ss: np.ndarray
    z_after: list

    @property
    def effect(self) -> str:
        return self.row["effect"]


@dataclass(eq=False)
class Choice:
    """The verdict (an effect name, ``none`` or ``unexplained``), the chosen candidate (the best explanation
    even when the verdict is ``none`` or ``unexplained``) and the effects tied with it."""

    verdict: str
    best: Candidate
    ties: list


def within_floor(gap, zmax, opt=None) -> bool:
    """The noise-and-model floor: a gap (RMS z) and a worst feature (max ``|z|``) that the verdict calls
    ``none`` (``none_rms``, ``none_zmax`` of :data:`DEFAULTS`). The one definition of the floor: the verdict
    uses it on the data, the blind benchmarks on the noise-free campaign to score what lies above it."""
    opt = DEFAULTS if opt is None else opt
    return gap <= opt["none_rms"] and zmax <= opt["none_zmax"]


def _explains(r, gap_before, zmax_before, opt) -> bool:
    """Does a candidate explain the held-out data (see DEFAULTS)?

    When the overall gap is within the noise and only single features are off, the candidate must
    bring every held-out feature within ``none_zmax``, by at least one sigma off the worst one (the
    shrink of an RMS at noise level means nothing, and neither does a worst feature moved by noise).
    Otherwise it must remove most of the excess gap and not leave its worst feature off.
    """
    if gap_before <= opt["none_rms"]:  # and it must bring the worst feature down by more than noise
        return r["zmax_after"] <= opt["none_zmax"] and zmax_before - r["zmax_after"] >= 1.0
    sh = r["shrink"] if np.isfinite(r["shrink"]) else 0.0
    worst_ok = r["zmax_after"] <= max(1.2 * opt["none_zmax"], opt["zmax_keep"] * zmax_before)
    return worst_ok and (sh >= opt["explained_shrink"] or (r["gap_after_heldout"] <= opt["explained_rms"]
                                                            and sh >= opt["min_shrink"]))


PLAUSIBLE_KINETIC_RATIO = 0.5  # a Stribeck law whose mu_k / mu_s is below this is flagged
BOUND_TOL = 1e-3  # a fitted parameter within this fraction of its (log-)range of a bound is "at its bound"


def plausibility(effect, params, mu_nom=None, fe_anchors=False) -> list[str]:
    """Flags on a fitted candidate: a parameter at its search bound, a Stribeck law whose kinetic friction
    is a small fraction of its static one, and (with FE anchors) a Coulomb mu at or beyond the outermost
    FE anchor, where the prediction is the surrogate's extrapolation from that anchor."""
    if "+" in effect:  # a combination: the flags of its parts
        return [f for e, p in split_params(effect, params) for f in plausibility(e, p, mu_nom, fe_anchors)]
    flags = []
    if effect == "friction_coefficient" and fe_anchors and mu_nom:
        lo, hi = min(MU_ANCHORS) * mu_nom, max(MU_ANCHORS) * mu_nom
        if not (lo * 1.01 < params["mu"] < hi * 0.99):
            flags.append(f"mu = {params['mu']:.4g} is at or beyond the outermost FE friction anchor "
                         f"({lo:.3g}..{hi:.3g}): there the prediction is the surrogate's extrapolation, and the "
                         f"fit can stall at the anchor; check with the FE at the fitted mu")
    u = params_to_unit(effect, params)
    for p, ui in zip(EFFECTS[effect].params, u):
        if ui <= BOUND_TOL or ui >= 1 - BOUND_TOL:
            flags.append(f"{p.name} = {params[p.name]:.4g} {p.unit} is at its search bound "
                         f"({p.lo:g}..{p.hi:g}): the fit wants more than the effect's range allows")
    if effect == "stribeck_friction" and params["mu_static"] > 0:
        r = params["mu_kinetic"] / params["mu_static"]
        if r < PLAUSIBLE_KINETIC_RATIO:
            flags.append(f"kinetic friction mu_k = {params['mu_kinetic']:.3g} is {r:.0%} of the static "
                         f"mu_s = {params['mu_static']:.3g}: implausible for steel on steel")
    return flags


def choose(candidates, boots, gap_before, zmax_before, opt) -> Choice:
    """The verdict among ``candidates`` (scored, sorted by held-out gap, best first).

    Two candidates tie when the other's held-out gap is within ``tie_rel`` (or ``tie_abs`` noise units)
    of the best's and a paired bootstrap over tests (``boots``: resampled test indices, one row per
    resample) does not tell them apart at ``tie_z``."""

    def paired_z(a, b):
        d = (b.heldout_ss[boots].sum(1) - a.heldout_ss[boots].sum(1))
        sd = np.std(d)
        return float(np.mean(d) / sd) if sd > 0 else (np.inf if np.mean(d) != 0 else 0.0)

    def tie(a, r):
        g0, g1 = a.row["gap_after_heldout"], r.row["gap_after_heldout"]
        close = g1 <= max(g0 * (1 + opt["tie_rel"]), g0 + opt["tie_abs"])
        return close and paired_z(a, r) < opt["tie_z"]

    def explains(c):
        return _explains(c.row, gap_before, zmax_before, opt)

    # Occam: among the candidates tied with the best, the one with the fewest parameters. A candidate
    # that does not explain the data (e.g. its worst held-out feature stays off) ties with none that
    # does: the pool is the tied candidates that explain it, if any.
    top = candidates[0]
    tied = [top] + [r for r in candidates[1:] if tie(top, r)]
    pool = [r for r in tied if explains(r)] or tied
    best = min(pool, key=lambda r: (len(effect_def(r.effect).params), r.row["gap_after_heldout"]))
    # Of a nested pair, the richer effect cannot explain more than the simpler one when the simpler
    # already leaves no held-out gap in excess of the noise (RMS z <= 1, a noise-corrected shrink of 100 %).
    # It cannot either when it beats the simpler by no more than the tie margin (in units of noise and
    # model-form budget together: what the model's known error could produce), or when its law is
    # implausible (a parameter at its bound, a kinetic friction a small fraction of the static) while the
    # simpler explains the data.
    simpler = next((r for r in candidates if r.effect == simpler_of(best.effect)), None)
    if simpler is not None and explains(simpler) and (
            simpler.row["gap_after_heldout"] <= NOISE_RMS or best.row["plausibility"]
            or simpler.row["gap_after_heldout"] - best.row["gap_after_heldout"] <= opt["tie_abs"]):
        best = simpler
        if best not in pool:
            pool.append(best)
    # nested pairs (mu in Stribeck, series spring in the Kelvin bushing) are one explanation, not a tie
    ties = [r.effect for r in pool if r is not best and simpler_of(best.effect) != r.effect
            and simpler_of(r.effect) != best.effect]

    if within_floor(gap_before, zmax_before, opt):
        verdict = "none"
    elif explains(best):
        verdict = best.effect
    else:
        verdict = "unexplained"
    return Choice(verdict, best, ties)


def explains(c, gap_before, zmax_before, opt) -> bool:
    """Does a scored candidate explain the held-out data (the rule of :func:`choose`)?"""
    return _explains(c.row, gap_before, zmax_before, opt)


def beats_subsets(rich, subsets, gap_before, zmax_before, opt) -> bool:
    """Whether a richer set of effects (a scored :class:`Candidate`) is preferred to each of ``subsets`` (scored
    candidates it contains, and the verdict so far): the rule of :func:`choose` for nested laws. It is not when
    a subset explains the data and leaves no held-out gap in excess of the noise (RMS z <= 1), when the richer
    set's held-out gap is not below the subset's by more than the tie margin ``tie_abs`` (in units of noise and
    model-form budget: what the model's known error could produce), or when a part of the richer set is
    implausible (a parameter at its bound, ...) while the subset explains the data."""
    g = rich.row["gap_after_heldout"]
    for s in subsets:
        s_ok = _explains(s.row, gap_before, zmax_before, opt)
        if s_ok and (s.row["gap_after_heldout"] <= NOISE_RMS or rich.row["plausibility"]):
            return False
        if s.row["gap_after_heldout"] - g <= opt["tie_abs"]:
            return False
    return True
