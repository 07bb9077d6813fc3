"""Diagnosis of the sim-to-real gap: where it lies, which effect causes it, how far it shrinks.

Method
------
1. **Prediction.** Every test is repeated on the virtual rig (the FE, cached; or the
   surrogate) at its manifest conditions. Features (:mod:`leafspring.gap.features`) of the
   measured and predicted records are compared.
2. **Noise.** Each channel's white-noise level is estimated from the data (robust second
   differences, :func:`~leafspring.gap.features.noise_sigma`); the features' standard
   deviations follow by Monte Carlo (the predicted record plus that noise, ``N_MC`` times),
   plus a modelling floor ``FLOOR`` x the feature's scale. Gaps are RMS z-scores: 1 means
   "as far apart as the noise makes them".
3. **Candidates.** Each effect of :data:`~leafspring.gap.effects.LIBRARY` predicts features
   as follows: transform effects act exactly on the predicted (FE) record; friction effects
   and the impact response are *surrogate-corrected*: features = FE features + (surrogate
   with effect - surrogate nominal), so the surrogate's own error cancels to first order.
   Parameters are fitted (coarse grid, then bounded least squares) on the training folds of a
   K-fold split of the tests and scored on the held-out fold; every test is held out once.
4. **Verdict.** ``none`` when the gap before is within the noise (RMS z and max |z| small);
   else the best-ranked effect if it explains the held-out data (gap after near the noise or
   shrunk enough), otherwise ``unexplained`` with the residual localised. Nested candidates
   (Coulomb mu inside Stribeck; series spring inside the Kelvin bushing) that tie go to the
   simpler one; among other tied candidates the one with fewest parameters is the verdict and
   the ties are reported with the test that would separate them. Only candidates that explain
   the data tie with one that does. Of a nested pair the simpler wins outright when it leaves
   no held-out gap in excess of the noise.
5. **Uncertainty.** Bootstrap over tests of the held-out gap and shrink.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from .effects import EFFECTS, IMPACT_NEUTRAL, LIBRARY, nominal_params, surrogate_with, transform_record
from .features import FEATURES, features_of, fold_loop, noise_sigma
from .surrogate import Record

log = logging.getLogger(__name__)

__all__ = ["diagnose", "run_diagnosis", "Problem", "DEFAULTS", "anchor_laws", "campaign_jobs", "within_floor",
           "parameter_uncertainty"]

N_MC = 20  # Monte-Carlo replicates for the feature noise: +-16 % on sigma, enough for z-scores
FLOOR = 0.002  # modelling floor on each feature, x its scale: surrogate-delta and sampling effects
# Features whose identification is coarser than FLOOR x scale: the floor is this absolute value
# (damping ratio of a friction-damped decay: amplitude-dependent, +-0.002 critical) or this
# relative one (accelerance: the peak of a 1 ms pulse response depends on local contact detail the
# 1-D surrogate does not model, +-5 %).
# The static unload (stick) stiffness is a staircase in mu: it is set by which contact points stick at
# the reversal (FE, reference spring, benchmarks/friction_staircase.py: +0.7 % from mu = 0.300 to 0.305,
# +4.1 % from 0.315 to 0.320, -0.3 to -0.5 % at three other 0.005 steps; the secant moves +0.06 % per
# step throughout), so a model at any other friction than the rig's predicts it no better than +-2 %.
FLOOR_ABS = {"damping_ratio": 0.002}
FLOOR_REL = {"accelerance": 0.05, "k_unload": 0.02}
# Friction anchors: with the FE as the model, the campaign's tests are also run at these multiples of
# the nominal mu (once per spring, cached); a friction prediction then blends the surrogate-bridged
# predictions from the two nearest anchors (``Problem._anchor_weights``), so the surrogate only bridges
# |d mu| <= 10 % of mu (and, for Stribeck, part of the velocity dependence). The anchors span 0.6..1.4 x
# nominal at the same 0.1 spacing: a Coulomb mu from 2/3 to 4/3 of nominal (e.g. 0.2 and 0.4 on a 0.3
# spring) is inside the anchored range with a margin beyond the plausibility flag's 1 % (with 0.8..1.2 a
# mu 0.4 fit stalled at the outermost anchor, 0.36), and each anchor's leave-one-out bridge (the
# erratic-part estimate of ``Problem._bridge_errors``) still spans one 10 % step.
MU_ANCHORS = (0.6, 0.7, 0.8, 0.9, 1.1, 1.2, 1.3, 1.4)
# Stribeck anchors (FE only, cached like the mu anchors): (mu_static / mu_nom, mu_kinetic / mu_static,
# v_stribeck in m/s). A Stribeck prediction blends the two nearest anchors of all (Coulomb ones
# included) in the coordinates of ``_friction_coords``, so the surrogate bridges a small step in the
# drop and the velocity scale instead of the whole velocity dependence.
STRIBECK_ANCHORS = tuple((1.0, r, v) for r in (0.9, 0.7) for v in (0.02, 0.1))


def anchor_laws(mu_nom) -> list[dict]:
    """The friction laws of the FE anchors (Coulomb, then Stribeck) of a spring with nominal mu."""
    return ([{"mu": mu_nom * f} for f in MU_ANCHORS]
            + [{"mu_static": mu_nom * fs, "mu_kinetic": mu_nom * fs * r, "v_stribeck": v} for fs, r, v in STRIBECK_ANCHORS])


def _friction_coords(law, mu_nom):
    """(mean mu, drop mu_s - mu_k, drop x log10 velocity scale), all relative to mu_nom."""
    if "mu" in law:
        a = b = law["mu"] / mu_nom
        v = 0.05
    else:
        a, b, v = law["mu_static"] / mu_nom, law["mu_kinetic"] / mu_nom, max(law["v_stribeck"], 1e-6)
    return np.array([0.5 * (a + b), a - b, (a - b) * np.log10(v / 0.05)])
N_BOOT = 300  # bootstrap resamples over tests
N_STARTS = 3  # least-squares refinements (from the best grid points) for multi-parameter effects
NESTED = {"stribeck_friction": "friction_coefficient", "bushing_viscoelastic": "series_compliance"}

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
)


@dataclass
class TestCase:
    test: object  # RigTest
    cond: dict
    base: Record
    meas: dict
    sigma: dict  # noise (and modelling floor) in quadrature with the model-form budget, if any
    scale: dict
    sigma_noise: dict = field(default_factory=dict)  # noise and modelling floor alone
    s0: dict = field(default_factory=dict)  # surrogate nominal features
    bias: dict = field(default_factory=dict)  # noise-induced bias of each feature (MC mean - clean)
    fold: int = 0


def _feats(kind, rec, cond):
    return features_of(kind, rec.time, getattr(rec, "displacement", None), getattr(rec, "force", None),
                       getattr(rec, "acceleration", None), getattr(rec, "hammer_force", None),
                       cond.get("frequency"), cond.get("preload"))


def _scales(kind, f):
    if kind == "static":
        k = abs(f.get("k_secant", np.nan))
        return {"k_secant": k, "k_tangent_load": k, "k_unload": abs(f.get("k_unload", np.nan)),
                "width_mid": abs(f.get("_P", np.nan)),
                "x_top": abs(f.get("x_top", np.nan))}
    if kind == "cyclic":
        F0 = abs(f.get("_F0", np.nan))
        return {"S": abs(f["S"]), "E": abs(f["E"]), "D": abs(f["D"]), "width_mid": F0, "F_top": F0, "F_bottom": F0,
                "k_reversal": abs(f["k_reversal"]), "phase": 0.1, "x_drift": abs(f.get("_x0", np.nan))}
    return {"natural_frequency_Hz": abs(f["natural_frequency_Hz"]),
            "damping_ratio": max(abs(f.get("damping_ratio", 0.0) or 0.0), 0.01),
            "accelerance": abs(f.get("accelerance", np.nan))}


def _unit_to_params(effect, u, mu_nom):
    out = {}
    for p, ui in zip(EFFECTS[effect].params, u):
        ui = float(np.clip(ui, 0.0, 1.0))
        out[p.name] = p.lo * (p.hi / p.lo) ** ui if p.log else p.lo + ui * (p.hi - p.lo)
    return out


def _params_to_unit(effect, params):
    u = []
    for p in EFFECTS[effect].params:
        v = params[p.name]
        if not np.isfinite(v):
            u.append(1.0)
        elif p.log:
            u.append(float(np.clip(np.log(max(v, 1e-300) / p.lo) / np.log(p.hi / p.lo), 0, 1)))
        else:
            u.append(float(np.clip((v - p.lo) / (p.hi - p.lo), 0, 1)))
    return np.array(u)


class Problem:
    """The campaign prepared for fitting: measured/predicted features, noise, surrogate baselines."""

    def __init__(self, campaign, rig, surrogate, n_folds=None, budget="auto"):
        from .budget import load_budget, relative_for

        self.campaign, self.rig, self.surrogate = campaign, rig, surrogate
        self.mu_nom = campaign.spring.friction
        # the model-form budget (gap.budget): the FE's known error per feature, in quadrature with the noise
        self.budget = load_budget(rig) if budget == "auto" else budget
        self.cases: list[TestCase] = []
        self.noise = {}
        for t in campaign.tests:
            cond = t.conditions()
            if t.kind == "static" and cond.get("preload") is None:
                cond["preload"] = campaign.spring.preload
            base = rig.record(cond)
            meas = _feats(t.kind, t, cond)
            if t.kind == "impact":
                sig = {"acceleration": noise_sigma(t.acceleration)}
                if t.hammer_force is not None:
                    sig["hammer_force"] = noise_sigma(t.hammer_force)
            else:
                sig = {"displacement": noise_sigma(t.displacement), "force": noise_sigma(t.force)}
            self.noise[t.name] = sig
            pred = _feats(t.kind, base, cond)
            pred["_P"] = cond.get("preload")
            scale = _scales(t.kind, pred)
            sigma_noise, bias = self._mc_sigma(t, base, cond, sig, scale, pred)
            rel = relative_for(self.budget, t.kind, cond)
            sigma = {k: float(np.hypot(v, rel.get(k, 0.0) * scale[k])) if np.isfinite(scale[k]) else v
                     for k, v in sigma_noise.items()}
            case = TestCase(t, cond, base, meas, sigma, scale, sigma_noise=sigma_noise, bias=bias)
            case.s0 = _feats(t.kind, surrogate.run(cond), cond)
            self.cases.append(case)
        self.base_feats = [self._base_pred(c) for c in self.cases]
        s0 = [c.s0 for c in self.cases]
        # Anchors of each friction candidate: (coordinates, model features per test, surrogate features
        # per test). The nominal model is the first anchor of both; with the FE as the model the
        # campaign's tests are also run at MU_ANCHORS (both candidates) and STRIBECK_ANCHORS (Stribeck).
        nominal = (_friction_coords({"mu": self.mu_nom}, self.mu_nom), self.base_feats, s0)
        self.anchor_sets = {"friction_coefficient": [nominal], "stribeck_friction": [nominal]}
        if getattr(rig, "name", "") == "fe":
            for law in anchor_laws(self.mu_nom):
                eff = "friction_coefficient" if "mu" in law else "stribeck_friction"
                sm = surrogate_with(surrogate, eff, law)
                anchor = (_friction_coords(law, self.mu_nom),
                          [_feats(c.test.kind, rig.record(c.cond, friction=law), c.cond) for c in self.cases],
                          [_feats(c.test.kind, sm.run(c.cond), c.cond) for c in self.cases])
                if eff == "friction_coefficient":
                    self.anchor_sets[eff].append(anchor)
                self.anchor_sets["stribeck_friction"].append(anchor)
        self.bridge_error = {eff: self._bridge_errors(a) for eff, a in self.anchor_sets.items()}
        self._assign_folds(n_folds)

    # ---- friction predictions bridged from anchors ------------------------------------------
    @staticmethod
    def _anchor_weights(coords, x, exclude=None) -> dict:
        """Blending weights of the anchors at ``coords`` for a law at ``x``: the two nearest, with
        Franke-Little weights ((R - d) / (R d))^2, R the distance to the third nearest. Continuous in
        ``x`` (a fit sees no jump where the nearest anchor changes) and exact at an anchor."""
        idx = [m for m in range(len(coords)) if m != exclude]
        d = {m: float(np.sqrt(np.sum((coords[m] - x) ** 2))) for m in idx}
        m0 = min(idx, key=d.get)
        if d[m0] < 1e-12 or len(idx) == 1:
            return {m0: 1.0}
        ds = sorted(d.values())
        R = ds[2] if len(ds) > 2 else 2.0 * ds[1]
        w = {m: ((R - d[m]) / (R * d[m])) ** 2 for m in idx if d[m] < R}
        tot = sum(w.values())
        return {m: v / tot for m, v in w.items()}

    @staticmethod
    def _bridge(kind, base, s0, s1) -> dict:
        """A prediction from an anchor: the anchor's model features ``base`` plus the surrogate's
        increment from the anchor (``s0``) to the target (``s1``); ratios for the impact's frequency
        and accelerance, differences otherwise."""
        if kind == "impact":
            return {"natural_frequency_Hz": base["natural_frequency_Hz"] * s1["natural_frequency_Hz"]
                    / s0["natural_frequency_Hz"],
                    "damping_ratio": base["damping_ratio"] + np.nan_to_num(s1["damping_ratio"] - s0["damping_ratio"]),
                    "accelerance": base["accelerance"] * s1["accelerance"] / s0["accelerance"]}
        return {k: base[k] + s1[k] - s0[k] for k in FEATURES[kind]}

    def _bridged(self, anchors, i, weights, s1) -> dict:
        kind = self.cases[i].test.kind
        out = dict.fromkeys(FEATURES[kind], 0.0)
        for m, w in weights.items():
            p = self._bridge(kind, anchors[m][1][i], anchors[m][2][i], s1)
            for k in out:
                out[k] += w * p[k]
        return out

    def _bridge_errors(self, anchors) -> list:
        """Erratic-part variance of the model at each anchor, per test and feature (leave one out).

        Model: a feature = smooth(law) + eps(law), where eps is the part that depends on the friction
        state erratically (the stick configuration a relaxation settles into, stick-slip spikes in a
        pulse response): independent between distinct laws, variance s^2 varying slowly. Anchor j is
        predicted from the others exactly as :meth:`predict` predicts a fitted law; its miss e_j has
        E e_j^2 = s^2 (1 + sum w^2), so e_j^2 / (1 + sum w^2) estimates s^2 at anchor j; the mean of
        that over the anchors of j's family (Coulomb, or velocity-weakening: then at least the Coulomb
        pool) is s_j^2. A smooth part that the bridge
        misses counts as erratic here; that overestimates (the loo bridge spans a whole spacing, a
        prediction at most half of it), on the safe side. With a single anchor (the surrogate as the
        model) there is nothing to bridge: no entry.
        """
        if len(anchors) < 2:
            return []
        coords = [a[0] for a in anchors]
        loo = []
        for j in range(len(anchors)):
            w = self._anchor_weights(coords, coords[j], exclude=j)
            f = 1.0 + sum(v * v for v in w.values())
            per_test = []
            for i, c in enumerate(self.cases):
                pred = self._bridged(anchors, i, w, anchors[j][2][i])
                fe = anchors[j][1][i]
                per_test.append({k: float((fe[k] - pred[k]) ** 2 / f) if np.isfinite(fe.get(k, np.nan) - pred[k]) else 0.0
                                 for k in FEATURES[c.test.kind]})
            loo.append(per_test)
        # One anchor's e_j^2 is a one-degree-of-freedom estimate (it can be near zero by chance): pool it
        # over the anchors of the same family, Coulomb (no drop) or velocity-weakening. The Coulomb
        # anchors measure the erratic dependence on mu itself, which every law shares (the static test,
        # at rest, sees mu_static alone, and all velocity-weakening anchors share one mu_static): a
        # velocity-weakening anchor gets the larger of its family's pool and the Coulomb one.
        weak = [bool(abs(x[1]) > 1e-12) for x in coords]

        def pool(members):
            return [{k: float(np.mean([loo[m][i][k] for m in members])) if members else 0.0
                     for k in FEATURES[c.test.kind]} for i, c in enumerate(self.cases)]

        coulomb = pool([m for m in range(len(anchors)) if not weak[m]])
        vw = [{k: max(a[k], b[k]) for k in a} for a, b in zip(coulomb, pool([m for m in range(len(anchors)) if weak[m]]))]
        return [vw if weak[j] else coulomb for j in range(len(anchors))]

    def _weights(self, effect, params) -> dict:
        return self._anchor_weights([a[0] for a in self.anchor_sets[effect]], _friction_coords(params, self.mu_nom))

    def _pred_sigma(self, i, effect, params) -> dict:
        """Standard deviation of a friction candidate's own prediction of test i: the erratic part at
        the law (the anchors' variance, blended) and at the anchors it is bridged from,
        sqrt(sum w s_j^2 + sum w^2 s_j^2) (see :meth:`_bridge_errors`); zero at an anchor itself."""
        var = self.bridge_error.get(effect)
        if not var:
            return {}
        w = self._weights(effect, params)
        if len(w) == 1:  # the law is an anchor: the prediction is the model itself
            return {}
        keys = FEATURES[self.cases[i].test.kind]
        return {k: float(np.sqrt(sum((wj + wj * wj) * var[j][i][k] for j, wj in w.items()))) for k in keys}

    # ---- noise -------------------------------------------------------------------------
    def _mc_sigma(self, t, base, cond, sig, scale, clean):
        """Feature standard deviation and noise bias (MC mean - clean value) under the data's noise."""
        rng = np.random.default_rng(12345)  # fixed: the MC only measures feature spread
        # resample the prediction onto the measured sample count so sampling matches the data
        n = t.time.size
        tt = np.linspace(base.time[0], base.time[-1], n) if t.kind != "impact" else base.time
        vals = {k: [] for k in FEATURES[t.kind]}
        for _ in range(N_MC):
            if t.kind == "impact":
                a = base.acceleration + sig["acceleration"] * rng.standard_normal(base.time.size)
                h = base.hammer_force
                if h is not None and "hammer_force" in sig:
                    h = h + sig["hammer_force"] * rng.standard_normal(h.size)
                rec = Record("impact", base.time, acceleration=a, hammer_force=h)
            else:
                x = np.interp(tt, base.time, base.displacement) + sig["displacement"] * rng.standard_normal(n)
                f = np.interp(tt, base.time, base.force) + sig["force"] * rng.standard_normal(n)
                rec = Record(t.kind, tt, displacement=x, force=f)
            fe = _feats(t.kind, rec, cond)
            for k in vals:
                vals[k].append(fe.get(k, np.nan))
        out, bias = {}, {}
        for k, v in vals.items():
            v = np.asarray(v, float)
            ok = np.isfinite(v).sum() > 2
            s = np.nanstd(v, ddof=1) if ok else np.nan
            floor = FLOOR_ABS.get(k, FLOOR_REL.get(k, FLOOR) * scale[k])
            out[k] = float(np.sqrt((0.0 if not np.isfinite(s) else s) ** 2 + floor ** 2))
            b = float(np.nanmean(v) - clean.get(k, np.nan)) if ok else 0.0
            bias[k] = b if np.isfinite(b) else 0.0
        return out, bias

    def _assign_folds(self, n_folds):
        n = len(self.cases)
        k = n_folds or (4 if n >= 10 else 3)
        self.n_folds = max(min(k, n), 2)
        order = sorted(range(n), key=lambda i: (self.cases[i].test.kind, self.cases[i].cond.get("frequency", 0),
                                                 self.cases[i].cond.get("amplitude", 0),
                                                 self.cases[i].cond.get("preload", 0)))
        for r, i in enumerate(order):
            self.cases[i].fold = r % self.n_folds

    # ---- predictions ---------------------------------------------------------------------
    def _base_pred(self, c):
        return _feats(c.test.kind, c.base, c.cond)

    def predict(self, i, effect, params) -> dict:
        """Predicted features of test i with an effect (None: the model as it is)."""
        c = self.cases[i]
        base, s0 = self.base_feats[i], c.s0
        if effect is None:
            return base
        kind = c.test.kind
        if effect in ("friction_coefficient", "stribeck_friction"):
            if kind == "impact" and effect in IMPACT_NEUTRAL:
                return base
            s1 = _feats(kind, surrogate_with(self.surrogate, effect, params).run(c.cond), c.cond)
            return self._bridged(self.anchor_sets[effect], i, self._weights(effect, params), s1)
        if kind == "impact":
            if effect in IMPACT_NEUTRAL:
                return base
            f1 = _feats(kind, surrogate_with(self.surrogate, effect, params).run(c.cond), c.cond)
            out = self._bridge(kind, base, s0, f1)
            if effect == "added_mass":  # the blow accelerates the clamp's local mass: 1/a -> 1/a + m
                out["accelerance"] = 1.0 / (1.0 / base["accelerance"] + params["mass"])
            return out
        if kind == "static" and effect in ("viscous_damping", "added_mass", "signal_delay"):
            return base  # quasi-static: rate effects vanish
        return _feats(kind, transform_record(c.base, effect, params), c.cond)

    def z(self, i, pred, effect=None, params=None, noise_only=False) -> np.ndarray:
        """z-scores of test i's features against a prediction (of ``effect`` with ``params``, whose
        own prediction uncertainty, if any, adds to the noise in quadrature). ``noise_only``: in units
        of the noise alone (without the model-form budget): the gap "beyond noise"."""
        c = self.cases[i]
        ps = self._pred_sigma(i, effect, params) if effect else {}
        sig = c.sigma_noise if noise_only and c.sigma_noise else c.sigma
        out = []
        for k in FEATURES[c.test.kind]:
            m, p = c.meas.get(k, np.nan), pred.get(k, np.nan) + c.bias.get(k, 0.0)
            s = float(np.hypot(sig[k], ps.get(k, 0.0)))
            out.append((m - p) / s if np.isfinite(m) and np.isfinite(p) and s > 0 else 0.0)
        return np.asarray(out)

    def zc(self, i, effect, params) -> np.ndarray:
        """z-scores of test i against a candidate's prediction."""
        return self.z(i, self.predict(i, effect, params), effect, params)

    def residuals(self, idx, effect, params) -> np.ndarray:
        return np.concatenate([self.zc(i, effect, params) for i in idx])

    # ---- fitting ---------------------------------------------------------------------------
    def fit(self, effect, idx, start=None):
        """Fit an effect's parameters on tests ``idx``; returns (params, sum z^2).

        Without ``start``: a coarse grid in the unit cube of the (log-)bounded parameters, then
        bounded least squares from the best grid points. With ``start`` (parameters, e.g. the
        all-tests fit warm-starting a training fold): least squares from there, plus the
        no-effect point as a guard.
        """
        from scipy.optimize import least_squares

        d = len(EFFECTS[effect].params)
        if start is not None:
            starts = np.vstack([_params_to_unit(effect, start)[None],
                                _params_to_unit(effect, nominal_params(effect, self.mu_nom))[None]])
            costs = [float(r @ r) for r in (self.residuals(idx, effect, _unit_to_params(effect, u, self.mu_nom))
                                            for u in starts)]
            order = np.argsort(costs)
            u, cost = starts[order[0]], costs[order[0]]

            def res0(uu):
                return self.residuals(idx, effect, _unit_to_params(effect, uu, self.mu_nom))

            try:
                sol = least_squares(res0, starts[0], bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=20 * d,
                                    x_scale=0.1)
                if 2 * sol.cost < cost:
                    u, cost = sol.x, float(2 * sol.cost)
            except (ValueError, FloatingPointError) as exc:
                log.warning("refining %s failed (%s)", effect, exc)
            return _unit_to_params(effect, u, self.mu_nom), cost
        per_axis = {1: 13, 2: 6, 3: 4}[d]
        axes = [np.linspace(0, 1, per_axis)] * d
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, d)
        starts = np.vstack([grid, _params_to_unit(effect, nominal_params(effect, self.mu_nom))[None]])
        costs = []
        for u in starts:
            r = self.residuals(idx, effect, _unit_to_params(effect, u, self.mu_nom))
            costs.append(float(r @ r))
        order = np.argsort(costs)
        u, cost = starts[order[0]], costs[order[0]]

        def res(uu):
            return self.residuals(idx, effect, _unit_to_params(effect, uu, self.mu_nom))

        for j in order[: (1 if d == 1 else N_STARTS)]:  # refine from the best grid points
            try:
                sol = least_squares(res, starts[j], bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=30 * d,
                                    x_scale=0.1)
            except (ValueError, FloatingPointError) as exc:  # a failed refinement keeps the grid optimum
                log.warning("refining %s failed (%s); keeping the grid optimum", effect, exc)
                continue
            if 2 * sol.cost < cost:
                u, cost = sol.x, float(2 * sol.cost)
        return _unit_to_params(effect, u, self.mu_nom), cost


def within_floor(gap, zmax, opt=None) -> bool:
    """The noise-and-model floor: a gap (RMS z) and a worst feature (max |z|) that the verdict calls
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


def _rms(sum_sq, n):
    return float(np.sqrt(sum_sq / max(n, 1)))


def _shrink(before, after):
    """Noise-corrected shrink: fraction of the gap in excess of the noise (E z^2 = 1) removed."""
    eb, ea = max(before ** 2 - 1.0, 0.0), max(after ** 2 - 1.0, 0.0)
    return float(1.0 - np.sqrt(ea / eb)) if eb > 0 else float("nan")


UNCERTAINTY_STEP = 1e-3  # finite-difference step of the parameter Jacobian, in the unit cube of the search range
PARAM_TOLERANCE = 0.1  # a parameter is "weakly identified" when its interval's half-width exceeds this share of
PARAM_TOLERANCE_MU = 0.02  # its distance from the no-effect value (of the value for a stiffness; mu: this absolute)


def parameter_uncertainty(pb, effect, params, idx) -> dict:
    """How well the tests ``idx`` pin down an effect's fitted parameters, linearised at the fit.

    With r(u) the z-scores of the fit (noise and model-form budget in quadrature), J = dr/du its
    Jacobian in the unit cube of the search range and G = (J^T J)^+ J^T the map from a change of the
    residuals to a change of the parameters:

    * ``noise_sd``: the parameter's standard deviation from the data's noise alone,
      sqrt(diag(G diag((sigma_noise / sigma)^2) G^T));
    * ``model_form_bound``: the largest shift a model error of the size of the budget can cause, with
      its sign unknown per test and feature: sum_i |G_ji| b_i / sigma_i (b_i the budget's sigma). The
      budget is a systematic error (e.g. the FE's loop energy a fraction of a percent low at every
      amplitude), not noise: it does not average out over tests, and a fit absorbs it into any
      parameter whose signature looks alike at the tested conditions (a signal delay or a Kelvin
      damping, at loops of one frequency, and that loop-energy error); this bound is what it can do.

    The ``interval`` is the value +- (2 noise_sd + model_form_bound) (multiplicatively for a
    log-scaled parameter); ``weakly_identified`` when its half-width exceeds ``PARAM_TOLERANCE`` of the
    parameter's distance from its no-effect value (its value, for a stiffness; mu: ``PARAM_TOLERANCE_MU``).
    """
    defs = EFFECTS[effect].params
    u0 = _params_to_unit(effect, params)
    d = len(defs)
    r0 = pb.residuals(idx, effect, params)
    J = np.zeros((r0.size, d))
    for j in range(d):
        lo, hi = max(u0[j] - UNCERTAINTY_STEP, 0.0), min(u0[j] + UNCERTAINTY_STEP, 1.0)
        up, um = u0.copy(), u0.copy()
        up[j], um[j] = hi, lo
        J[:, j] = (pb.residuals(idx, effect, _unit_to_params(effect, up, pb.mu_nom))
                   - pb.residuals(idx, effect, _unit_to_params(effect, um, pb.mu_nom))) / max(hi - lo, 1e-12)
    # per residual: the share of its sigma that is noise, and the budget's sigma in its units
    noise_frac, budget_frac = [], []
    for i in idx:
        c = pb.cases[i]
        ps = pb._pred_sigma(i, effect, params)
        for k in FEATURES[c.test.kind]:
            st = float(np.hypot(c.sigma[k], ps.get(k, 0.0)))
            sn = float(np.hypot(c.sigma_noise.get(k, c.sigma[k]), ps.get(k, 0.0)))
            sb = float(np.sqrt(max(c.sigma[k] ** 2 - c.sigma_noise.get(k, c.sigma[k]) ** 2, 0.0)))
            noise_frac.append(sn / st if st > 0 else 0.0)
            budget_frac.append(sb / st if st > 0 else 0.0)
    noise_frac, budget_frac = np.array(noise_frac), np.array(budget_frac)
    G = np.linalg.pinv(J.T @ J) @ J.T
    sd_u = np.sqrt(np.maximum(np.einsum("ji,i,ji->j", G, noise_frac ** 2, G), 0.0))
    mf_u = np.abs(G) @ budget_frac
    out = {}
    for j, p in enumerate(defs):
        v = params[p.name]
        if p.log:
            span = float(np.log(p.hi / p.lo))
            s_ln, m_ln = float(sd_u[j] * span), float(mf_u[j] * span)
            half = min(2 * s_ln + m_ln, 50.0)  # an unidentified parameter: an interval over the whole range
            sd, mf = v * s_ln, v * m_ln
            interval = [v * float(np.exp(-half)), v * float(np.exp(half))]
            rel_half = float(np.expm1(half))
        else:
            span = p.hi - p.lo
            sd, mf = float(sd_u[j] * span), float(mf_u[j] * span)
            interval = [v - 2 * sd - mf, v + 2 * sd + mf]
            rel_half = None
        half_abs = 0.5 * (interval[1] - interval[0])
        if p.name in ("mu", "mu_static", "mu_kinetic"):
            weak = half_abs > PARAM_TOLERANCE_MU
        elif p.neutral is not None and np.isfinite(p.neutral):
            weak = (half_abs > PARAM_TOLERANCE * abs(v - p.neutral)) if rel_half is None else \
                (rel_half > PARAM_TOLERANCE if p.neutral == 0.0 else half_abs > PARAM_TOLERANCE * abs(v - p.neutral))
        else:
            weak = (rel_half if rel_half is not None else half_abs / max(abs(v), 1e-300)) > PARAM_TOLERANCE
        out[p.name] = {"value": float(v), "noise_sd": float(sd), "model_form_bound": float(mf),
                       "interval": [float(interval[0]), float(interval[1])], "weakly_identified": bool(weak)}
    return out


PLAUSIBLE_KINETIC_RATIO = 0.5  # a Stribeck law whose mu_k / mu_s is below this is flagged
BOUND_TOL = 1e-3  # a fitted parameter within this fraction of its (log-)range of a bound is "at its bound"


def plausibility(effect, params, mu_nom=None, fe_anchors=False) -> list[str]:
    """Flags on a fitted candidate: a parameter at its search bound, a Stribeck law whose kinetic friction
    is a small fraction of its static one, and (with FE anchors) a Coulomb mu at or beyond the outermost
    FE anchor, where the prediction is the surrogate's extrapolation from that anchor."""
    flags = []
    if effect == "friction_coefficient" and fe_anchors and mu_nom:
        lo, hi = min(MU_ANCHORS) * mu_nom, max(MU_ANCHORS) * mu_nom
        if not (lo * 1.01 < params["mu"] < hi * 0.99):
            flags.append(f"mu = {params['mu']:.4g} is at or beyond the outermost FE friction anchor "
                         f"({lo:.3g}..{hi:.3g}): there the prediction is the surrogate's extrapolation, and the "
                         f"fit can stall at the anchor; check with the FE at the fitted mu")
    u = _params_to_unit(effect, params)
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


def diagnose(campaign, rig, surrogate, n_folds=None, effects=LIBRARY, progress=None, options=None,
             budget="auto") -> dict:
    """Run the diagnosis; returns the report dictionary (see module docstring).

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
        results.append({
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
            "_heldout_ss": heldout_ss, "_z_after": z_after,
        })
        if progress:
            progress.update(1, eff)
    results.sort(key=lambda r: r["gap_after_heldout"])

    def paired_z(a, b):
        d = (b["_heldout_ss"][boots].sum(1) - a["_heldout_ss"][boots].sum(1))
        sd = np.std(d)
        return float(np.mean(d) / sd) if sd > 0 else (np.inf if np.mean(d) != 0 else 0.0)

    def tie(a, r):
        g0, g1 = a["gap_after_heldout"], r["gap_after_heldout"]
        close = g1 <= max(g0 * (1 + opt["tie_rel"]), g0 + opt["tie_abs"])
        return close and paired_z(a, r) < opt["tie_z"]

    # Occam: among the candidates tied with the best, the one with the fewest parameters. A candidate
    # that does not explain the data (e.g. its worst held-out feature stays off) ties with none that
    # does: the pool is the tied candidates that explain it, if any.
    top = results[0]
    tied = [top] + [r for r in results[1:] if tie(top, r)]
    pool = [r for r in tied if _explains(r, gap_before, zmax_before, opt)] or tied
    best = min(pool, key=lambda r: (len(EFFECTS[r["effect"]].params), r["gap_after_heldout"]))
    # Of a nested pair, the richer effect cannot explain more than the simpler one when the simpler
    # already leaves no held-out gap in excess of the noise (RMS z <= 1, a noise-corrected shrink of 100 %).
    # It cannot either when it beats the simpler by no more than the tie margin (in units of noise and
    # model-form budget together: what the model's known error could produce), or when its law is
    # implausible (a parameter at its bound, a kinetic friction a small fraction of the static) while the
    # simpler explains the data.
    simpler = next((r for r in results if r["effect"] == NESTED.get(best["effect"])), None)
    if simpler is not None and _explains(simpler, gap_before, zmax_before, opt) and (
            simpler["gap_after_heldout"] <= 1.0 or best["plausibility"]
            or simpler["gap_after_heldout"] - best["gap_after_heldout"] <= opt["tie_abs"]):
        best = simpler
        if best not in pool:
            pool.append(best)
    # nested pairs (mu in Stribeck, series spring in the Kelvin bushing) are one explanation, not a tie
    ties = [r["effect"] for r in pool if r is not best and NESTED.get(best["effect"]) != r["effect"]
            and NESTED.get(r["effect"]) != best["effect"]]

    if within_floor(gap_before, zmax_before, opt):
        verdict = "none"
    elif _explains(best, gap_before, zmax_before, opt):
        verdict = best["effect"]
    else:
        verdict = "unexplained"

    separating = None
    if verdict not in ("none", "unexplained") and ties:
        other = next(r for r in results if r["effect"] == ties[0])
        separating = separating_test(pb, best, other)

    localization = localize(pb, best if verdict not in ("none",) else None)
    ranking = [{k: v for k, v in r.items() if not k.startswith("_")} for r in results]
    # put the chosen effect first if parsimony moved it
    ranking.sort(key=lambda r: (r["effect"] != best["effect"], r["gap_after_heldout"]))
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
        "plausibility": best["plausibility"] if verdict not in ("none", "unexplained") else [],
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
    report["_problem"] = pb
    report["_best"] = best
    return report


# ------------------------------------------------------------------------------------------
def _loop_zones(xl):
    """Phase-bin labels of a folded loop: 'reversal' within 15 % of the stroke's ends, else load/unload."""
    x0 = 0.5 * np.ptp(xl)
    mid = 0.5 * (xl.max() + xl.min())
    dx = np.roll(xl, -1) - np.roll(xl, 1)
    zones = np.where(dx > 0, "load", "unload").astype(object)
    zones[np.abs(xl - mid) > 0.7 * x0] = "reversal"
    return zones


def _aligned_loop(rec, freq):
    ph, xl, fl, _ = fold_loop(rec.time, rec.displacement, rec.force, freq)
    c1 = np.fft.rfft(xl)[1]
    shift = int(round((np.angle(c1) + np.pi / 2) / (2 * np.pi) * xl.size))  # x ~ -cos -> sin origin
    return np.roll(xl, shift), np.roll(fl, shift)


def localize(pb: Problem, best) -> dict:
    """Where the gap lies: per test, per feature, per regime, per loop phase (before / after best)."""
    eff = best["effect"] if best else None
    per_test, per_feature, per_feature_after = {}, {}, {}
    for i, c in enumerate(pb.cases):
        zb = pb.z(i, pb.base_feats[i])
        za = best["_z_after"][i] if best else None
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
            xm, fm = _aligned_loop(c.test, f)
            xp, fp = _aligned_loop(c.base, f)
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
    from .features import _branches

    sm, sb = _branches(meas.displacement), _branches(base.displacement)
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


def separating_test(pb: Problem, a: dict, b: dict) -> dict:
    """The test (from a standard menu) whose features differ most between two fitted candidates,
    in noise units (relative feature noise of the campaign's tests of that kind)."""
    from .synth import TONNE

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
            f = _feats(cond["kind"], rec, cond)
            feats.append(f)
        f0 = dict(feats[0], _P=cond["preload"])
        scale = _scales(cond["kind"], f0)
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


def _conditions(campaign) -> list[dict]:
    conds = []
    for t in campaign.tests:
        c = t.conditions()
        if t.kind == "static" and c.get("preload") is None:
            c["preload"] = campaign.spring.preload
        conds.append(c)
    return conds


def campaign_jobs(campaign) -> list[tuple]:
    """(conditions, friction law) of every FE record a diagnosis of ``campaign`` reads: each test at the
    nominal law and at the anchor laws."""
    conds = _conditions(campaign)
    return [(c, law) for law in [None] + anchor_laws(campaign.spring.friction) for c in conds]


def run_diagnosis(campaign, model: str = "auto", element_size=None, cache_dir=None, n_folds=None, progress=None,
                  rig=None, options=None, workers=None, budget="auto") -> dict:
    """Build the rig (FE cached / surrogate), fit the surrogate to it, diagnose; the report dict.

    With the FE, the records the diagnosis needs (every test at the nominal law and at the anchor
    laws) are first computed on ``workers`` local processes (default: all cores) where not cached."""
    from .model import fitted_surrogate, make_rig

    if rig is None:
        rig = make_rig(campaign.spring, model, element_size, cache_dir)
    conds = _conditions(campaign)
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
