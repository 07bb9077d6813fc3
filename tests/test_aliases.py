"""The flat layout's module names still import, for one release: the same module at its new place, with a warning."""
from __future__ import annotations

import importlib
import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from leafspring import _aliases


@pytest.mark.parametrize("old", sorted(_aliases.MOVED))
def test_an_old_module_name_gives_the_module_at_its_new_place(old):
    new = importlib.import_module(_aliases.MOVED[old])
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {_aliases.MOVED[old]}"):
        mod = importlib.import_module(old)
    assert mod is new
    assert mod.__name__ == _aliases.MOVED[old] and mod.__spec__.name == _aliases.MOVED[old]


def test_old_names_in_a_fresh_interpreter():
    """``from leafspring.fem.cyclic import cyclic_test`` and ``import leafspring.fem.explicit as e`` as a user's
    script of the flat layout writes them, in a process that has imported nothing of leafspring yet; a
    monkeypatch through the old name is seen through the new one."""
    code = ("import warnings; warnings.simplefilter('error')\n"
            "try:\n    from leafspring.fem.cyclic import cyclic_test\nexcept DeprecationWarning as w:\n"
            "    print('warned:', w)\n"
            "warnings.simplefilter('ignore')\n"
            "from leafspring.fem.cyclic import cyclic_test\n"
            "import leafspring.fem.explicit as e\n"
            "import leafspring.fem.rig.cyclic as c\n"
            "import leafspring.fem.solver.explicit as e2\n"
            "e.SAFETY_TEST_MARK = 1\n"
            "print(cyclic_test is c.cyclic_test, e is e2, e2.SAFETY_TEST_MARK)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "warned: leafspring.fem.cyclic moved to leafspring.fem.rig.cyclic" in out
    assert out.strip().endswith("True True 1")


def test_moved_names_of_the_element_module():
    from leafspring.vehicle import element
    from leafspring.vehicle.fe.history import fe_history, low_pass

    with pytest.warns(DeprecationWarning, match="vehicle.fe.history"):
        assert element.fe_history is fe_history
    with pytest.warns(DeprecationWarning):
        assert element.low_pass is low_pass
    with pytest.raises(AttributeError):
        element.no_such_name  # noqa: B018


def test_an_unknown_old_name_is_still_an_import_error():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module("leafspring.fem.no_such_module")


def test_every_new_place_exists_and_no_old_name_is_a_file():
    """Each alias names a module that exists, and no old name is still a module of its own (it would shadow the
    alias: two copies of one module)."""
    for old, new in _aliases.MOVED.items():
        assert importlib.util.find_spec(new) is not None, new
        parent = importlib.import_module(old.rpartition(".")[0])
        assert not any((Path(p) / (old.rpartition(".")[2] + ".py")).exists() for p in parent.__path__), old
