"""Cache keys of sweep points stay what they were when the sweep engine left fem/surfaces/__init__.py (issue 15).

The keys hold the model version since issue 22 (``leafspring.model_code``): they changed once then, on
purpose (a point made by other model code is recomputed), and with every new MODEL_VERSION; the digests below are
those of each version.
"""
from __future__ import annotations

import pytest

from leafspring import model_code
from leafspring.fem.rig import cyclic_point
from leafspring.fem.surfaces.sweep import point_key, resolve_point_function
from leafspring.fem.surfaces.synthetic import synthetic_point

SPRING = '[spring]\nname = "x"\n'
OLD_NAME = "leafspring.fem.surfaces:synthetic_point"  # where synthetic_point lived; its keys carry this name


#: the keys at each model version (version 1's recorded when the model version entered the key; before:
#: 7cfd209b..., 075aa619...)
KEYS = {
    1: ("6af2d5458c97b81011b448e66293092151bc956646dbcb5790134dcadf223479",
        "b4c602439b3126d02426b7a1f35d50ba7043e4fefae3c66a7b8f657be5cb5f49"),
    2: ("d355944db3f969e70a6b09a268f1bffe21bf8d3fa4d97cb3bc1759471ef298aa",
        "2efd3837a8eda5f42a78c947b70e834d8962736a58134de2c3a3b51512afe345"),
}


def test_every_model_version_has_its_keys_pinned():
    assert sorted(KEYS) == sorted(model_code.SOURCE_DIGESTS), "pin the keys of a new MODEL_VERSION here"


@pytest.mark.parametrize("version", sorted(KEYS))
def test_point_key_unchanged(monkeypatch, version):
    monkeypatch.setattr(model_code, "MODEL_VERSION", version)
    synthetic, cyclic = KEYS[version]
    assert point_key(SPRING, OLD_NAME, {"max_cycles": 3}, 0.005, 2.0) == synthetic
    assert point_key(SPRING, "leafspring.fem.rig:cyclic_point", {}, 0.0025, 15.0) == cyclic


def test_moved_point_function_keeps_its_name():
    # its first name, where it lives now, the flat layout's name (an alias for one release), the function itself
    for given in (OLD_NAME, "leafspring.fem.surfaces.synthetic:synthetic_point", "leafspring.fem.synthetic:synthetic_point",
                  synthetic_point):
        fn, name = resolve_point_function(given)
        assert fn is synthetic_point and name == OLD_NAME
    assert resolve_point_function(None) == (cyclic_point, "leafspring.fem.rig:cyclic_point")
