"""Fitting a candidate effect's parameters to a campaign, and how well the tests pin them down.

Parameters live in the unit cube of their (log-)bounded search ranges (:func:`unit_to_params`,
:func:`params_to_unit`). :func:`fit_effect` minimises the sum of squared z-scores of a set of tests
(``Problem.residuals``): a coarse grid, then bounded least squares from the best grid points, or, warm
started (a training fold from the all-tests fit), least squares from the start with the no-effect point as
a guard. :func:`parameter_uncertainty` linearises the fit: the noise's standard deviation of each
parameter and the largest shift the model-form budget can cause.
"""
from __future__ import annotations

import logging

import numpy as np

from .effects import effect_def, nominal_params
from .features import FEATURES

log = logging.getLogger(__name__)

__all__ = ["fit_effect", "parameter_uncertainty", "unit_to_params", "params_to_unit", "N_STARTS"]

N_STARTS = 3  # least-squares refinements (from the best grid points) for multi-parameter effects
N_SEED_STARTS = 2  # least-squares refinements of a combination, from its best seeds (its parts' fits)


def unit_to_params(effect, u) -> dict:
    """An effect's parameters at the point ``u`` of the unit cube of their search ranges (clipped into it)."""
    out = {}
    for p, ui in zip(effect_def(effect).params, u):
        ui = float(np.clip(ui, 0.0, 1.0))
        out[p.name] = p.lo * (p.hi / p.lo) ** ui if p.log else p.lo + ui * (p.hi - p.lo)
    return out


def params_to_unit(effect, params) -> np.ndarray:
    """The point of the unit cube of an effect's search ranges at ``params`` (clipped into it; an infinite
    value at the upper end)."""
    u = []
    for p in effect_def(effect).params:
        v = params[p.name]
        if not np.isfinite(v):
            u.append(1.0)
        elif p.log:
            u.append(float(np.clip(np.log(max(v, 1e-300) / p.lo) / np.log(p.hi / p.lo), 0, 1)))
        else:
            u.append(float(np.clip((v - p.lo) / (p.hi - p.lo), 0, 1)))
    return np.array(u)


def fit_effect(pb, effect, idx, start=None, seeds=None):
    """Fit an effect's parameters on tests ``idx`` of the problem ``pb``; returns (params, sum z^2).

    Without ``start``: a coarse grid in the unit cube of the (log-)bounded parameters (or, given
    ``seeds``, those parameter sets: a combination of effects starts from its parts' fits), then
    bounded least squares from the best grid points. With ``start`` (parameters, e.g. the
    all-tests fit warm-starting a training fold): least squares from there, plus the
    no-effect point as a guard.
    """
    from scipy.optimize import least_squares

    d = len(effect_def(effect).params)
    if start is None and seeds is not None:
        return _fit_from_seeds(pb, effect, idx, seeds)
    if start is not None:
        starts = np.vstack([params_to_unit(effect, start)[None],
                            params_to_unit(effect, nominal_params(effect, pb.mu_nom))[None]])
        costs = [float(r @ r) for r in (pb.residuals(idx, effect, unit_to_params(effect, u))
                                        for u in starts)]
        order = np.argsort(costs)
        u, cost = starts[order[0]], costs[order[0]]

        def res0(uu):
            return pb.residuals(idx, effect, unit_to_params(effect, uu))

        try:
            sol = least_squares(res0, starts[0], bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=20 * d,
                                x_scale=0.1)
            if 2 * sol.cost < cost:
                u, cost = sol.x, float(2 * sol.cost)
        except (ValueError, FloatingPointError) as exc:
            log.warning("refining %s failed (%s)", effect, exc)
        return unit_to_params(effect, u), cost
    per_axis = {1: 13, 2: 6, 3: 4}[d]
    axes = [np.linspace(0, 1, per_axis)] * d
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, d)
    starts = np.vstack([grid, params_to_unit(effect, nominal_params(effect, pb.mu_nom))[None]])
    costs = []
    for u in starts:
        r = pb.residuals(idx, effect, unit_to_params(effect, u))
        costs.append(float(r @ r))
    order = np.argsort(costs)
    u, cost = starts[order[0]], costs[order[0]]

    def res(uu):
        return pb.residuals(idx, effect, unit_to_params(effect, uu))

    for j in order[: (1 if d == 1 else N_STARTS)]:  # refine from the best grid points
        try:
            sol = least_squares(res, starts[j], bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=30 * d,
                                x_scale=0.1)
        except (ValueError, FloatingPointError) as exc:  # a failed refinement keeps the grid optimum
            log.warning("refining %s failed (%s); keeping the grid optimum", effect, exc)
            continue
        if 2 * sol.cost < cost:
            u, cost = sol.x, float(2 * sol.cost)
    return unit_to_params(effect, u), cost


def _fit_from_seeds(pb, effect, idx, seeds):
    """Bounded least squares from the best ``N_STARTS`` of ``seeds`` and the no-effect point."""
    from scipy.optimize import least_squares

    d = len(effect_def(effect).params)
    starts = np.vstack([params_to_unit(effect, s)[None] for s in seeds]
                       + [params_to_unit(effect, nominal_params(effect, pb.mu_nom))[None]])
    costs = [float(r @ r) for r in (pb.residuals(idx, effect, unit_to_params(effect, u)) for u in starts)]
    order = np.argsort(costs)
    u, cost = starts[order[0]], costs[order[0]]

    def res(uu):
        return pb.residuals(idx, effect, unit_to_params(effect, uu))

    for j in order[:N_SEED_STARTS]:
        try:
            sol = least_squares(res, starts[j], bounds=(0.0, 1.0), diff_step=1e-3, max_nfev=20 * d, x_scale=0.1)
        except (ValueError, FloatingPointError) as exc:
            log.warning("refining %s failed (%s); keeping the best start", effect, exc)
            continue
        if 2 * sol.cost < cost:
            u, cost = sol.x, float(2 * sol.cost)
    return unit_to_params(effect, u), cost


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
      its sign unknown per test and feature: ``sum_i |G_ji| b_i / sigma_i`` (b_i the budget's sigma). The
      budget is a systematic error (e.g. the FE's loop energy a fraction of a percent low at every
      amplitude), not noise: it does not average out over tests, and a fit absorbs it into any
      parameter whose signature looks alike at the tested conditions (a signal delay or a Kelvin
      damping, at loops of one frequency, and that loop-energy error); this bound is what it can do.

    The ``interval`` is the value +- (2 noise_sd + model_form_bound) (multiplicatively for a
    log-scaled parameter); ``weakly_identified`` when its half-width exceeds ``PARAM_TOLERANCE`` of the
    parameter's distance from its no-effect value (its value, for a stiffness; mu: ``PARAM_TOLERANCE_MU``).
    """
    defs = effect_def(effect).params
    u0 = params_to_unit(effect, params)
    d = len(defs)
    r0 = pb.residuals(idx, effect, params)
    J = np.zeros((r0.size, d))
    for j in range(d):
        lo, hi = max(u0[j] - UNCERTAINTY_STEP, 0.0), min(u0[j] + UNCERTAINTY_STEP, 1.0)
        up, um = u0.copy(), u0.copy()
        up[j], um[j] = hi, lo
        J[:, j] = (pb.residuals(idx, effect, unit_to_params(effect, up))
                   - pb.residuals(idx, effect, unit_to_params(effect, um))) / max(hi - lo, 1e-12)
    # per residual: the share of its sigma that is noise, and the budget's sigma in its units
    noise_frac, budget_frac = [], []
    for i in idx:
        c = pb.cases[i]
        ps = pb.prediction_sigma(i, effect, params)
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
        if p.name.rsplit(".", 1)[-1] in ("mu", "mu_static", "mu_kinetic"):
            weak = half_abs > PARAM_TOLERANCE_MU
        elif p.neutral is not None and np.isfinite(p.neutral):
            weak = (half_abs > PARAM_TOLERANCE * abs(v - p.neutral)) if rel_half is None else \
                (rel_half > PARAM_TOLERANCE if p.neutral == 0.0 else half_abs > PARAM_TOLERANCE * abs(v - p.neutral))
        else:
            weak = (rel_half if rel_half is not None else half_abs / max(abs(v), 1e-300)) > PARAM_TOLERANCE
        out[p.name] = {"value": float(v), "noise_sd": float(sd), "model_form_bound": float(mf),
                       "interval": [float(interval[0]), float(interval[1])], "weakly_identified": bool(weak)}
    return out

