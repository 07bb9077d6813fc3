"""The model-form budget: how accurate the FE is per feature, measured against an independent reference.

Noise is not the only reason a model and rig data differ: the FE itself has a known form error (a
beam model of a continuum, a penalty contact, a mesh). The budget is that error per feature,
measured where an independent reference exists (for the reference spring: the CalculiX 2-D
plane-stress continuum of ``benchmarks/calculix/``; ``benchmarks/bench_gap_independent.py --budget``
measures it), as a fraction of the feature's scale (the scales of ``gap.diagnose``):

    b_k = max over the reference tests of |feature_FE - feature_ref| / scale_k, per test kind,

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

__all__ = ["budget_path", "load_budget", "measure_budget", "write_budget", "BUDGET_VERSION"]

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

    per_test, rel = {}, {}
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
    return {"version": BUDGET_VERSION, "relative": rel, "per_test": per_test, "source": source,
            "rule": "max over reference tests of |FE - reference| / feature scale"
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


def write_budget(rig, budget: dict) -> Path:
    from leafspring.io import write_json

    p = budget_path(rig)
    if p is None:
        raise ValueError("a model budget is stored with the FE's cached records; the rig has none")
    p.parent.mkdir(parents=True, exist_ok=True)
    write_json(p, budget)
    return p
