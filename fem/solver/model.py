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
    mass_coupling : (n_elem,) [kg] or None: a selective mass scaling of the elements' relative transverse
        motion (:func:`transverse_coupling`): element e adds ``w_e [[1, -1], [-1, 1]]`` to the mass matrix on the
        vertical (uy) DOFs of its two nodes, which raises the inertia of their relative motion but not of their
        common one (rigid translations and the vertical momentum keep the lumped masses). Only on elements that
        join consecutive nodes and touch no fixed or clamp DOF; None: the lumped (diagonal) masses alone.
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
    mass_coupling: np.ndarray = None
    l0: np.ndarray = field(init=False, repr=False)
    c0: np.ndarray = field(init=False, repr=False)
    s0: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        l0, c0, s0 = element_frames(self.X0, self.conn)
        object.__setattr__(self, "l0", l0)
        object.__setattr__(self, "c0", c0)
        object.__setattr__(self, "s0", s0)
        if self.mass_coupling is not None:
            w = np.ascontiguousarray(self.mass_coupling, dtype=float)
            if w.shape != (self.conn.shape[0],) or not np.all(np.isfinite(w)) or np.any(w < 0.0):
                raise ValueError(f"mass_coupling: give one finite weight >= 0 [kg] per element "
                                 f"({self.conn.shape[0]}), got shape {w.shape}")
            on = w > 0.0
            if np.any(self.conn[on, 1] != self.conn[on, 0] + 1):
                raise ValueError("mass_coupling: the coupled elements must join consecutive nodes (i, i + 1), "
                                 "the tridiagonal mass matrix the explicit solver solves; set the other "
                                 "elements' weights to 0")
            if np.any(on & _at_held_vertical_dof(self)):
                raise ValueError("mass_coupling: an element at a fixed or clamp vertical DOF cannot be coupled "
                                 "(the supports' and the actuator's forces would carry inertia); set its weight "
                                 "to 0 (transverse_coupling does)")
            object.__setattr__(self, "mass_coupling", w)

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
    if model.mass_coupling is None:
        d = 1.0 / np.sqrt(m_e)
        A = K * d[:, :, None] * d[:, None, :]
    else:
        # the element's share of the mass matrix: its lumped diagonal plus its coupling block on (v1, v2); the
        # theorem holds for any such partition into positive definite element matrices
        M = np.zeros(K.shape)
        M[:, np.arange(6), np.arange(6)] = m_e
        w = model.mass_coupling
        for a, b, sign in ((1, 1, 1.0), (4, 4, 1.0), (1, 4, -1.0), (4, 1, -1.0)):
            M[:, a, b] += sign * w
        Li = np.linalg.inv(np.linalg.cholesky(M))
        A = Li @ K @ np.swapaxes(Li, 1, 2)
        A = 0.5 * (A + np.swapaxes(A, 1, 2))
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


# The assembled bound is computed densely up to this many DOFs (the default mesh has 231), by a sparse
# Lanczos iteration above it.
DENSE_EIGEN_DOFS = 3000


def assembled_stiffness(model: Model) -> np.ndarray:
    """Small-strain stiffness of the assembled model in the initial configuration, every contact point closed
    and stuck, shape (3n, 3n) [N/m, N, N m].

    The beams' :func:`~leafspring.fem.solver.beam.local_stiffness` turned into the global frame, plus for every slave
    point of ``model.contact`` its normal and tangential penalty springs (``sp_kn``, ``sp_kt``) on the point's
    motion relative to the closest point of its master chain (arms included: a point's motion is
    u_node + theta z x r). Open and slipping points carry less than this (nothing, or no tangential
    stiffness), so its largest frequency bounds every contact state near the initial geometry.
    """
    n = model.n_dof
    K = np.zeros((n, n))
    Kl = local_stiffness(model.l0, model.EA, model.EI, model.GAs)
    for e in range(model.conn.shape[0]):
        c, s = model.c0[e], model.s0[e]
        r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        R = np.zeros((6, 6))
        R[:3, :3] = r
        R[3:, 3:] = r
        i, j = model.conn[e]
        idx = np.r_[3 * i:3 * i + 3, 3 * j:3 * j + 3]
        K[np.ix_(idx, idx)] += R.T @ Kl[e] @ R
    cs = model.contact
    if cs is None or cs.n_slaves == 0:
        return K
    X0 = model.X0
    mp_pos = X0[cs.mp_node] + cs.mp_off
    for s_ in range(cs.n_slaves):
        node = cs.sp_node[s_]
        off = cs.sp_off[s_]
        p = X0[node] + off
        a0, a1 = cs.chain_ptr[cs.sp_chain[s_]], cs.chain_ptr[cs.sp_chain[s_] + 1]
        # the closest point of the chain: every segment's foot (clipped to the segment), the nearest one
        A, B = mp_pos[a0:a1 - 1], mp_pos[a0 + 1:a1]
        d = B - A
        L2 = np.einsum("ij,ij->i", d, d)
        xi_all = np.clip(np.einsum("ij,ij->i", p - A, d) / L2, 0.0, 1.0)
        foot = A + xi_all[:, None] * d
        j = int(np.argmin(np.einsum("ij,ij->i", p - foot, p - foot)))
        k, xi = a0 + j, float(xi_all[j])
        t = d[j] / math.sqrt(L2[j])
        nrm = np.array([-t[1], t[0]])
        for direction, stiff in ((nrm, cs.sp_kn[s_]), (t, cs.sp_kt[s_])):
            idx, g = [], []
            for nd, arm, w in ((node, off, 1.0), (cs.mp_node[k], cs.mp_off[k], -(1.0 - xi)),
                               (cs.mp_node[k + 1], cs.mp_off[k + 1], -xi)):
                idx += [3 * nd, 3 * nd + 1, 3 * nd + 2]
                g += [w * direction[0], w * direction[1], w * (direction[1] * arm[0] - direction[0] * arm[1])]
            idx, g = np.array(idx), np.array(g)  # d . (z x r) is the rotation's share
            np.add.at(K, (idx[:, None], idx[None, :]), stiff * np.outer(g, g))
    return K


def assembled_max_frequency(model: Model) -> float:
    """Largest natural frequency of the assembled model [rad/s]: sqrt of the largest eigenvalue of
    M^-1/2 K M^-1/2 (K :func:`assembled_stiffness`, every contact closed and stuck) over the DOFs that move:
    the fixed DOFs held, the clamp's vertical DOFs one rigid DOF of mass ``group_mass`` plus theirs (free, the
    larger of the clamp's two cases: held, the frequencies can only fall, by interlacing).

    It is at most the element bound of :func:`element_max_frequency` combined with the contact springs' own
    bound (which adds them as if their fastest modes were one; on the default spring the leaves' axial modes
    set the largest frequency and the contact springs, which press on the transverse DOFs, hardly raise it).
    """
    K = assembled_stiffness(model)
    n = model.n_dof
    free = np.ones(n, dtype=bool)
    free[np.asarray(model.fixed, dtype=int)] = False
    group = np.asarray(model.group, dtype=int)
    free[group] = False
    cols = [np.eye(n)[:, free]]
    masses = [model.mass[free]]
    if group.size:
        g = np.zeros((n, 1))
        g[group, 0] = 1.0
        cols.append(g)
        masses.append(np.array([model.group_mass + float(np.sum(model.mass[group]))]))
    T = np.hstack(cols)
    if model.mass_coupling is None:
        d = 1.0 / np.sqrt(np.concatenate(masses))
        A = (T.T @ K @ T) * d[:, None] * d[None, :]
    else:  # M^-1/2 K M^-1/2 through the Cholesky factor of the reduced mass matrix (no coupling at the clamp)
        Mr = T.T @ mass_matrix(model) @ T
        if group.size:  # the clamp's rigid mass, the last column's
            Mr[-1, -1] += model.group_mass
        Li = np.linalg.inv(np.linalg.cholesky(Mr))
        A = Li @ (T.T @ K @ T) @ Li.T
    A = 0.5 * (A + A.T)
    if A.shape[0] <= DENSE_EIGEN_DOFS:
        lam = float(np.linalg.eigvalsh(A)[-1])
    else:
        from scipy.sparse.linalg import eigsh

        lam = float(eigsh(A, k=1, which="LA", return_eigenvectors=False)[0])
    return math.sqrt(max(lam, 0.0))


def _at_held_vertical_dof(model) -> np.ndarray:
    """(n_elem,) bool: the elements with a node whose vertical DOF is fixed or in the clamp group."""
    held = np.zeros(len(model.X0), dtype=bool)
    for d in (np.asarray(model.fixed, dtype=int), np.asarray(model.group, dtype=int)):
        held[d[d % 3 == 1] // 3] = True
    return held[model.conn[:, 0]] | held[model.conn[:, 1]]


def mass_matrix(model: Model) -> np.ndarray:
    """The model's mass matrix, dense (3n, 3n): the lumped masses on the diagonal plus the transverse coupling
    of :attr:`Model.mass_coupling` (the clamp's rigid ``group_mass`` is not in it)."""
    M = np.diag(model.mass)
    if model.mass_coupling is not None:
        for e in np.nonzero(model.mass_coupling)[0]:
            a, b = 3 * model.conn[e, 0] + 1, 3 * model.conn[e, 1] + 1
            w = model.mass_coupling[e]
            M[a, a] += w
            M[b, b] += w
            M[a, b] -= w
            M[b, a] -= w
    return M


def transverse_coupling(model: Model, scale: float) -> np.ndarray:
    """Per-element weights [kg] of :attr:`Model.mass_coupling` for a selective mass scaling of the elements'
    relative transverse motion by ``scale`` (>= 0; 0: none): w_e = scale m_e / 4, m_e the element's share of
    its nodes' vertical masses, so that in the element's relative motion (its two nodes against each other) its
    share of inertia is (1 + scale) times the lumped one, while in their common motion it is unchanged (a rigid translation, the bending modes much
    longer than an element: nearly unchanged). Its target is the elements' transverse shear mode, which sets the
    explicit step once the axial and rotary inertias are scaled. Elements at a fixed or clamp vertical DOF,
    and any element not joining consecutive nodes, get 0."""
    if not (math.isfinite(scale) and scale >= 0.0):
        raise ValueError(f"transverse mass scale = {scale!r}: give a scale >= 0 (0: off)")
    m_e = _element_masses(model)
    w = 0.25 * scale * (m_e[:, 1] + m_e[:, 4])
    c = model.conn
    w[_at_held_vertical_dof(model) | (c[:, 1] != c[:, 0] + 1)] = 0.0
    return w


def assembled_time_step(model: Model) -> float:
    """Stable time step 2 / omega_max [s] of the assembled model (:func:`assembled_max_frequency`; without the
    safety factor)."""
    return 2.0 / assembled_max_frequency(model)
