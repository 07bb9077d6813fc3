"""The assembly step before every test: the centre bolt closes the leaves from their free shapes.

Each leaf of a whole-spring mesh (``fem.assembly.fullmesh``) starts stress-free on its own free mid-line, touching
(not overlapping) the leaf it lies on. The bolt then moves every leaf's two clamp-edge nodes, in
``BOLT_STEPS`` equal increments, to the stack the clamp holds (``FullMeshInfo.clamp_targets``: position and
slope of leaf 1's free arc, offset by the half thicknesses); each increment is relaxed to static
equilibrium (dynamic relaxation, the friction path-dependent as in every quasi-static path). The clamp
floats meanwhile (force-controlled at zero force: nothing pushes on it), so the supports carry only what
the bolted stack's own equilibrium needs. Leaves with more free camber than their neighbours then press at
their tips and liners: the assembly preload (nip) that stays in the spring through every test.

The result of the step is the state every rig protocol starts from; the clamp's vertical position there
is the zero of the rig displacement (displacement = clamp motion from the assembled free state). The
contact normal force summed over each interface (leaf k on the leaf below it, graduated stack bottom-up,
then the rebound leaves) is reported as ``interleaf_preload_N``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from leafspring.fem.solver.relaxation import dr_masses, relax

BOLT_STEPS = 10  # increments of the bolt closure (the nip closes a few mm; friction makes it path dependent)
TARGET_EPS = 1e-12  # [m, rad] clamp targets below this: the free stack is already the bolted one


@dataclass(frozen=True)
class BoltResult:
    """The assembled (bolted) state: clamp position ``u_ref`` [m] (zero of the rig displacement),
    displacements ``q`` (3n,), per-interface contact normal force ``interleaf_preload_N`` [N], stored
    energy [J] and friction dissipation [J] of the step (full spring), DR iterations."""

    u_ref: float
    q: np.ndarray
    interleaf_preload_N: tuple
    stored_energy: float
    friction_dissipation: float
    iterations: int
    contact_points: np.ndarray = None  # (k, 2) [m] positions of the closed contact points (assembled state)
    contact_forces: np.ndarray = None  # (k,) [N] their normal forces
    contact_interfaces: np.ndarray = None  # (k,) index of each point's interface (order of interleaf_preload_N)


def interface_normal_forces(asm, state) -> tuple:
    """Contact normal force [N] summed over each interface of ``asm`` in ``state`` (full spring).

    The penalty force k_n max(-gap, 0) of every closed slave point (at rest: no contact damping)."""
    n_if = asm.spec.n_leaves - 1
    cs = asm.model.contact
    if cs is None or state.contact is None:
        return tuple(0.0 for _ in range(n_if))
    gap = np.where(np.isfinite(state.contact.gap), state.contact.gap, np.inf)
    fn = cs.sp_kn * np.clip(-gap, 0.0, None)
    which = cs.sp_chain // asm.chains_per_interface
    out = np.zeros(n_if)
    np.add.at(out, which, fn)
    return tuple(float(asm.mesh.symmetry_factor * f) for f in out)


def closed_contact_points(asm, state):
    """Positions (k, 2) [m], normal forces (k,) [N] and interface indices (k,) (the order of
    ``interleaf_preload_N``) of the closed contact points of ``state``."""
    cs = asm.model.contact
    if cs is None or state.contact is None:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=np.int64)
    gap = np.where(np.isfinite(state.contact.gap), state.contact.gap, np.inf)
    closed = gap < 0.0
    nodes, off = cs.sp_node[closed], cs.sp_off[closed]
    q = state.q.reshape(-1, 3)
    c, s = np.cos(q[nodes, 2]), np.sin(q[nodes, 2])
    arm = np.column_stack([c * off[:, 0] - s * off[:, 1], s * off[:, 0] + c * off[:, 1]])
    P = asm.model.X0[nodes] + q[nodes, :2] + arm
    return P, cs.sp_kn[closed] * -gap[closed], cs.sp_chain[closed] // asm.chains_per_interface


def bolt(asm, solver, state, tol, contact_k, steps: int = BOLT_STEPS) -> BoltResult:
    """Close the bolt on ``state`` (modified in place; see the module docstring) and return the result.

    Parameters
    ----------
    asm : Assembly of a whole spring (``asm.mesh.full`` not None)
    solver : ExplicitSolver over ``asm.model``; state : State, the free state (q = 0)
    tol : residual of every relaxation [N]; contact_k : (3n,) contact stiffness sums for the DR masses
    """
    info = asm.mesh.full
    cl = asm.mesh.clamp_nodes
    tg = info.clamp_targets
    group = asm.model.group
    iters = 0
    if np.max(np.abs(tg)) > TARGET_EPS:
        dy = tg[:, 1] - tg[0, 1]
        for lam in np.arange(1, steps + 1) / steps:
            q = state.q
            q[3 * cl] = lam * tg[:, 0]
            q[3 * cl + 2] = lam * tg[:, 2]
            q[group] = q[group[0]] + lam * dy
            mass = dr_masses(asm.model, contact_k, q=q)
            iters += relax(solver, state, mode=1, drive_value=0.0, tol=tol, mass=mass)
    f = asm.mesh.symmetry_factor
    e = state.energy
    from leafspring.fem.solver.explicit import E_CONTACT_N, E_CONTACT_T, E_FRICTION, E_STRAIN

    points, point_forces, point_interfaces = closed_contact_points(asm, state)
    return BoltResult(u_ref=float(state.q[group[0]]), q=state.q.copy(),
                      interleaf_preload_N=interface_normal_forces(asm, state) if iters else
                      tuple(0.0 for _ in range(asm.spec.n_leaves - 1)),
                      stored_energy=float(f * (e[E_STRAIN] + e[E_CONTACT_N] + e[E_CONTACT_T])),
                      friction_dissipation=float(f * e[E_FRICTION]), iterations=iters,
                      contact_points=points, contact_forces=point_forces,
                      contact_interfaces=point_interfaces)
