"""Cache keys of stored results survive the removal of SolverSettings.safety (migration check).

The digests below were computed with the code before the removal (when ``safety`` was a field, 0.9 by
default, and the keys hashed ``dataclasses.asdict(settings)``); ``SolverSettings.cache_fields`` keeps them.
"""
from dataclasses import fields

from leafspring.fem.assemble import SolverSettings
from leafspring.fem.spring import load_spring
from leafspring.gap import budget
from leafspring.gap.model import FERig


def test_safety_is_no_setting_any_more():
    assert "safety" not in {f.name for f in fields(SolverSettings)}
    assert "safety" not in SolverSettings().as_dict()
    assert SolverSettings().cache_fields()["safety"] == 0.9


def test_budget_keys_are_the_old_ones():
    assert budget._key(SolverSettings(), 2) == "6437bce8f584017a"
    assert budget._key(SolverSettings(), 1) == "399b26ed3bbe84b1"
    assert budget._key(SolverSettings(element_size=0.01), 2) == "b4e96aa681c41291"


def test_fe_record_keys_are_the_old_ones(tmp_path):
    rig = FERig(load_spring(), cache_dir=tmp_path)
    assert rig._key({"kind": "cyclic", "amplitude": 0.005, "frequency": 5.0, "preload": 29420.0},
                    None) == "c7e6f337109a3e04cc04392c"
    assert rig._key({"kind": "impact", "preload": 29420.0}, {"mu": 0.2}, 3.0) == "dd3503dc9671d9bc129a4408"
    assert rig.describe()["settings"]["safety"] == 0.9  # the surrogate fit's key hashes describe()
