"""FE rig wrapper: records cached on disk, keyed by spring content, solver settings, test and friction law."""
from dataclasses import dataclass

import numpy as np
import pytest

from leafspring.fem.spring import load_spring

rig_mod = pytest.importorskip("leafspring.fem.rig")


@dataclass
class _Fake:
    time: np.ndarray
    displacement: np.ndarray
    force: np.ndarray


def test_fe_records_are_cached_and_keyed(tmp_path, monkeypatch):
    from leafspring.gap.model import FERig

    calls = []

    def fake_cyclic(spec, amplitude, frequency, preload=None, max_cycles=6, settings=None):
        calls.append((spec.friction, settings.element_size))
        t = np.linspace(0, 1, 50)
        return _Fake(t, amplitude * np.sin(t), spec.friction * np.cos(t) * 1e4 + settings.element_size)

    monkeypatch.setattr(rig_mod, "cyclic_test", fake_cyclic)
    spring = load_spring()
    cond = {"name": "c", "kind": "cyclic", "preload": spring.preload, "amplitude": 0.01, "frequency": 5.0}
    a = FERig(spring, rig_mod.SolverSettings(element_size=0.02), cache_dir=tmp_path)
    r1 = a.record(cond)
    r2 = a.record(cond)
    assert len(calls) == 1 and a.hits == 1 and np.array_equal(r1.force, r2.force)
    b = FERig(spring, rig_mod.SolverSettings(element_size=0.04), cache_dir=tmp_path)
    b.record(cond)
    a.record(cond, friction={"mu": 0.2})
    FERig(spring.with_friction(0.25), rig_mod.SolverSettings(element_size=0.02), cache_dir=tmp_path).record(cond)
    assert calls == [(0.3, 0.02), (0.3, 0.04), (0.2, 0.02), (0.25, 0.02)]
    assert not list(tmp_path.rglob("*.tmp"))  # written atomically


def test_prefetch_runs_missing_records_on_processes(tmp_path):
    """``FERig.prefetch`` computes each missing record once (duplicates dropped) on worker processes,
    caches it, skips what is cached, and gives the same record as a run in this process."""
    from leafspring.gap.model import FERig

    spring = load_spring()
    settings = rig_mod.SolverSettings(element_size=0.04)
    cond = {"name": "static", "kind": "static", "preload": spring.preload}
    jobs = [(cond, None), (cond, {"mu": 0.2}), (cond, None)]
    a = FERig(spring, settings, cache_dir=tmp_path / "a")
    assert a.prefetch(jobs, workers=2) == 2
    assert a.prefetch(jobs, workers=2) == 0
    r = a.record(cond, {"mu": 0.2})
    assert a.hits == 1
    b = FERig(spring, settings, cache_dir=tmp_path / "b")
    ref = b.record(cond, {"mu": 0.2})
    assert b.misses == 1
    np.testing.assert_array_equal(r.force, ref.force)
    assert not np.array_equal(r.force, a.record(cond).force)
