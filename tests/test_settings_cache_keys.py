"""Cache keys of stored results survive the removal of SolverSettings.safety (migration check).

The first digests below were computed with the code before the removal (when ``safety`` was a field, 0.9 by
default, and the keys hashed ``dataclasses.asdict(settings)``); ``SolverSettings.cache_fields`` keeps them.
Since the keys also hold the model version (``leafspring.model_code``, issue 22) a stored result of that
time is no longer reused (it was made by other code): the keys changed once, on purpose. So the migration is
checked on the payload the keys hashed then (``_old_*_key``, built from ``cache_fields``), and the current
keys are pinned at every MODEL_VERSION (version 1's recorded when the version entered them, 2's when the
quasi-static predictor made it): each version's keys must stay what they were, and a new version's are pinned
here when it is made.
"""
import hashlib
import json
from dataclasses import fields

import pytest

from leafspring import model_code
from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.spring import load_spring
from leafspring.gap import budget
from leafspring.gap.model import CACHE_VERSION, FERig, _cond_key

CYCLIC = {"kind": "cyclic", "amplitude": 0.005, "frequency": 5.0, "preload": 29420.0}
IMPACT = {"kind": "impact", "preload": 29420.0}


def _digest(payload, n):
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:n]


def _old_budget_key(settings, version):
    return _digest({"v": version, "settings": settings.cache_fields()}, 16)


def _old_record_key(rig, cond, friction, fixture_mass=0.0):
    payload = {"v": CACHE_VERSION, "spring": rig.spring.content_hash(), "settings": rig.settings.cache_fields(),
               "test": _cond_key(cond), "friction": friction or None, "max_cycles": rig.max_cycles}
    if fixture_mass:
        payload["fixture_mass"] = float(fixture_mass)
    return _digest(payload, 24)


def test_safety_is_no_setting_any_more():
    assert "safety" not in {f.name for f in fields(SolverSettings)}
    assert "safety" not in SolverSettings().as_dict()
    assert SolverSettings().cache_fields()["safety"] == 0.9


def test_budget_keys_of_the_settings_are_the_old_ones():
    assert _old_budget_key(SolverSettings(), 2) == "6437bce8f584017a"
    assert _old_budget_key(SolverSettings(), 1) == "399b26ed3bbe84b1"
    assert _old_budget_key(SolverSettings(element_size=0.01), 2) == "b4e96aa681c41291"


def test_fe_record_keys_of_the_settings_are_the_old_ones(tmp_path):
    rig = FERig(load_spring(), cache_dir=tmp_path)
    assert _old_record_key(rig, CYCLIC, None) == "c7e6f337109a3e04cc04392c"
    assert _old_record_key(rig, IMPACT, {"mu": 0.2}, 3.0) == "dd3503dc9671d9bc129a4408"
    assert rig.describe()["settings"]["safety"] == 0.9  # the surrogate fit's key hashes describe()


#: the current keys at each model version: (budget v2, budget v1, budget v2 at 0.01 m), (cyclic record, impact record)
KEYS = {
    1: (("16ee64e6cde11c25", "59f9ddceced93d00", "9d7a1c0b0f2799fd"),
        ("d822d4d55c820319e63c727b", "0080ab1bd15745b0b343092f")),
    2: (("7204e92699672147", "d8fff9c1f97ada95", "7eee74819387fb08"),
        ("c176cba336189989522111ec", "8ae7dd9806cf269d2b38608e")),
}


def test_every_model_version_has_its_keys_pinned():
    assert sorted(KEYS) == sorted(model_code.SOURCE_DIGESTS), "pin the keys of a new MODEL_VERSION here"


@pytest.mark.parametrize("version", sorted(KEYS))
def test_current_keys_hold_the_model_version(tmp_path, monkeypatch, version):
    monkeypatch.setattr(model_code, "MODEL_VERSION", version)  # model_key() reads it at every call
    (b2, b1, b2_fine), (cyc, imp) = KEYS[version]
    assert budget._key(SolverSettings(), 2) == b2
    assert budget._key(SolverSettings(), 1) == b1
    assert budget._key(SolverSettings(element_size=0.01), 2) == b2_fine
    rig = FERig(load_spring(), cache_dir=tmp_path)
    assert rig._key(CYCLIC, None) == cyc
    assert rig._key(IMPACT, {"mu": 0.2}, 3.0) == imp
