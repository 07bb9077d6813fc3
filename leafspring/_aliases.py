"""The module names of the flat ``fem/`` and ``vehicle/`` layouts, kept for one release.

``fem/`` and ``vehicle/`` are sub-packages by layer now (README, "Architecture"). A module that moved keeps its
old name for one release: ``import leafspring.fem.cyclic`` (or ``from leafspring.fem.cyclic import ...``)
gives the module at its new place, :mod:`leafspring.fem.rig.cyclic`, the same module object (so a monkeypatch
through either name patches both), with a DeprecationWarning that names the new place. The finder answers
only the names in :data:`MOVED`; it is installed by ``leafspring/__init__.py``.
"""
from __future__ import annotations

import importlib
import sys
import warnings
from importlib.machinery import ModuleSpec  # loaded with the interpreter; importlib.abc would add ~20 ms to every start

#: old module name -> its module today
MOVED = {
    "leafspring.fem.spring_schema": "leafspring.fem.spring.schema",
    "leafspring.fem.shapes": "leafspring.fem.spring.shapes",
    "leafspring.fem.loops": "leafspring.fem.metrics.loops",
    "leafspring.fem.decay": "leafspring.fem.metrics.decay",
    "leafspring.fem.beam": "leafspring.fem.solver.beam",
    "leafspring.fem.model": "leafspring.fem.solver.model",
    "leafspring.fem.explicit": "leafspring.fem.solver.explicit",
    "leafspring.fem.relaxation": "leafspring.fem.solver.relaxation",
    "leafspring.fem.mesh": "leafspring.fem.assembly.mesh",
    "leafspring.fem.fullmesh": "leafspring.fem.assembly.fullmesh",
    "leafspring.fem.assemble": "leafspring.fem.assembly.assemble",
    "leafspring.fem.assemble_full": "leafspring.fem.assembly.assemble_full",
    "leafspring.fem.bolting": "leafspring.fem.rig.bolting",
    "leafspring.fem.quasistatic": "leafspring.fem.rig.quasistatic",
    "leafspring.fem.static": "leafspring.fem.rig.static",
    "leafspring.fem.dynamic_run": "leafspring.fem.rig.dynamic_run",
    "leafspring.fem.cyclic": "leafspring.fem.rig.cyclic",
    "leafspring.fem.impact": "leafspring.fem.rig.impact",
    "leafspring.fem.damping": "leafspring.fem.rig.damping",
    "leafspring.fem.plots": "leafspring.fem.rig.plots",
    "leafspring.fem.sweep": "leafspring.fem.surfaces.sweep",
    "leafspring.fem.surface_plots": "leafspring.fem.surfaces.plots",
    "leafspring.fem.synthetic": "leafspring.fem.surfaces.synthetic",
    "leafspring.vehicle._element_kernels": "leafspring.vehicle.element._kernels",
    "leafspring.vehicle.element_ride": "leafspring.vehicle.element.ride",
    "leafspring.vehicle.element_commands": "leafspring.vehicle.element.commands",
    "leafspring.vehicle.fmu": "leafspring.vehicle.element.fmu",
    "leafspring.vehicle._fmu_slave": "leafspring.vehicle.element._fmu_slave",
    "leafspring.vehicle.fe_loop": "leafspring.vehicle.fe.loop",
    "leafspring.vehicle.fe_commands": "leafspring.vehicle.fe.commands",
}


class _Alias:
    """Loader of an old name (the import system's loader protocol: create_module, exec_module)."""

    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self.spec = module.__spec__
        return module

    def exec_module(self, module):
        """Nothing to run (the target module ran on its own import); the import machinery has set the
        module's ``__spec__`` to the alias's: give it back its own."""
        module.__spec__ = self.spec


class AliasFinder:
    """Finds the old name of a moved module (:data:`MOVED`) and loads the module at its new place."""

    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        warnings.warn(f"{fullname} moved to {new}; the old name goes in the next release", DeprecationWarning,
                      stacklevel=2)
        return ModuleSpec(fullname, _Alias(new))


def install() -> None:
    if not any(isinstance(f, AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(AliasFinder())
