"""The campaign prepared for the diagnosis: measured and predicted features, their noise, z-scores.

:class:`Problem` repeats every test of a campaign on the virtual rig (the FE, cached; or the surrogate) at
its manifest conditions and holds, per test, the measured features, the model's, the surrogate's nominal
ones and each feature's standard deviation:

* **Noise.** Each channel's white-noise level is estimated from the data (robust second differences,
  :func:`~leafspring.gap.features.noise_sigma`); the features' standard deviations follow by Monte Carlo
  (the predicted record plus that noise, ``N_MC`` times), plus a modelling floor ``FLOOR`` x the feature's
  scale, in quadrature with the model-form budget (:mod:`leafspring.gap.budget`) if one is stored.
* **Predictions with an effect** (:meth:`Problem.predict`): transform effects act exactly on the predicted
  (FE) record; friction effects and the impact response are *surrogate-corrected*: features = model
  features + (surrogate with effect - surrogate nominal), so the surrogate's own error cancels to first
  order. With the FE as the model, friction predictions are bridged from FE anchors at other friction laws
  (``MU_ANCHORS``, ``STRIBECK_ANCHORS``), and the bridge's erratic part adds to a candidate's sigma.
* **z-scores** (:meth:`Problem.z`): (measured - predicted) / sigma per feature; 1 means "as far apart as the
  noise makes them".
* **Folds**: every test is assigned to one of K folds for the held-out scoring.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .budget import load_budget, relative_for
from .effects import IMPACT_NEUTRAL, SPRING_LEVEL, split_params, surrogate_with, transform_record
from .features import FEATURES, feature_scales, noise_sigma, record_features
from .surrogate import Record

__all__ = ["Problem", "TestCase", "anchor_laws", "MU_ANCHORS", "STRIBECK_ANCHORS", "N_MC", "FLOOR"]

N_MC = 20  # Monte-Carlo replicates for the feature noise: +-16 % on sigma, enough for z-scores
FLOOR = 0.002  # modelling floor on each feature, x its scale: surrogate-delta and sampling effects
# Features whose identification is coarser than FLOOR x scale: the floor is this absolute value
# (damping ratio of a friction-damped decay: amplitude-dependent, +-0.002 critical) or this
# relative one (accelerance: the peak of a 1 ms pulse response depends on local contact detail the
# 1-D surrogate does not model, +-5 %).
# The static unload (stick) stiffness is a staircase in mu: it is set by which contact points stick at
# the reversal (FE, reference spring, benchmarks/friction_staircase.py, steps of 0.005 in mu from 0.27 to
# 0.33: median 1.0 %, +4.0 % from 0.300 to 0.305 and +3.8 % from 0.280 to 0.285, -0.6 % and -2.0 % at two
# steps; the secant moves +0.06 % per step throughout), so a model at any other friction than the rig's
# predicts it no better than +-2 %.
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


@dataclass
class TestCase:
    """One test of the campaign as the diagnosis sees it: its conditions, the model's record, features."""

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


class Problem:
    """The campaign prepared for fitting: measured/predicted features, noise, surrogate baselines."""

    def __init__(self, campaign, rig, surrogate, n_folds=None, budget="auto"):
        self.campaign, self.rig, self.surrogate = campaign, rig, surrogate
        self.mu_nom = campaign.spring.friction
        # the model-form budget (gap.budget): the FE's known error per feature, in quadrature with the noise
        self.budget = load_budget(rig) if budget == "auto" else budget
        self.cases: list[TestCase] = []
        self.noise = {}
        for t, cond in zip(campaign.tests, campaign.conditions()):
            base = rig.record(cond)
            meas = record_features(t.kind, t, cond)
            if t.kind == "impact":
                sig = {"acceleration": noise_sigma(t.acceleration)}
                if t.hammer_force is not None:
                    sig["hammer_force"] = noise_sigma(t.hammer_force)
            else:
                sig = {"displacement": noise_sigma(t.displacement), "force": noise_sigma(t.force)}
            self.noise[t.name] = sig
            pred = record_features(t.kind, base, cond)
            pred["_P"] = cond.get("preload")
            scale = feature_scales(t.kind, pred)
            sigma_noise, bias = self._mc_sigma(t, base, cond, sig, scale, pred)
            rel = relative_for(self.budget, t.kind, cond)
            sigma = {k: float(np.hypot(v, rel.get(k, 0.0) * scale[k])) if np.isfinite(scale[k]) else v
                     for k, v in sigma_noise.items()}
            case = TestCase(t, cond, base, meas, sigma, scale, sigma_noise=sigma_noise, bias=bias)
            case.s0 = record_features(t.kind, surrogate.run(cond), cond)
            self.cases.append(case)
        self.base_feats = [self._base_pred(c) for c in self.cases]
        s0 = [c.s0 for c in self.cases]
        # Anchors of each friction candidate: (coordinates, model features per test, surrogate features
        # per test). The nominal model is the first anchor of both; with the FE as the model the
        # campaign's tests are also run at MU_ANCHORS (both candidates) and STRIBECK_ANCHORS (Stribeck).
        nominal = (_friction_coords({"mu": self.mu_nom}, self.mu_nom), self.base_feats, s0)
        self.anchor_sets = {"friction_coefficient": [nominal], "stribeck_friction": [nominal]}
        self.anchor_law_sets = {"friction_coefficient": [None], "stribeck_friction": [None]}  # None: the spring's
        self._records = {}  # (friction law, test) -> (model record, surrogate record), for combined effects
        if getattr(rig, "name", "") == "fe":
            for law in anchor_laws(self.mu_nom):
                eff = "friction_coefficient" if "mu" in law else "stribeck_friction"
                if eff == "friction_coefficient":
                    self.anchor_law_sets[eff].append(law)
                self.anchor_law_sets["stribeck_friction"].append(law)
                sm = surrogate_with(surrogate, eff, law)
                anchor = (_friction_coords(law, self.mu_nom),
                          [record_features(c.test.kind, rig.record(c.cond, friction=law), c.cond) for c in self.cases],
                          [record_features(c.test.kind, sm.run(c.cond), c.cond) for c in self.cases])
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

    def prediction_sigma(self, i, effect, params) -> dict:
        """Standard deviation of a friction candidate's own prediction of test i: the erratic part at
        the law (the anchors' variance, blended) and at the anchors it is bridged from,
        sqrt(sum w s_j^2 + sum w^2 s_j^2) (see :meth:`_bridge_errors`); zero at an anchor itself."""
        if effect and "+" in effect:  # a combination: the uncertainty of its friction law's bridge, if any
            fr = [(e, p) for e, p in split_params(effect, params) if e in SPRING_LEVEL]
            return self.prediction_sigma(i, *fr[0]) if fr else {}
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
            fe = record_features(t.kind, rec, cond)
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
        return record_features(c.test.kind, c.base, c.cond)

    def predict(self, i, effect, params) -> dict:
        """Predicted features of test i with an effect (None: the model as it is)."""
        c = self.cases[i]
        base, s0 = self.base_feats[i], c.s0
        if effect is None:
            return base
        if "+" in effect:
            return self._predict_combined(i, effect, params)
        kind = c.test.kind
        if effect in ("friction_coefficient", "stribeck_friction"):
            if kind == "impact" and effect in IMPACT_NEUTRAL:
                return base
            s1 = record_features(kind, surrogate_with(self.surrogate, effect, params).run(c.cond), c.cond)
            return self._bridged(self.anchor_sets[effect], i, self._weights(effect, params), s1)
        if kind == "impact":
            if effect in IMPACT_NEUTRAL:
                return base
            f1 = record_features(kind, surrogate_with(self.surrogate, effect, params).run(c.cond), c.cond)
            out = self._bridge(kind, base, s0, f1)
            if effect == "added_mass":  # the blow accelerates the clamp's local mass: 1/a -> 1/a + m
                out["accelerance"] = 1.0 / (1.0 / base["accelerance"] + params["mass"])
            return out
        if kind == "static" and effect in ("viscous_damping", "added_mass", "signal_delay"):
            return base  # quasi-static: rate effects vanish
        return record_features(kind, transform_record(c.base, effect, params), c.cond)

    def _anchor_records(self, i, eff, m):
        """(model record, surrogate record) of test i at anchor m of friction family ``eff`` (kept in memory)."""
        law = self.anchor_law_sets[eff][m]
        key = (None if law is None else tuple(sorted(law.items())), i)
        if key not in self._records:
            c = self.cases[i]
            if law is None:
                self._records[key] = (c.base, self.surrogate.run(c.cond))
            else:
                le = "friction_coefficient" if "mu" in law else "stribeck_friction"
                self._records[key] = (self.rig.record(c.cond, friction=law),
                                      surrogate_with(self.surrogate, le, law).run(c.cond))
        return self._records[key]

    def _predict_combined(self, i, effect, params) -> dict:
        """Features of test i with several effects at once (``a+b``, :func:`~leafspring.gap.effects.split_params`).

        Static and cyclic tests: the transform effects act exactly, in the order of the signal chain, on the
        model record at each friction anchor the law is bridged from and on the surrogate records at the
        anchor and at the law; the prediction is the blend of anchor (transformed) + surrogate increment
        (transformed at the law - transformed at the anchor). With the nominal law alone (no friction
        effect, or the surrogate as the model) that is the transformed model record itself. Impacts: the
        bridge with the surrogate carrying every effect that acts on the clamp (the fixture mass's
        accelerance 1/a -> 1/a + m, as for the mass alone)."""
        c = self.cases[i]
        kind = c.test.kind
        items = split_params(effect, params)
        fr = [(e, p) for e, p in items if e in SPRING_LEVEL]
        rest = [(e, p) for e, p in items if e not in SPRING_LEVEL]
        fam = fr[0][0] if fr else "friction_coefficient"
        weights = self._weights(*fr[0]) if fr else {0: 1.0}
        s_law = surrogate_with(self.surrogate, *fr[0]) if fr else self.surrogate
        if kind == "impact":
            dyn = [(e, p) for e, p in rest if e not in IMPACT_NEUTRAL]
            s1 = s_law
            for e, p in dyn:
                if e != "added_mass":
                    s1 = surrogate_with(s1, e, p)
            mass = sum(p["mass"] for e, p in dyn if e == "added_mass")
            if mass:  # the mass's frequency shift by the surrogate, its accelerance exactly (as alone)
                no_mass = self._bridged(self.anchor_sets[fam], i, weights,
                                        record_features(kind, s1.run(c.cond), c.cond))
                s1 = surrogate_with(s1, "added_mass", {"mass": mass})
            out = self._bridged(self.anchor_sets[fam], i, weights, record_features(kind, s1.run(c.cond), c.cond))
            if mass:
                out["accelerance"] = 1.0 / (1.0 / no_mass["accelerance"] + mass)
            return out
        tr = [(e, p) for e, p in rest
              if not (kind == "static" and e in ("viscous_damping", "added_mass", "signal_delay"))]

        def feats(rec):
            for e, p in tr:
                rec = transform_record(rec, e, p)
            return record_features(kind, rec, c.cond)

        s1 = feats(s_law.run(c.cond)) if fr else None
        out = dict.fromkeys(FEATURES[kind], 0.0)
        for m, w in weights.items():
            model_rec, sur_rec = self._anchor_records(i, fam, m)
            p = feats(model_rec)
            if fr:
                p = self._bridge(kind, p, feats(sur_rec), s1)
            for k in out:
                out[k] += w * p[k]
        return out

    def z(self, i, pred, effect=None, params=None, noise_only=False) -> np.ndarray:
        """z-scores of test i's features against a prediction (of ``effect`` with ``params``, whose
        own prediction uncertainty, if any, adds to the noise in quadrature). ``noise_only``: in units
        of the noise alone (without the model-form budget): the gap "beyond noise"."""
        c = self.cases[i]
        ps = self.prediction_sigma(i, effect, params) if effect else {}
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

    def fit(self, effect, idx, start=None, seeds=None):
        """Fit an effect's parameters on tests ``idx`` (a combination: from ``seeds``); returns (params,
        sum z^2) (:func:`leafspring.gap.fit.fit_effect`)."""
        from .fit import fit_effect

        return fit_effect(self, effect, idx, start, seeds=seeds)
