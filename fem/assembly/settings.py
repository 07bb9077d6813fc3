"""What an assembly is given and what it returns: the FE runs' numerical :class:`SolverSettings` and the
:class:`Assembly` (mesh, solver model, contact stiffness figures) that ``fem.assembly.assemble`` builds for the
half model and ``fem.assembly.assemble_full`` for a whole spring.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from leafspring.contact.model import FrictionLaw
from leafspring.fem.solver.model import Model
from leafspring.fem.spring import SpringSpec

from .mesh import LeafMesh

CONTACT_DT_SHRINK = 0.9  # contact springs may lower the stable time step to this fraction (issue 3)
CONTACT_DAMPING_RATIO = 0.1  # fraction of the contact spring's critical damping (damps contact chatter)
LEGACY_SAFETY = 0.9  # the removed SolverSettings.safety field's value, kept in cache keys (SolverSettings.cache_fields)


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of every FE run (frozen; part of every result and cache key).

    element_size [m]; rotary_scaling: selective mass scaling
    of rotary inertia; stiffness_damping_ratio: Rayleigh beta as a damping ratio at ``damping_frequency``
    [Hz] (beta = 2 xi / omega); contact_damping_ratio of the contact springs; dr_tol: dynamic-relaxation
    residual as a fraction of the preload; mu_static/mu_kinetic/v_stribeck override the spring's
    Coulomb friction with a Stribeck law (None = the spring's mu); bonded_liners: each steel liner pad is
    part of the section of the leaf that carries it (``fem.assembly.mesh.build_mesh``).
    """

    element_size: float = 0.020  # [m] = fem.assembly.mesh.DEFAULT_ELEMENT_SIZE
    rotary_scaling: bool = True
    stiffness_damping_ratio: float = 0.0
    damping_frequency: float = 100.0
    contact_damping_ratio: float = CONTACT_DAMPING_RATIO
    contact_dt_shrink: float = CONTACT_DT_SHRINK
    dr_tol: float = 1e-5  # the clamp force sums the residuals of ~200 DOFs: 1e-4 left ~0.2 % of it
    mu_static: float | None = None
    mu_kinetic: float | None = None
    v_stribeck: float = 0.0
    bonded_liners: bool = True  # liner pads stiffen the leaf tip that carries them (fem.assembly.mesh.build_mesh)

    def as_dict(self) -> dict:
        return asdict(self)

    def cache_fields(self) -> dict:
        """The settings as they key stored results (the gap's FE record cache, model budgets, surrogate fits).

        :meth:`as_dict` plus the historical ``"safety": 0.9``: the settings once had a ``safety`` field (a
        time-step fraction nothing read; ``fem.solver.explicit.SAFETY`` sets the step) and every key written before
        its removal holds it, so it stays in the key and the stored results stay valid."""
        return {**asdict(self), "safety": LEGACY_SAFETY}

    def friction_law(self, spec: SpringSpec) -> FrictionLaw:
        if self.mu_kinetic is None and self.mu_static is None:
            return FrictionLaw.coulomb(spec.friction)
        mk = spec.friction if self.mu_kinetic is None else self.mu_kinetic
        ms = mk if self.mu_static is None else self.mu_static
        return FrictionLaw(ms, mk, self.v_stribeck)

    @property
    def beta(self) -> float:
        return 2.0 * self.stiffness_damping_ratio / (2.0 * math.pi * self.damping_frequency)


@dataclass(frozen=True)
class Assembly:
    """A spring's half model ready to run: mesh, model, contact stiffness figures."""

    spec: SpringSpec
    settings: SolverSettings
    mesh: LeafMesh
    model: Model
    contact_omega2: np.ndarray  # per slave point, k (1/m_eff) bound [1/s^2]
    dt_beam: float  # stable step without contact [s]
    kn: float  # smallest normal penalty stiffness [N/m]
    chains_per_interface: int = 1  # master chains of one leaf-on-leaf interface (2 for a whole spring)

    @property
    def n_interfaces(self) -> int:
        return self.spec.n_leaves - 1
