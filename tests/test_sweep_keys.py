"""Cache keys of sweep points stay what they were when the sweep engine left fem/surfaces.py (issue 15)."""
from __future__ import annotations

from leafspring.fem.rig import cyclic_point
from leafspring.fem.sweep import point_key, resolve_point_function
from leafspring.fem.synthetic import synthetic_point

SPRING = '[spring]\nname = "x"\n'
OLD_NAME = "leafspring.fem.surfaces:synthetic_point"  # where synthetic_point lived; its keys carry this name


def test_point_key_unchanged():
    # computed with fem/surfaces.py's point_key before the split
    assert point_key(SPRING, OLD_NAME, {"max_cycles": 3}, 0.005, 2.0) == \
        "7cfd209bb2d81a33d9d711c302b7092b5a0de32286f9012c4a6f79fcdf87b1b1"
    assert point_key(SPRING, "leafspring.fem.rig:cyclic_point", {}, 0.0025, 15.0) == \
        "075aa619cdfdaaac155ca26a79b19c7176ebecdfbadde180a68aeef30e51cd52"


def test_moved_point_function_keeps_its_name():
    for given in (OLD_NAME, "leafspring.fem.synthetic:synthetic_point", synthetic_point):
        fn, name = resolve_point_function(given)
        assert fn is synthetic_point and name == OLD_NAME
    assert resolve_point_function(None) == (cyclic_point, "leafspring.fem.rig:cyclic_point")
