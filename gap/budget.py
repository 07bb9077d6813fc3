"""The model-form budget: how accurate the FE is per feature, measured against an independent reference.

Noise is not the only reason a model and rig data differ: the FE itself has a known form error (a
beam model of a continuum, a penalty contact, a mesh). The budget is that error per feature,
measured where an independent reference exists (for the reference spring: the CalculiX 2-D
plane-stress continuum of ``benchmarks/calculix/``; ``benchmarks/bench_gap_independent.py --budget``
measures it), as a fraction of the feature's scale (the scales of ``gap.diagnose``):

    b_k = |feature_FE - feature_ref| / scale_k: for static tests the max over the reference's static
    tests; for cyclic tests the larger of the two reference amplitudes bracketing the test's amplitude,

in quadrature with the FE's own mesh sensitivity where measured (``mesh`` entries: element size
halved). It is stored beside the spring's cached FE records (``<cache>/<spring hash>/model-budget-<key>.json``,
keyed by the solver settings like the records), and the diagnosis adds ``b_k x scale_k`` to each
feature's noise sigma in quadrature: a gap "beyond noise and model accuracy". Test kinds the
reference does not cover (impacts) carry no budget, and the report says so.
"""
from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import asdict
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["budget_path", "load_budget", "measure_budget", "write_budget", "relative_for", "BUDGET_VERSION"]

BUDGET_VERSION = 1


def budget_path(rig) -> Path | None:
    """Where the budget of this rig (spring + solver settings) is stored; None for a rig without a cache."""
    if getattr(rig, "name", "") != "fe" or not hasattr(rig, "cache_dir") or not hasattr(rig, "settings"):
        return None
    key = hashlib.sha256(json.dumps({"v": BUDGET_VERSION, "settings": asdict(rig.settings)}, sort_keys=True,
                                    default=str).encode()).hexdigest()[:16]
    return rig.cache_dir / rig.spring.content_hash() / f"model-budget-{key}.json"


def load_budget(rig) -> dict | None:
    """The stored budget of a rig, or None (no reference measured for this spring and settings)."""
    p = budget_path(rig)
    if p is None or not p.exists():
        return None
    try:
        d = json.loads(p.read_text())
        return d if isinstance(d.get("relative"), dict) else None
    except (OSError, ValueError):
        log.warning("model budget %s unreadable; ignored", p)
        return None


def measure_budget(rig, references, source: str = "", mesh_rig=None) -> dict:
    """Measure the budget: ``references`` is a list of (conditions, Record) of the independent reference
    at the rig's spring (nominal friction). ``mesh_rig`` (optional): the same FE on a finer mesh; its
    differences from ``rig`` add in quadrature. Returns the budget dict (see module docstring)."""
    from .diagnose import _feats, _scales
    from .features import FEATURES

    per_test, rel, by_amp = {}, {}, {}
    for cond, ref in references:
        kind = cond["kind"]
        fe = _feats(kind, _resampled(rig.record(cond), ref.time.size), cond)
        fr = _feats(kind, ref, cond)
        scale = _scales(kind, dict(fe, _P=cond.get("preload")))
        d = {}
        for k in FEATURES[kind]:
            if scale.get(k) and np.isfinite(fe.get(k, np.nan)) and np.isfinite(fr.get(k, np.nan)):
                d[k] = float((fe[k] - fr[k]) / scale[k])
        if mesh_rig is not None:
            fm = _feats(kind, _resampled(mesh_rig.record(cond), ref.time.size), cond)
            for k in d:
                if np.isfinite(fm.get(k, np.nan)):
                    d[k] = float(np.hypot(d[k], (fe[k] - fm[k]) / scale[k]))
        per_test[cond.get("name", kind)] = {"kind": kind, "relative_error": d,
                                            **{k: cond[k] for k in ("amplitude", "frequency") if k in cond}}
        for k, v in d.items():
            rel.setdefault(kind, {}).setdefault(k, 0.0)
            rel[kind][k] = max(rel[kind][k], abs(v))
            if kind == "cyclic" and cond.get("amplitude"):
                by_amp.setdefault(f"{cond['amplitude']:.6g}", {})[k] = abs(v)
    return {"version": BUDGET_VERSION, "relative": rel, "cyclic_by_amplitude": by_amp, "per_test": per_test,
            "source": source,
            "rule": "|FE - reference| / feature scale; static: max over the reference tests; cyclic: the larger of "
                    "the two reference amplitudes that bracket the test's (the nearest outside their range)"
                    + (" (in quadrature with the mesh sensitivity)" if mesh_rig is not None else ""),
            "rig": rig.describe()}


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
