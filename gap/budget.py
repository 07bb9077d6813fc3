"""The model-form budget: how accurate the FE is per feature, measured against an independent reference.

Noise is not the only reason a model and rig data differ: the FE itself has a known form error (a
beam model of a continuum, a penalty contact, a mesh). The budget is that error per feature, as a
fraction of the feature's scale (``gap.features.feature_scales``), from three measured parts:

* ``reference``: ``|feature_FE - feature_ref|`` where an independent reference exists (for the
  reference spring: the CalculiX 2-D plane-stress continuum of ``benchmarks/calculix/``);
* ``mesh``: the FE's own change when its element size is halved, ``|feature_FE(h/2) - feature_FE(h)|``;
* ``penalty``: the FE's change when the contact penalty (normal and stick springs) is made twice as
  stiff and half as stiff, the larger of the two magnitudes;

combined per test and feature as the root sum of squares, b = sqrt(reference^2 + mesh^2 + penalty^2).
Why a root sum of squares: the three parts are different sources (the form of a beam against a
continuum; the discretisation; the penalty regularisation of contact), none of them with a known sign
on another spring or test, and the budget enters the diagnosis as a standard deviation added in
quadrature to the noise; independent errors add in variance. The reference comparison already contains
the FE's mesh and penalty error at its default settings, so adding them again errs on the wide side:
the reference difference can be small at a measured point by a cancellation that the settings would
undo, and the sensitivities say how much of the agreement hangs on the settings (``benchmarks/
bench_gap_independent.py --budget`` measures all three). Per test kind:

    static tests: the max over the reference's static tests; cyclic tests: the larger of the two
    reference amplitudes bracketing the test's amplitude (the nearest outside their range).

It is stored beside the spring's cached FE records (``<cache>/<spring hash>/model-budget-<key>.json``,
keyed by the budget version and the solver settings like the records), and the diagnosis adds
``b_k x scale_k`` to each feature's noise sigma in quadrature: a gap "beyond noise and model accuracy".
Test kinds the reference does not cover (impacts) carry no budget, and the report says so.

A budget is also **shipped** with leafspring for the reference spring at the default solver settings
(``leafspring/data/model-budget/<spring hash>-<key>.json``, written by ``benchmarks/
bench_gap_independent.py --budget --ship``), so a first diagnosis on a fresh cache carries it without the
minutes of FE the measurement takes. The shipped file records the inputs it was measured from (spring
hash, solver settings, budget and FE-record cache versions, features, the SHA-256 of every CalculiX result
file); it is used only when the spring and the settings key match, and a test checks that its recorded
inputs are still those of the repository. Lookup order: a current budget in the cache (the user's own
measurement), then the shipped one, then a version-1 budget in the cache (stale, see below). The report
says which one it used.

Versions: 1 held the reference part alone (optionally with a mesh part); 2 holds the three parts and
their components per test. A version-1 budget found without a version-2 one is still used (it is what
the diagnoser was scored with), with a warning and ``"stale"`` in the report naming what it lacks and
how to re-measure it: never silently.
"""
from __future__ import annotations

import hashlib
import json
import logging
from importlib import resources
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["budget_path", "load_budget", "measure_budget", "write_budget", "relative_for", "BUDGET_VERSION",
           "sensitivity_settings", "penalty_shrink", "COMPONENTS", "shipped_budget_path", "budget_inputs",
           "SHIPPED_DIR"]

BUDGET_VERSION = 2
# budgets shipped with leafspring (package data, beside the shipped springs)
SHIPPED_DIR = Path(str(resources.files("leafspring") / "data" / "model-budget"))
COMPONENTS = ("reference", "mesh", "penalty")
PENALTY_FACTORS = (2.0, 0.5)  # contact penalty x2 (stiffer) and x0.5 (softer) for the penalty part


def _key(settings, version) -> str:
    from leafspring.model_code import model_key

    return hashlib.sha256(json.dumps({"v": version, "model": model_key(), "settings": settings.cache_fields()},
                                     sort_keys=True, default=str).encode()).hexdigest()[:16]


def budget_path(rig, version: int = BUDGET_VERSION) -> Path | None:
    """Where the budget of this rig (spring + solver settings) is stored; None for a rig without a cache."""
    if getattr(rig, "name", "") != "fe" or not hasattr(rig, "cache_dir") or not hasattr(rig, "settings"):
        return None
    return rig.cache_dir / rig.spring.content_hash() / f"model-budget-{_key(rig.settings, version)}.json"


def shipped_budget_path(rig) -> Path | None:
    """Where a budget shipped with leafspring for this rig's spring and settings would be (None: no FE rig)."""
    p = budget_path(rig)
    return None if p is None else SHIPPED_DIR / f"{rig.spring.content_hash()}-{p.stem.split('-')[-1]}.json"


def budget_inputs(rig, calculix_files=()) -> dict:
    """What a budget of ``rig`` is measured from: spring hash, solver settings, budget and FE-record cache
    versions, the features compared, and the SHA-256 of each CalculiX result file (``calculix_files``; named
    relative to ``benchmarks/calculix/results``). A shipped budget stores these; its test recomputes them."""
    from .features import FEATURES
    from .model import CACHE_VERSION

    return {"spring_hash": rig.spring.content_hash(), "settings": rig.settings.cache_fields(),
            "budget_version": BUDGET_VERSION, "fe_cache_version": CACHE_VERSION,
            "features": {k: list(v) for k, v in FEATURES.items() if k in ("static", "cyclic")},
            "calculix_sha256": {Path(f).name: hashlib.sha256(Path(f).read_bytes()).hexdigest()
                                for f in sorted(calculix_files)}}


def _read(p):
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        log.warning("model budget %s unreadable; ignored", p)
        return None
    return d if isinstance(d.get("relative"), dict) else None


def load_budget(rig) -> dict | None:
    """The budget of a rig, or None (none measured for this spring and settings).

    The current version's file in the cache first, then the one shipped with leafspring, then a version-1
    file in the cache (reference part only), returned with ``"stale"`` saying what it lacks, and a warning.
    The result's ``"origin"`` says which: ``"cache"`` (with ``"path"``) or ``"shipped"``."""
    p = budget_path(rig)
    d = _read(p) if p is not None and p.exists() else None
    if d is not None:
        return {**d, "origin": "cache", "path": str(p)}
    ship = shipped_budget_path(rig)
    d = _read(ship) if ship is not None and ship.exists() else None
    if d is not None and d.get("version") == BUDGET_VERSION:
        log.info("model-form budget: shipped with leafspring (%s)", ship.name)
        return {**d, "origin": "shipped", "path": ship.name}
    for version in (1,):
        p = budget_path(rig, version)
        if p is None or not p.exists():
            continue
        d = _read(p)
        if d is None:
            continue
        d = {**d, "origin": "cache", "path": str(p)}
        if version != BUDGET_VERSION:
            d["stale"] = (f"model-form budget version {version} ({p.name}): the reference part only, without the "
                          f"FE's mesh and contact-penalty sensitivity; re-measure it "
                          f"(python benchmarks/bench_gap_independent.py --budget)")
            log.warning("%s", d["stale"])
        return d
    return None


def penalty_shrink(factor: float, shrink: float) -> float:
    """The ``contact_dt_shrink`` that scales the contact penalty by ``factor``: the penalty is
    k_n = omega_max^2 (1/shrink^2 - 1) / (1/m_s + 1/m_m) (``contact.model.penalty_stiffness``)."""
    return float(1.0 / np.sqrt(1.0 + factor * (1.0 / shrink ** 2 - 1.0)))


def sensitivity_settings(settings, penalty_factors=PENALTY_FACTORS) -> dict:
    """The solver settings of the sensitivity runs: {"mesh": element size halved, "penalty": [penalty x
    each factor]} (``dataclasses.replace`` of the rig's settings; nothing else changes)."""
    from dataclasses import replace

    return {"mesh": replace(settings, element_size=0.5 * settings.element_size),
            "penalty": [replace(settings, contact_dt_shrink=penalty_shrink(f, settings.contact_dt_shrink))
                        for f in penalty_factors]}


def measure_budget(rig, references, source: str = "", mesh_rig=None, penalty_rigs=()) -> dict:
    """Measure the budget: ``references`` is a list of (conditions, Record) of the independent reference
    at the rig's spring (nominal friction). ``mesh_rig`` (optional): the same FE on a finer mesh;
    ``penalty_rigs`` (optional): the same FE with other contact penalties. Each part is per test and
    feature |difference| / scale; they combine as a root sum of squares (module docstring). Returns the
    budget dict."""
    from .features import FEATURES, feature_scales, record_features

    per_test, rel, by_amp = {}, {}, {}
    comp_max = {c: {} for c in COMPONENTS}
    for cond, ref in references:
        kind = cond["kind"]
        n = ref.time.size
        fe = record_features(kind, _resampled(rig.record(cond), n), cond)
        fr = record_features(kind, ref, cond)
        scale = feature_scales(kind, dict(fe, _P=cond.get("preload")))
        signed, parts = {}, {c: {} for c in COMPONENTS}
        for k in FEATURES[kind]:
            if scale.get(k) and np.isfinite(fe.get(k, np.nan)) and np.isfinite(fr.get(k, np.nan)):
                signed[k] = float((fe[k] - fr[k]) / scale[k])
                parts["reference"][k] = abs(signed[k])
        others = ([("mesh", mesh_rig)] if mesh_rig is not None else []) + [("penalty", r) for r in penalty_rigs]
        for comp, other in others:
            fo = record_features(kind, _resampled(other.record(cond), n), cond)
            for k in signed:
                if np.isfinite(fo.get(k, np.nan)):
                    parts[comp][k] = max(parts[comp].get(k, 0.0), abs(float((fo[k] - fe[k]) / scale[k])))
        d = {k: float(np.sqrt(sum(parts[c].get(k, 0.0) ** 2 for c in COMPONENTS))) for k in signed}
        per_test[cond.get("name", kind)] = {"kind": kind, "relative_error": d, "reference_signed": signed,
                                            "components": {c: parts[c] for c in COMPONENTS if parts[c]},
                                            **{k: cond[k] for k in ("amplitude", "frequency") if k in cond}}
        for k, v in d.items():
            rel.setdefault(kind, {}).setdefault(k, 0.0)
            rel[kind][k] = max(rel[kind][k], abs(v))
            if kind == "cyclic" and cond.get("amplitude"):
                by_amp.setdefault(f"{cond['amplitude']:.6g}", {})[k] = abs(v)
        for c in COMPONENTS:
            for k, v in parts[c].items():
                comp_max[c].setdefault(kind, {})
                comp_max[c][kind][k] = max(comp_max[c][kind].get(k, 0.0), v)
    measured = ["reference"] + (["mesh"] if mesh_rig is not None else []) + (["penalty"] if penalty_rigs else [])
    return {"version": BUDGET_VERSION, "relative": rel, "cyclic_by_amplitude": by_amp, "per_test": per_test,
            "components_max": {c: comp_max[c] for c in measured}, "components": measured,
            "source": source,
            "rule": "per test and feature, root sum of squares of the measured parts (" + ", ".join(measured)
                    + ") of |difference| / feature scale; static: max over the reference tests; cyclic: the larger "
                      "of the two reference amplitudes that bracket the test's (the nearest outside their range)",
            "rig": rig.describe(),
            "sensitivity_rigs": {"mesh": mesh_rig.describe() if mesh_rig is not None else None,
                                 "penalty": [r.describe() for r in penalty_rigs]}}


def _resampled(rec, n):
    """The FE record on n samples uniform in its time (linear between its own samples): the features are
    compared at the reference's sampling, as the diagnosis compares a prediction with the data (its
    Monte Carlo resamples the prediction onto the data's sample count). A static FE path has few
    increments at the top reversal; its line fit of the unload stiffness on the raw samples differs
    from the same fit on a dense record of the same curve by ~15 %."""
    from .surrogate import Record

    tt = np.linspace(rec.time[0], rec.time[-1], n)
    return Record(rec.kind, tt, displacement=np.interp(tt, rec.time, rec.displacement),
                  force=np.interp(tt, rec.time, rec.force))


def relative_for(budget, kind, cond) -> dict:
    """The budget's relative sigma per feature for a test (``{}`` without a budget or for an uncovered kind).

    Cyclic tests: the model's error depends on the amplitude (micro-slip at 0.5 mm is harder than gross
    slip at 10 mm), so a test gets, per feature, the larger error of the two reference amplitudes that
    bracket its amplitude (log scale), the nearest one outside their range."""
    if not budget:
        return {}
    by = budget.get("cyclic_by_amplitude") or {}
    if kind != "cyclic" or not by or not cond.get("amplitude"):
        return dict((budget.get("relative") or {}).get(kind, {}))
    amps = sorted(by, key=float)
    a = float(cond["amplitude"])
    lo = [x for x in amps if float(x) <= a * (1 + 1e-9)]
    hi = [x for x in amps if float(x) >= a * (1 - 1e-9)]
    pick = {(lo or hi)[-1 if lo else 0], (hi or lo)[0 if hi else -1]}
    out = {}
    for x in pick:
        for k, v in by[x].items():
            out[k] = max(out.get(k, 0.0), v)
    return out


def write_budget(rig, budget: dict) -> Path:
    from leafspring.io import write_json

    p = budget_path(rig)
    if p is None:
        raise ValueError("a model budget is stored with the FE's cached records; the rig has none")
    p.parent.mkdir(parents=True, exist_ok=True)
    write_json(p, budget)
    return p
