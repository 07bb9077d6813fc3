"""Contact configuration as frozen records, penalty stiffness sizing and penetration reporting.

The public layer around :mod:`leafspring.contact.kernels`: it validates and converts the arrays
once, allocates the per-slave state, and calls the kernel. The FE's time loop takes a contact problem as
one :class:`ContactArgs` bundle (``ContactSet.kernel_bundle``; :func:`no_contact` is the contact-free case)
and calls :func:`leafspring.contact.kernels.contact_forces` with its fields.
"""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from .kernels import contact_forces

N_ENERGY = 4  # energy_out slots: stored normal, stored tangential, friction loss, damping loss

# The arguments of contact_forces (after X0, q, v, dt) as one bundle for a numba time loop, fields named as
# the kernel's parameters (energy = its energy_out); a module-level namedtuple, so numba types it field by
# field and caches the loop that takes it.
ContactArgs = namedtuple("ContactArgs", ("sp_node", "sp_off", "sp_chain", "sp_kn", "sp_kt", "sp_cn", "mp_node",
                                         "mp_off", "chain_ptr", "mu_static", "mu_kinetic", "v_stribeck",
                                         "sp_seg", "sp_T", "sp_gap", "sp_xi", "sp_status", "energy", "sp_mu",
                                         "sp_r", "mp_r"))


def no_contact() -> ContactArgs:
    """The contact-free case: no slave points, a single-entry chain pointer, the kernel's dtypes."""
    z, zi = np.zeros(0), np.zeros(0, dtype=np.int64)
    return ContactArgs(zi, np.zeros((0, 2)), zi, z, z, z, zi, np.zeros((0, 2)), np.zeros(1, np.int64),
                       0.0, 0.0, 0.0, zi, z, z, z, np.zeros(0, np.int8), np.zeros(N_ENERGY), np.ones(0), z, z)


def _as(a, dtype, shape_tail, name):
    arr = np.ascontiguousarray(a, dtype=dtype)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ValueError(f"{name}: expected shape (k{''.join(', ' + str(s) for s in shape_tail)}), got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class FrictionLaw:
    """Stribeck/Coulomb friction law mu(v) = mu_kinetic + (mu_static - mu_kinetic) exp(-|v|/v_stribeck).

    Parameters
    ----------
    mu_static : float, [-]
        Coefficient at vanishing slip speed.
    mu_kinetic : float, [-]
        Coefficient at high slip speed.
    v_stribeck : float, [m/s]
        Stribeck velocity; ``<= 0`` means plain Coulomb with ``mu_kinetic``.

    References
    ----------
    B. Armstrong-Helouvry, P. Dupont, C. Canudas de Wit, "A survey of models, analysis tools and
    compensation methods for the control of machines with friction", Automatica 30 (1994) 1083.
    """

    mu_static: float
    mu_kinetic: float
    v_stribeck: float = 0.0

    def __post_init__(self):
        for name in ("mu_static", "mu_kinetic", "v_stribeck"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if self.mu_static < 0.0 or self.mu_kinetic < 0.0:
            raise ValueError(f"friction coefficients must be >= 0, got {self.mu_static}, {self.mu_kinetic}")

    @classmethod
    def coulomb(cls, mu: float) -> "FrictionLaw":
        """Plain Coulomb friction with one coefficient ``mu`` (0: frictionless)."""
        return cls(mu, mu, 0.0)

    def mu(self, v_slip):
        """Friction coefficient at slip speed ``v_slip`` [m/s] (array or scalar) [-]."""
        v_slip = np.abs(np.asarray(v_slip, dtype=float))
        if self.v_stribeck <= 0.0:
            return np.full_like(v_slip, self.mu_kinetic)
        return self.mu_kinetic + (self.mu_static - self.mu_kinetic) * np.exp(-v_slip / self.v_stribeck)

    def kernel_args(self) -> tuple[float, float, float]:
        """``(mu_static, mu_kinetic, v_stribeck)`` in the kernel's argument order."""
        return self.mu_static, self.mu_kinetic, self.v_stribeck


@dataclass(frozen=True)
class ContactState:
    """Per-slave contact state, updated in place by the kernel (arrays are mutable, fields are not).

    Attributes
    ----------
    seg : ndarray, shape (ns,), int64
        Current master segment (global index of its first point); -1 = not located.
    T : ndarray, shape (ns,), [N]
        Tangential force on the slave point along the segment tangent.
    gap : ndarray, shape (ns,), [m]
        Last gap (+inf off the chain or before the first call); exact for closed points, for open points a
        lower bound (the kernel skips points the motion cannot have closed).
    xi : ndarray, shape (ns,), [-]
        Last local coordinate on the segment.
    status : ndarray, shape (ns,), int8
        0 open, 1 stick, 2 slip.
    energy : ndarray, shape (4,), [J]
        Stored normal, stored tangential, accumulated friction and damping dissipation.
    """

    seg: np.ndarray
    T: np.ndarray
    gap: np.ndarray
    xi: np.ndarray
    status: np.ndarray
    energy: np.ndarray


@dataclass(frozen=True, eq=False)
class ContactSet:
    """Slave points and master chains of one contact problem, as validated plain arrays.

    Parameters
    ----------
    sp_node : array_like, shape (ns,), int
        Node of each slave point.
    sp_off : array_like, shape (ns, 2), [m]
        Slave point offsets from their nodes in the initial configuration.
    sp_chain : array_like, shape (ns,), int
        Master chain each slave point can touch.
    sp_kn, sp_kt : array_like, shape (ns,), [N/m]
        Normal and tangential penalty stiffness (> 0).
    sp_cn : array_like, shape (ns,), [N s/m]
        Normal contact damping (>= 0).
    sp_mu : array_like, shape (ns,), [-], optional
        Factor on the friction law's coefficient per slave point (a liner with its own friction);
        default 1.
    mp_node : array_like, shape (nm,), int
        Node of each master point.
    mp_off : array_like, shape (nm, 2), [m]
        Master point offsets in the initial configuration.
    chain_ptr : array_like, shape (n_chains + 1,), int
        Chain ``c`` is master points ``chain_ptr[c]:chain_ptr[c+1]``, ordered along the span
        (at least two points per chain).

    Notes
    -----
    Arrays are stored read-only, contiguous, ``float64`` / ``int64``.
    """

    sp_node: np.ndarray
    sp_off: np.ndarray
    sp_chain: np.ndarray
    sp_kn: np.ndarray
    sp_kt: np.ndarray
    sp_cn: np.ndarray
    mp_node: np.ndarray
    mp_off: np.ndarray
    chain_ptr: np.ndarray
    sp_mu: np.ndarray = None  # (ns,) [-] per-slave factor on the friction coefficient; None: 1 everywhere

    def __post_init__(self):
        conv = {"sp_node": (np.int64, ()), "sp_off": (np.float64, (2,)), "sp_chain": (np.int64, ()),
                "sp_kn": (np.float64, ()), "sp_kt": (np.float64, ()), "sp_cn": (np.float64, ()),
                "mp_node": (np.int64, ()), "mp_off": (np.float64, (2,)), "chain_ptr": (np.int64, ())}
        for name, (dtype, tail) in conv.items():
            object.__setattr__(self, name, _as(getattr(self, name), dtype, tail, name))
        ns = self.sp_node.shape[0]
        for name in ("sp_off", "sp_chain", "sp_kn", "sp_kt", "sp_cn"):
            if getattr(self, name).shape[0] != ns:
                raise ValueError(f"{name}: {getattr(self, name).shape[0]} rows, sp_node has {ns}")
        if self.mp_off.shape[0] != self.mp_node.shape[0]:
            raise ValueError(f"mp_off: {self.mp_off.shape[0]} rows, mp_node has {self.mp_node.shape[0]}")
        cp = self.chain_ptr
        if cp.shape[0] < 2 or cp[0] != 0 or cp[-1] != self.mp_node.shape[0] or np.any(np.diff(cp) < 2):
            raise ValueError("chain_ptr: must start at 0, end at the number of master points and give "
                             f"every chain at least 2 points, got {cp.tolist()}")
        if ns and (self.sp_chain.min() < 0 or self.sp_chain.max() >= cp.shape[0] - 1):
            raise ValueError(f"sp_chain: chain indices must lie in [0, {cp.shape[0] - 2}]")
        if np.any(self.sp_kn <= 0) or np.any(self.sp_kt <= 0):
            raise ValueError("sp_kn, sp_kt: penalty stiffnesses must be > 0")
        if np.any(self.sp_cn < 0):
            raise ValueError("sp_cn: contact damping must be >= 0")
        mu = np.ones(ns) if self.sp_mu is None else self.sp_mu
        object.__setattr__(self, "sp_mu", _as(mu, np.float64, (), "sp_mu"))
        if self.sp_mu.shape[0] != ns or np.any(self.sp_mu < 0):
            raise ValueError(f"sp_mu: one factor >= 0 per slave point ({ns}) needed")

    @property
    def n_slaves(self) -> int:
        """Number of slave points."""
        return self.sp_node.shape[0]

    @property
    def n_chains(self) -> int:
        """Number of master chains."""
        return self.chain_ptr.shape[0] - 1

    def check_nodes(self, n_nodes: int) -> None:
        """Raise ``ValueError`` unless every slave and master node index lies in ``[0, n_nodes)``."""
        for name in ("sp_node", "mp_node"):
            a = getattr(self, name)
            if a.size and (a.min() < 0 or a.max() >= n_nodes):
                raise ValueError(f"{name}: node indices must lie in [0, {n_nodes}), got [{a.min()}, {a.max()}]")

    def state(self) -> ContactState:
        """Fresh per-slave state: unlocated (seg = -1), open, no force, zero energies."""
        ns = self.n_slaves
        return ContactState(seg=np.full(ns, -1, np.int64), T=np.zeros(ns), gap=np.full(ns, np.inf),
                            xi=np.zeros(ns), status=np.zeros(ns, np.int8), energy=np.zeros(N_ENERGY))

    def kernel_args(self, law: FrictionLaw, state: ContactState) -> tuple:
        """Arguments of :func:`~leafspring.contact.kernels.contact_forces` after ``(X0, q, v, dt)``
        and before ``(f_out, energy_out)``.

        Usage in a time loop::

            args = cs.kernel_args(law, st)
            contact_forces(X0, q, v, dt, *args, f_c, st.energy)
        """
        return (self.sp_node, self.sp_off, self.sp_chain, self.sp_kn, self.sp_kt, self.sp_cn,
                self.mp_node, self.mp_off, self.chain_ptr, *law.kernel_args(),
                state.seg, state.T, state.gap, state.xi, state.status)

    def kernel_bundle(self, law: FrictionLaw, state: ContactState) -> ContactArgs:
        """:meth:`kernel_args` plus ``state.energy``, ``sp_mu`` and the points' arm lengths, as one named bundle
        (see :class:`ContactArgs`)."""
        return ContactArgs(*self.kernel_args(law, state), state.energy, self.sp_mu, *self.arm_lengths)

    @property
    def arm_lengths(self) -> tuple:
        """``(|sp_off|, |mp_off|)`` per point [m] (the kernel's ``sp_r``, ``mp_r``), computed once."""
        got = self.__dict__.get("_arm_lengths")
        if got is None:
            got = tuple(np.sqrt(o[:, 0] * o[:, 0] + o[:, 1] * o[:, 1]) for o in (self.sp_off, self.mp_off))
            object.__setattr__(self, "_arm_lengths", got)
        return got

    def forces(self, X0, q, v, dt, law: FrictionLaw, state: ContactState, f_out=None) -> np.ndarray:
        """Validate, then compute the contact forces on the nodes (see the kernel for conventions).

        Parameters
        ----------
        X0 : array_like, shape (n, 2), [m]
        q, v : array_like, shape (3n,), [m, rad], [m/s, rad/s]
        dt : float, [s]
        law : FrictionLaw
        state : ContactState
            Updated in place (including ``state.energy``).
        f_out : ndarray, shape (3n,), optional
            Output buffer; allocated when omitted.

        Returns
        -------
        f_out : ndarray, shape (3n,), [N, N m]
        """
        X0 = np.ascontiguousarray(X0, dtype=np.float64)
        q = np.ascontiguousarray(q, dtype=np.float64)
        v = np.ascontiguousarray(v, dtype=np.float64)
        n = X0.shape[0]
        if X0.shape != (n, 2) or q.shape != (3 * n,) or v.shape != (3 * n,):
            raise ValueError(f"X0 {X0.shape}, q {q.shape}, v {v.shape}: expected (n, 2), (3n,), (3n,)")
        self.check_nodes(n)
        if f_out is None:
            f_out = np.zeros(3 * n)
        contact_forces(X0, q, v, float(dt), *self.kernel_args(law, state), f_out, state.energy, self.sp_mu)
        return f_out


def penalty_stiffness(m_slave, m_master, omega_max, shrink=0.9):
    """Largest normal penalty stiffness that shortens the stable time step by at most ``shrink``.

    The central-difference step is ``dt = 2 / omega`` [3]. Adding a contact spring ``k_n`` between
    a slave mass ``m_s`` and a master mass ``m_m`` adds the rank-one term whose only nonzero
    eigenvalue (mass-normalised) is ``k_n (1/m_s + 1/m_m)``; by Weyl's inequality [4]

        omega_new^2 <= omega_max^2 + k_n (1/m_s + 1/m_m).

    Requiring ``dt_new / dt_old = omega_max / omega_new >= shrink`` gives

        k_n = omega_max^2 (1/shrink^2 - 1) / (1/m_s + 1/m_m).

    Parameters
    ----------
    m_slave, m_master : float or ndarray, [kg]
        Lumped (translational) masses of the slave and master nodes.
    omega_max : float, [rad/s]
        Highest natural frequency of the structure without contact (e.g. the element bound).
    shrink : float, [-]
        Allowed time step factor, ``0 < shrink < 1`` (0.9: the step may drop by 10 %).

    Returns
    -------
    k_n : float or ndarray, [N/m]

    References
    ----------
    .. [3] Belytschko, Liu, Moran, *Nonlinear Finite Elements for Continua and Structures*, 2000,
       sec. 6.3 (stability of central difference).
    .. [4] R. Horn, C. Johnson, *Matrix Analysis*, 2nd ed., 2013, Thm. 4.3.1 (Weyl).
    """
    if not 0.0 < shrink < 1.0:
        raise ValueError(f"shrink must lie in (0, 1), got {shrink}")
    m_s = np.asarray(m_slave, dtype=float)
    m_m = np.asarray(m_master, dtype=float)
    if np.any(m_s <= 0) or np.any(m_m <= 0):
        raise ValueError("masses must be > 0")
    k = omega_max ** 2 * (1.0 / shrink ** 2 - 1.0) / (1.0 / m_s + 1.0 / m_m)
    return k if k.ndim else float(k)


@dataclass(frozen=True)
class Penetration:
    """Largest penetration relative to the local thickness.

    Attributes
    ----------
    fraction : float, [-]
        max over slave points of ``max(0, -gap) / thickness`` (goal < 0.01).
    index : int
        Slave point where it occurs (-1 if nothing penetrates).
    depth : float, [m]
        Its penetration ``-gap`` (0 if nothing penetrates).
    """

    fraction: float
    index: int
    depth: float


def max_penetration(gap, thickness) -> Penetration:
    """Largest penetration as a fraction of the local thickness.

    Parameters
    ----------
    gap : array_like, shape (ns,), [m]
        Gaps of the slave points (e.g. ``ContactState.gap``; +inf where off the chain).
    thickness : array_like, shape (ns,), [m]
        Local thickness to compare with (e.g. of the thinner leaf at each slave point), > 0.

    Returns
    -------
    Penetration
    """
    gap = np.asarray(gap, dtype=float)
    thickness = np.asarray(thickness, dtype=float)
    if gap.shape != thickness.shape:
        raise ValueError(f"gap {gap.shape} and thickness {thickness.shape} differ in shape")
    if np.any(thickness <= 0):
        raise ValueError("thickness must be > 0")
    if gap.size == 0:
        return Penetration(0.0, -1, 0.0)
    depth = np.maximum(0.0, -gap)
    frac = depth / thickness
    i = int(np.argmax(frac))
    if frac[i] <= 0.0:
        return Penetration(0.0, -1, 0.0)
    return Penetration(float(frac[i]), i, float(depth[i]))
