"""The discrete beam model the explicit solver advances: nodes, elements, sections, lumped masses, supports
and the clamp group (:class:`Model`), and its stable time step (element eigenvalue bound).

The stable step of central difference is 2 / omega_max (Belytschko, Liu & Moran 2000, sec. 6.3); omega_max
is bounded per element from its local stiffness and lumped masses (:func:`element_max_frequency`), plus the
contact springs' own bound where given (:func:`critical_time_step`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from leafspring.contact.model import FrictionLaw

from .beam import element_frames, local_stiffness


@dataclass(frozen=True)
class Model:
    """Everything the time stepper needs, as plain arrays (SI units).

    mass : (3n,) lumped translational masses and rotary inertias [kg, kg m^2]
    fixed : int array of DOFs held at zero; group : int array of the clamp's vertical DOFs;
    group_mass : extra rigid mass moving with the clamp [kg] (the spring inside the clamp).
    contact : a ``leafspring.contact.model.ContactSet`` or None.
    """

    X0: np.ndarray
    conn: np.ndarray
    EA: np.ndarray
    EI: np.ndarray
    GAs: np.ndarray
    mass: np.ndarray
    fixed: np.ndarray
    group: np.ndarray
    group_mass: float = 0.0
    contact: object = None
    friction: FrictionLaw = FrictionLaw(0.0, 0.0, 0.0)
    l0: np.ndarray = field(init=False, repr=False)
    c0: np.ndarray = field(init=False, repr=False)
    s0: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        l0, c0, s0 = element_frames(self.X0, self.conn)
        object.__setattr__(self, "l0", l0)
        object.__setattr__(self, "c0", c0)
        object.__setattr__(self, "s0", s0)

    @property
    def n_dof(self) -> int:
        return 3 * len(self.X0)


def lumped_mass(X0, conn, rhoA, rhoI, rotary_scaling=True):
    """Lumped nodal masses and rotary inertias, shape (3 n_nodes,).

    Each element gives half its mass rhoA*l0 and half its rotary inertia rhoI*l0 to
    each node. With ``rotary_scaling`` (selective mass scaling of rotary inertia only;
    translational mass stays physical) the rotary inertia is raised, where needed,
    so that no rotational mode of an element is faster than its axial mode: the time
    step is then the axial one, l0 / c.
    """
    l0, _, _ = element_frames(X0, conn)
    n = len(X0)
    m = np.zeros(3 * n)
    mt = 0.5 * rhoA * l0
    J = 0.5 * rhoI * l0
    for a in (0, 1):
        np.add.at(m, 3 * conn[:, a], mt)
        np.add.at(m, 3 * conn[:, a] + 1, mt)
    if rotary_scaling:
        J = np.maximum(J, ROTARY_FLOOR * rhoA * l0**3)
    for a in (0, 1):
        np.add.at(m, 3 * conn[:, a] + 2, J)
    return m


ROTARY_FLOOR = 1.0 / 8.0  # J >= rhoA l0^3 / 8 per node keeps the rotational modes below the axial one (checked in tests)


def element_max_frequency(model: Model) -> np.ndarray:
    """Largest natural frequency of every element with its lumped masses [rad/s], shape (n_elem,).

    By the element eigenvalue theorem (Irons 1970; Flanagan & Belytschko 1981) the largest
    frequency of the assembled mesh is no larger than the largest of these.
    Each node's assembled mass is split among its elements in proportion to their lengths, the partition
    of the assembled mass matrix the theorem needs.
    """
    K = local_stiffness(model.l0, model.EA, model.EI, model.GAs)
    m_e = _element_masses(model)
    d = 1.0 / np.sqrt(m_e)
    A = K * d[:, :, None] * d[:, None, :]
    lam = np.linalg.eigvalsh(A)[:, -1]
    return np.sqrt(np.maximum(lam, 0.0))


def _element_masses(model: Model) -> np.ndarray:
    """Per-element lumped mass diagonals (n_elem, 6) consistent with the assembled ``model.mass``.

    The assembled node mass is split among the node's elements in proportion to their length.
    """
    n_nodes = len(model.X0)
    share = np.zeros(n_nodes)
    for a in (0, 1):
        np.add.at(share, model.conn[:, a], model.l0)
    m = model.mass.reshape(-1, 3)
    out = np.empty((len(model.conn), 6))
    for a in (0, 1):
        w = model.l0 / share[model.conn[:, a]]
        out[:, 3 * a:3 * a + 3] = m[model.conn[:, a]] * w[:, None]
    return out


def critical_time_step(model: Model, contact_omega2=None) -> float:
    """Stable time step estimate 2/omega_max [s] (without the safety factor).

    ``contact_omega2`` (n_nodes,) adds the contact springs' k (1/m_s + 1/m_m) bound per node.
    """
    w = element_max_frequency(model)
    wmax2 = float(np.max(w) ** 2)
    if contact_omega2 is not None and len(contact_omega2):
        wmax2 = wmax2 + float(np.max(contact_omega2))
    return 2.0 / math.sqrt(wmax2)
