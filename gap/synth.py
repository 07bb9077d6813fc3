"""Synthetic campaigns (``make-campaign``) and virtual-rig campaigns (``simulate-campaign``).

``make_campaign`` runs the virtual rig for a standard test programme (a static test, a cyclic
grid, impacts at several preloads), adds one effect or several (``a+b``; see :mod:`leafspring.gap.effects`
for how each is applied to an FE record) and white Gaussian sensor noise, and writes the campaign.
The label (effect, parameters, noise, seed) goes to a separate JSON file *outside* the
campaign folder (default ``<out>.label.json``); the campaign reader never opens it anyway.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from leafspring.constants import GRAVITY

from .campaign import RigTest, write_campaign
from .effects import EFFECTS, IMPACT_NEUTRAL, OUTSIDE, SPRING_LEVEL, components, split_params, surrogate_with, \
    transform_record, validate_params
from .surrogate import Record

log = logging.getLogger(__name__)

__all__ = ["campaign_grid", "make_campaign", "simulate_campaign", "friction_of", "impact_with_effect",
           "combined_record", "label_path_for", "GRIDS"]

TONNE = 1000.0 * GRAVITY  # N per tonne-force (= 9806.65 exactly in float64)
GRIDS = {
    # amplitudes [m], frequencies [Hz] (source paper: 5-15 mm, 2-15 Hz), impact preloads [t] (paper: 2-5 t)
    "full": ((0.005, 0.010, 0.015), (2.0, 5.0, 10.0, 15.0), (2.0, 3.0, 4.0, 5.0)),
    "small": ((0.005, 0.015), (2.0, 10.0), (2.0, 5.0)),
}


def campaign_grid(spring, grid: str = "full") -> list[dict]:
    """Manifest conditions of the standard programme: static, cyclic A x f at the spring's preload, impacts."""
    amps, freqs, tons = GRIDS[grid]
    conds = [{"name": "static", "kind": "static", "preload": spring.preload}]
    for a in amps:
        for f in freqs:
            conds.append({"name": f"cyclic_A{a * 1e3:g}_f{f:g}", "kind": "cyclic", "preload": spring.preload,
                          "amplitude": a, "frequency": f})
    for t in tons:
        conds.append({"name": f"impact_{t:g}t", "kind": "impact", "preload": t * TONNE})
    return conds


def friction_of(effect, params):
    """The friction law an effect (or a combination) asks the model for (None: the spring's own mu)."""
    if effect and "+" in effect:
        fr = [friction_of(e, p) for e, p in split_params(effect, params) if e in SPRING_LEVEL]
        return fr[0] if fr else None
    if effect == "friction_coefficient":
        return {"mu": params["mu"]}
    if effect == "stribeck_friction":
        return {k: params[k] for k in ("mu_static", "mu_kinetic", "v_stribeck")}
    return None


def impact_with_effect(base: Record, surrogate, cond, effect, params) -> Record:
    """Impact record with a damping / series effect the model cannot carry (see :mod:`.effects`).

    The model's record is mapped by the surrogate's change of the first mode: time scaled by the
    frequency ratio r = f_effect / f_nominal, amplitude by the accelerance ratio g, and given the
    extra decay exp(-(zeta_effect - zeta_nominal) 2 pi f_effect t):
    ``a(t) = g a_model(r t) exp(-dzeta 2 pi f t)``. This keeps the model's higher modes and maps
    exactly the three impact features; it is not an FE solution of the augmented system.
    """
    if effect in (None, "none") or effect in IMPACT_NEUTRAL or effect in ("friction_coefficient", "stribeck_friction",
                                                                           "added_mass"):
        return base
    return _impact_mapped(base, surrogate.run(cond), surrogate_with(surrogate, effect, params).run(cond))


def combined_record(rig, surrogate, cond, effect, params) -> Record:
    """A test's record with several effects at once (``a+b``), as :func:`make_campaign` writes it: the model at
    the friction law (impacts: with the fixture mass on the clamp, exact), then static and cyclic records
    transformed by each rig effect in the order of the signal chain, impact records mapped by the surrogate's
    change of the first mode by the damping and series effects (:func:`impact_with_effect`), from the
    surrogate at the law and mass to the surrogate with the rest."""
    items = split_params(effect, params)
    fr = friction_of(effect, params)
    if cond["kind"] == "impact":
        mass = sum(p["mass"] for e, p in items if e == "added_mass")
        base = rig.record(cond, friction=fr, fixture_mass=mass) if mass else rig.record(cond, friction=fr)
        s0 = surrogate
        for e, p in items:
            if e in SPRING_LEVEL or e == "added_mass":
                s0 = surrogate_with(s0, e, p)
        dyn = [(e, p) for e, p in items if e not in SPRING_LEVEL and e != "added_mass" and e not in IMPACT_NEUTRAL]
        if not dyn:
            return base
        s1 = s0
        for e, p in dyn:
            s1 = surrogate_with(s1, e, p)
        return _impact_mapped(base, s0.run(cond), s1.run(cond))
    rec = rig.record(cond, friction=fr)
    for e, p in items:
        if e not in SPRING_LEVEL:
            rec = transform_record(rec, e, p)
    return rec


def _impact_mapped(base, r0, r1) -> Record:
    """``base`` mapped by the change of the first mode from surrogate record ``r0`` to ``r1`` (see
    :func:`impact_with_effect`)."""
    from .features import impact_features

    f0 = impact_features(r0.time, r0.acceleration, r0.hammer_force)
    f1 = impact_features(r1.time, r1.acceleration, r1.hammer_force)
    r = f1["natural_frequency_Hz"] / f0["natural_frequency_Hz"]
    g = f1["accelerance"] / f0["accelerance"]
    dz = np.nan_to_num(f1["damping_ratio"] - f0["damping_ratio"])
    t = base.time - base.time[0]
    a = g * np.interp(r * t, t, base.acceleration) * np.exp(-dz * 2 * np.pi * f1["natural_frequency_Hz"] * t)
    return Record("impact", base.time, acceleration=a, hammer_force=base.hammer_force)


def label_path_for(out) -> Path:
    out = Path(out).resolve()
    return out.parent / f"{out.name}.label.json"


def make_campaign(spring, out, rig, surrogate, effect: str | None = None, params: dict | None = None,
                  noise: float = 0.0, seed: int = 0, grid: str = "full", label_path=None, progress=None) -> Path:
    """Write a synthetic measured campaign; returns the label file path.

    noise : white Gaussian noise, standard deviation = ``noise`` x the channel's full scale
        (max ``|value|`` of that channel over the campaign's tests).
    """
    from leafspring.io import write_json

    params = dict(params or {})
    if effect in (None, "none"):
        effect = None
    elif effect in EFFECTS or effect in OUTSIDE or "+" in effect:
        params = validate_params(effect, params)
    else:
        raise ValueError(f"unknown effect {effect!r}")
    rng = np.random.default_rng(seed)
    recs = []
    fr = friction_of(effect, params)
    for cond in campaign_grid(spring, grid):
        if effect and "+" in effect:
            rec = combined_record(rig, surrogate, cond, effect, params)
        elif cond["kind"] == "impact" and effect == "added_mass":  # exact: the rig carries the fixture
            rec = rig.record(cond, fixture_mass=params["mass"])
        elif cond["kind"] == "impact":
            rec = impact_with_effect(rig.record(cond, friction=fr), surrogate, cond, effect, params)
        else:
            base = rig.record(cond, friction=fr)
            rec = transform_record(base, effect, params) if effect else base
        recs.append((cond, rec))
        if progress:
            progress.update(1, cond["name"])
    scale = {}
    for ch in ("displacement", "force", "acceleration", "hammer_force"):
        vals = [np.max(np.abs(getattr(r, ch))) for _, r in recs if getattr(r, ch) is not None]
        scale[ch] = max(vals) if vals else 0.0
    tests = []
    for cond, r in recs:
        noisy = {ch: getattr(r, ch) + noise * scale[ch] * rng.standard_normal(r.time.size)
                 for ch in ("displacement", "force", "acceleration", "hammer_force") if getattr(r, ch) is not None}
        tests.append(RigTest(name=cond["name"], kind=cond["kind"], time=r.time, preload=cond.get("preload"),
                             amplitude=cond.get("amplitude"), frequency=cond.get("frequency"),
                             file=f"{cond['name']}.csv", **noisy))
    write_campaign(out, spring, tests, description=f"synthetic campaign ({rig.name} model, seed {seed})")
    label = label_path or label_path_for(out)
    write_json(label, {"effect": effect or "none", "parameters": params, "noise": noise, "seed": seed,
                       "grid": grid, "model": rig.describe(),
                       "in_library": effect is None or all(e in EFFECTS for e in components(effect)),
                       "noise_sigma": {k: noise * v for k, v in scale.items()}})
    return Path(label)


def simulate_campaign(campaign, rig, out, progress=None) -> Path:
    """Repeat every test of a campaign on the virtual rig and write the predicted campaign."""
    tests = []
    for t, cond in zip(campaign.tests, campaign.conditions()):
        r = rig.record(cond)
        kw = ({"acceleration": r.acceleration, "hammer_force": r.hammer_force} if t.kind == "impact"
              else {"displacement": r.displacement, "force": r.force})
        tests.append(RigTest(name=t.name, kind=t.kind, time=r.time, preload=t.preload, amplitude=t.amplitude,
                             frequency=t.frequency, file=t.file, **kw))
        if progress:
            progress.update(1, t.name)
    return write_campaign(out, rig.spring, tests, description=f"virtual rig ({rig.name}) of {campaign.path}")
