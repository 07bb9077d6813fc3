"""Stored results know the model code that made them (leafspring.model_code).

The model sources are tied to MODEL_VERSION by a recorded digest; every FE record, fitted-surrogate cache,
model-form budget and sweep point is keyed by the version, so a change of the model recomputes them and the
same model (a resumed sweep, a later campaign) reuses them.
"""
from __future__ import annotations

import json
import shutil

import numpy as np

from leafspring import model_code
from leafspring.fem.surfaces.sweep import run_sweep
from leafspring.fem.surfaces.synthetic import synthetic_point


def _copy_sources(tmp_path):
    dirs = model_code._package_dirs()
    out = {}
    for pkg, src in dirs.items():
        dst = tmp_path / pkg
        dst.mkdir()
        names = (["constants.py"] if pkg == "leafspring"
                 else [p.relative_to(src) for p in src.rglob("*.py") if "__pycache__" not in p.parts])
        for n in names:
            (dst / n).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src / n, dst / n)
        out[pkg] = dst
    return out


def test_sources_are_the_ones_recorded_for_the_model_version():
    # fails when fem/, contact/ or leafspring/constants.py changed without a decision in model_code.py
    assert model_code.check_sources() is None, model_code.check_sources()
    assert max(model_code.SOURCE_DIGESTS) == model_code.MODEL_VERSION


def test_digest_sees_one_byte_and_nothing_else(tmp_path):
    dirs = _copy_sources(tmp_path)
    assert model_code.source_digest(dirs) == model_code.source_digest()  # the same bytes anywhere
    # neither CRLF line endings, nor __pycache__, nor the excluded plotting / command modules count
    k = dirs["contact"] / "kernels.py"
    original = k.read_bytes()
    k.write_bytes(original.replace(b"\n", b"\r\n"))
    (dirs["fem"] / "solver" / "__pycache__").mkdir()
    (dirs["fem"] / "solver" / "__pycache__" / "beam.cpython-311.pyc").write_bytes(b"\0junk")
    (dirs["fem"] / "rig" / "plots.py").write_bytes(b"# another plot\n")
    assert model_code.source_digest(dirs) == model_code.source_digest()
    assert model_code.check_sources(dirs) is None
    # one byte of a kernel changed: another digest, and the check says what to do
    k.write_bytes(original.replace(b"0.5", b"0.6", 1))
    assert model_code.source_digest(dirs) != model_code.source_digest()
    msg = model_code.check_sources(dirs)
    assert msg and "bump MODEL_VERSION" in msg and "leafspring/model_code.py" in msg
    # a new module of the model counts too
    k.write_bytes(original)
    (dirs["fem"] / "new_part.py").write_text("X = 1\n")
    assert model_code.source_digest(dirs) != model_code.source_digest()
    (dirs["fem"] / "new_part.py").unlink()  # and one in a sub-package
    (dirs["fem"] / "solver" / "new_part.py").write_text("X = 1\n")
    assert model_code.source_digest(dirs) != model_code.source_digest()


class _CountingRig:
    """An FERig whose FE run is replaced by a cheap record, counting the runs."""

    @staticmethod
    def make(tmp_path):
        from leafspring.fem.spring import load_spring
        from leafspring.gap.model import FERig
        from leafspring.gap.surrogate import Record

        rig = FERig(load_spring(), cache_dir=tmp_path)
        rig.runs = 0

        def run(cond, friction, fixture_mass=0.0):
            rig.runs += 1
            t = np.linspace(0.0, 1.0, 50)
            return Record("cyclic", t, displacement=0.01 * np.sin(6.28 * t), force=1e4 * np.sin(6.28 * t))

        rig._run = run
        return rig


COND = {"kind": "cyclic", "amplitude": 0.01, "frequency": 2.0, "preload": 29420.0}


def test_fe_record_is_recomputed_after_a_model_change(tmp_path, monkeypatch):
    rig = _CountingRig.make(tmp_path)
    first = rig.record(COND)
    rig.record(COND)
    assert rig.runs == 1  # same model: the stored record
    monkeypatch.setattr(model_code, "MODEL_VERSION", model_code.MODEL_VERSION + 1)
    again = rig.record(COND)
    assert rig.runs == 2  # another model: computed anew, beside the old one
    np.testing.assert_array_equal(again.force, first.force)
    assert len(list(tmp_path.rglob("cyclic-*.npz"))) == 2
    monkeypatch.undo()
    rig.record(COND)
    assert rig.runs == 2  # back to the first model: its record is still there


def test_budget_and_surrogate_cache_keys_follow_the_model(tmp_path, monkeypatch):
    from leafspring.gap import budget, model

    rig = _CountingRig.make(tmp_path)
    p1 = budget.budget_path(rig)
    calls = []
    monkeypatch.setattr("leafspring.gap.surrogate.fit_surrogate", lambda s, recs: calls.append(1) or s)
    monkeypatch.setattr("leafspring.gap.surrogate.surrogate_error", lambda s, recs: {"c": 0.0})
    conds = [dict(COND, name="c")]
    model.fitted_surrogate(rig, conds)
    model.fitted_surrogate(rig, conds)
    assert len(calls) == 1  # the fitted surrogate is reused by the same model
    monkeypatch.setattr(model_code, "MODEL_VERSION", model_code.MODEL_VERSION + 1)
    assert budget.budget_path(rig) != p1  # a budget measured on another model is not this model's budget
    model.fitted_surrogate(rig, conds)
    assert len(calls) == 2 and rig.runs == 2  # refitted, on records of the new model


def test_sweep_points_recomputed_after_a_model_change_and_reused_otherwise(tmp_path, monkeypatch):
    def meta():
        return json.loads((tmp_path / "surfaces.json").read_text())["run"]

    args = (None, [0.005, 0.01], [2.0], tmp_path)
    run_sweep(*args, point_fn=synthetic_point, workers=1, plots=False)
    assert (meta()["computed"], meta()["reused"]) == (2, 0)
    (tmp_path / "points" / sorted(p.name for p in (tmp_path / "points").iterdir())[0]).unlink()  # a killed sweep
    run_sweep(*args, point_fn=synthetic_point, workers=1, plots=False)
    assert (meta()["computed"], meta()["reused"]) == (1, 1)  # resumed: its own points reused
    monkeypatch.setattr(model_code, "MODEL_VERSION", model_code.MODEL_VERSION + 1)
    run_sweep(*args, point_fn=synthetic_point, workers=1, plots=False)
    assert (meta()["computed"], meta()["reused"]) == (2, 0)
