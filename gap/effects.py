"""The library of candidate unmodelled effects, each a physical augmentation of the rig model.

Two ways an effect acts (both used identically by ``make-campaign`` and ``diagnose``):

* **Record transforms** (exact on any static/cyclic record, FE or surrogate):
  ``series_compliance`` — a spring k in series (eye bushings, shackles, rig frame); its deflection
  F/k adds to the displacement channel. Convention: the spring's own stroke follows the
  command, the displacement sensor reads spring plus compliance. (On a rig whose loop is
  closed on that sensor the spring would see a slightly smaller stroke; for features taken
  at the measured stroke this is second order.)
  ``bushing_viscoelastic`` — a Kelvin element (k, c) in series: x_b solves k x_b + c x_b' = F(t).
  ``viscous_damping`` — F += c x'.  ``added_mass`` — F += m x'' (fixture between load cell and
  spring).  ``signal_delay`` — force channel lags: F_meas(t) = F(t - tau).  ``force_gain`` —
  F_meas = g F (load-cell calibration).
* **Model effects** that need the model re-run: ``friction_coefficient`` (mu off nominal: the
  FE with ``spec.with_friction(mu)``, the surrogate's mu) and ``stribeck_friction``
  (``mu(v) = mu_k + (mu_s - mu_k) exp(-|v|/v_s)``: FE ``SolverSettings(mu_static, mu_kinetic,
  v_stribeck)``, the surrogate's Stribeck law on the clamp velocity).

Impact records (clamp acceleration) change with the dynamic effects. Friction effects and
``added_mass`` are exact (the model re-run with the friction law / with the fixture mass on the
clamp); damping and series elements cannot be transformed exactly and are corrected by the
surrogate: a = a_model + (a_surrogate,effect - a_surrogate,nominal). (The diagnoser predicts
every impact effect by that surrogate increment.) ``signal_delay`` and ``force_gain``
concern the actuator's load cell only and leave impact records unchanged.

``displacement_drift`` (a slow drift of the displacement sensor, x += rate t) is an effect
*outside* the library: ``make-campaign`` can add it, the diagnoser never proposes it.

**Several effects at once** are named by their names joined by ``+`` in the order of the rig's signal
chain, :data:`ORDER` (``friction_coefficient+force_gain``): the spring's friction law (the model re-run),
then what acts between the spring and the load cell (parallel damper, fixture mass), the series element
(its deflection adds to the displacement channel), then the force channel (delay, gain). At most
:data:`MAX_COMBINED`, no two of one exclusive group (:data:`EXCLUSIVE`: one friction law, one series
element). :func:`effect_def` gives a combination's parameters, named ``effect.parameter``; ``make-campaign``
and the diagnoser apply a combination in that order (:func:`split_params`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["Param", "EffectDef", "EFFECTS", "LIBRARY", "OUTSIDE", "transform_record", "surrogate_with",
           "nominal_params", "validate_params", "IMPACT_NEUTRAL", "effects_help", "ORDER", "EXCLUSIVE", "MAX_COMBINED",
           "SPRING_LEVEL", "components", "combined_name", "compatible", "effect_def", "split_params", "join_params"]


@dataclass(frozen=True)
class Param:
    """A fitted parameter: name, unit, bounds, log-scaled search, and its no-effect value."""

    name: str
    unit: str
    lo: float
    hi: float
    log: bool
    neutral: float | None  # value meaning "no effect" (None: the spring's nominal mu)


@dataclass(frozen=True)
class EffectDef:
    name: str
    params: tuple[Param, ...]
    kind: str  # "transform" | "model"
    doc: str


_MU = Param("mu", "-", 0.02, 1.0, False, None)
EFFECTS = {
    "friction_coefficient": EffectDef("friction_coefficient", (_MU,), "model",
                                      "inter-leaf Coulomb coefficient mu off its nominal value"),
    "stribeck_friction": EffectDef("stribeck_friction", (Param("mu_static", "-", 0.02, 1.0, False, None),
                                                         Param("mu_kinetic", "-", 0.02, 1.0, False, None),
                                                         Param("v_stribeck", "m/s", 1e-3, 1.0, True, 1.0)),
                                   "model", "velocity-dependent friction mu(v) = mu_k + (mu_s-mu_k) exp(-|v|/v_s)"),
    "series_compliance": EffectDef("series_compliance", (Param("stiffness", "N/m", 3e6, 1e10, True, np.inf),),
                                   "transform", "spring in series (eye bushings, shackles, rig)"),
    "bushing_viscoelastic": EffectDef("bushing_viscoelastic", (Param("stiffness", "N/m", 3e6, 1e10, True, np.inf),
                                                               Param("damping", "N s/m", 1e3, 1e8, True, 0.0)),
                                      "transform", "Kelvin element (spring || dashpot) in series"),
    "viscous_damping": EffectDef("viscous_damping", (Param("damping", "N s/m", 1.0, 1e6, True, 0.0),),
                                 "transform", "parallel viscous damper (hydraulics, air)"),
    "signal_delay": EffectDef("signal_delay", (Param("delay", "s", -0.01, 0.01, False, 0.0),),
                              "transform", "force channel lags the displacement channel by tau"),
    "added_mass": EffectDef("added_mass", (Param("mass", "kg", 0.01, 1000.0, True, 0.0),),
                            "transform", "fixture mass between load cell and spring"),
    "force_gain": EffectDef("force_gain", (Param("gain", "-", 0.5, 1.5, False, 1.0),),
                            "transform", "load-cell calibration factor"),
}
LIBRARY = tuple(EFFECTS)
OUTSIDE = {"displacement_drift": EffectDef("displacement_drift", (Param("rate", "m/s", -1e-3, 1e-3, False, 0.0),),
                                           "transform", "slow drift of the displacement sensor (not in the library)")}
# Effects that leave impact (clamp acceleration) records unchanged.
IMPACT_NEUTRAL = ("signal_delay", "force_gain", "displacement_drift")


def effects_help(for_make: bool = False, width: int = 100) -> str:
    """The effect library as help text: per effect its description and each parameter's name, unit, range
    and no-effect value. ``for_make``: as ``make-campaign --param`` takes them (with the effects outside the
    library), else as ``diagnose`` fits them."""
    import textwrap

    defs = list(EFFECTS.values()) + (list(OUTSIDE.values()) if for_make else [])
    if for_make:
        head = ("effects and their parameters (--param NAME=VALUE [unit] allowed range, no-effect value; "
                "give every parameter of the effect):")
    else:
        head = "candidate effects and the parameters diagnose fits (NAME [unit] search range, no-effect value):"
    lines = [head]
    for d in defs:
        lines.append(f"  {d.name}: {d.doc}")
        for p in d.params:
            neutral = ("the spring's own mu" if p.neutral is None else
                       "inf (rigid)" if p.neutral == np.inf else f"{p.neutral:g}")
            unit = p.unit if p.unit != "-" else "-, dimensionless"
            name = f"--param {p.name}=VALUE" if for_make else p.name
            text = f"{name} [{unit}] {p.lo:g}..{p.hi:g}, no effect: {neutral}"
            lines += textwrap.wrap(text, width, initial_indent="      ", subsequent_indent="        ")
    return "\n".join(lines)


def _defn(name):
    if name in EFFECTS:
        return EFFECTS[name]
    if name in OUTSIDE:
        return OUTSIDE[name]
    raise ValueError(f"unknown effect {name!r}; known: {', '.join(LIBRARY + tuple(OUTSIDE))}")


def nominal_params(name: str, mu_nominal: float) -> dict:
    """The parameters meaning "no effect" (the fit's natural start); ``name`` may be a combination."""
    return {p.name: (mu_nominal if p.neutral is None else p.neutral) for p in effect_def(name).params}


def validate_params(name: str, params: dict) -> dict:
    """Check names and bounds (of an effect or a combination); returns floats. Raises ValueError naming the
    parameter and range."""
    d = effect_def(name)
    known = {p.name: p for p in d.params}
    for k in params:
        if k not in known:
            raise ValueError(f"effect {name}: unknown parameter {k!r}; expected {', '.join(known)}")
    out = {}
    for k, p in known.items():
        if k not in params:
            raise ValueError(f"effect {name}: parameter {k!r} missing ({p.unit}, {p.lo:g}..{p.hi:g})")
        v = float(params[k])
        if not (p.lo <= v <= p.hi):
            raise ValueError(f"effect {name}: {k} = {v!r} outside {p.lo:g}..{p.hi:g} {p.unit}")
        out[k] = v
    return out


def transform_record(rec, name: str, params: dict):
    """Apply a transform effect to a static/cyclic record (``Record`` or ``RigTest``); returns a Record."""
    from .surrogate import Record, kelvin_deflection

    t, x, f = rec.time, np.asarray(rec.displacement, float), np.asarray(rec.force, float)
    if name in ("friction_coefficient", "stribeck_friction", None, "none"):
        return Record(rec.kind, t, displacement=x, force=f)
    if name == "series_compliance":
        x = x + f / params["stiffness"]
    elif name == "bushing_viscoelastic":
        x = x + kelvin_deflection(f, t, params["stiffness"], params["damping"])
    elif name == "viscous_damping":
        f = f + params["damping"] * np.gradient(x, t)
    elif name == "added_mass":
        f = f + params["mass"] * np.gradient(np.gradient(x, t), t)
    elif name == "signal_delay":
        f = np.interp(t - params["delay"], t, f)
    elif name == "force_gain":
        f = f * params["gain"]
    elif name == "displacement_drift":
        x = x + params["rate"] * (t - t[0])
    else:
        raise ValueError(f"unknown effect {name!r}")
    return Record(rec.kind, t, displacement=x, force=f)


def surrogate_with(s, name: str | None, params: dict):
    """The surrogate carrying an effect's physics (friction law, mass, damping, series element)."""
    if name in (None, "none") or name in IMPACT_NEUTRAL:
        return s
    if name == "friction_coefficient":
        return s.with_friction(params["mu"])
    if name == "stribeck_friction":
        return replace(s, mu_static=params["mu_static"], mu_kinetic=params["mu_kinetic"],
                       v_stribeck=params["v_stribeck"])
    if name == "series_compliance":
        return replace(s, series_stiffness=params["stiffness"] if np.isfinite(params["stiffness"]) else 0.0,
                       series_damping=0.0)
    if name == "bushing_viscoelastic":
        return replace(s, series_stiffness=params["stiffness"] if np.isfinite(params["stiffness"]) else 0.0,
                       series_damping=params["damping"])
    if name == "viscous_damping":
        return replace(s, damping=s.damping + params["damping"])
    if name == "added_mass":
        return replace(s, mass=s.mass + params["mass"])
    raise ValueError(f"unknown effect {name!r}")


# ---- several effects at once ---------------------------------------------------------------------
ORDER = ("friction_coefficient", "stribeck_friction", "viscous_damping", "added_mass", "series_compliance",
         "bushing_viscoelastic", "signal_delay", "force_gain", "displacement_drift")
EXCLUSIVE = (frozenset({"friction_coefficient", "stribeck_friction"}),
             frozenset({"series_compliance", "bushing_viscoelastic"}))
MAX_COMBINED = 3
SPRING_LEVEL = ("friction_coefficient", "stribeck_friction")  # properties of the spring itself; the rest: rig


def components(name: str) -> tuple[str, ...]:
    """The effects of a (combined) effect name, in :data:`ORDER`."""
    return tuple(name.split("+"))


def combined_name(effects) -> str:
    """The name of several effects together: their names in :data:`ORDER`, joined by ``+``."""
    names = sorted(set(effects), key=ORDER.index)
    for n in names:
        _defn(n)
    return "+".join(names)


def compatible(effects) -> bool:
    """Whether these effects can act together: distinct, at most :data:`MAX_COMBINED`, one of each exclusive group."""
    s = set(effects)
    return len(s) == len(tuple(effects)) and 1 <= len(s) <= MAX_COMBINED and all(len(s & g) <= 1 for g in EXCLUSIVE)


def effect_def(name: str) -> EffectDef:
    """The definition of an effect or of a combination (kind ``"combined"``; parameters ``effect.parameter``)."""
    if "+" not in name:
        return _defn(name)
    parts = components(name)
    if not compatible(parts) or combined_name(parts) != name:
        raise ValueError(f"effect combination {name!r}: give up to {MAX_COMBINED} distinct effects joined by '+' in "
                         f"the order {'+'.join(ORDER)}, at most one friction law and one series element")
    return EffectDef(name, tuple(replace(p, name=f"{e}.{p.name}") for e in parts for p in _defn(e).params),
                     "combined", "; ".join(_defn(e).doc for e in parts))


def split_params(name: str, params: dict) -> list[tuple[str, dict]]:
    """(effect, its parameters) of each component of a (combined) effect, in :data:`ORDER`."""
    if "+" not in name:
        return [(name, dict(params))]
    return [(e, {p.name: params[f"{e}.{p.name}"] for p in _defn(e).params}) for e in components(name)]


def join_params(items) -> tuple[str, dict]:
    """(combined name, flat parameters ``effect.parameter``) of ``[(effect, parameters), ...]``; one item: as it is."""
    items = sorted(items, key=lambda it: ORDER.index(it[0]))
    if len(items) == 1:
        return items[0][0], dict(items[0][1])
    return combined_name([e for e, _ in items]), {f"{e}.{k}": v for e, p in items for k, v in p.items()}
