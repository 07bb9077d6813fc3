"""From a spring and solver settings to the time stepper's :class:`~leafspring.fem.solver.model.Model`.

This module builds the symmetric half model of the reference idealisation; a whole spring (asymmetric,
own cambers, eyes, pins, shackles, rebound leaves, polymer liners) is built by ``fem.assembly.assemble_full``.

Boundary conditions of the rig (spring file): the centre clamp is rigid and holds every leaf over
``clamp_length`` (clamp-edge nodes: no rotation, no horizontal motion, one common vertical motion);
leaf 1's tip sits on a roller (vertical displacement fixed). Contact: the top surface of leaf k
(master chain) against the bottom surface of leaf k+1 (slave points), liners included.
"""
from __future__ import annotations

import math

import numpy as np

from leafspring.contact.model import ContactSet, penalty_stiffness
from leafspring.fem.solver.model import Model, element_max_frequency, lumped_mass
from leafspring.fem.spring import SpringSpec

from .assemble_full import assemble_full
from .mesh import LeafMesh, build_mesh, node_normals
from .settings import CONTACT_DAMPING_RATIO, CONTACT_DT_SHRINK, LEGACY_SAFETY, Assembly, SolverSettings  # noqa: F401 (public here)

def _rot(th):
    return np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])


def _slave_offsets(mesh: LeafMesh, spec: SpringSpec, k_upper: int, normals):
    """Offsets of leaf k_upper's bottom-surface points; under a liner, on leaf k_upper-1's discrete top surface."""
    nodes = mesh.leaf_nodes[k_upper][1:]  # the clamp-edge node moves with the clamp: no contact there
    lower = mesh.leaf_nodes[k_upper - 1]
    top = mesh.X0[lower] + 0.5 * mesh.node_thickness[lower][:, None] * normals[lower]
    liner = spec.leaves[k_upper].liner_length
    offs = []
    for i in nodes:
        n = normals[i]
        bottom = -0.5 * mesh.node_thickness[i] * n
        if liner > 0 and mesh.s_from_tip_node[i] <= liner + 1e-9:
            # liner bottom face: where the line x_i - t n meets the lower leaf's discrete top surface
            p = None
            for a, b in zip(top[:-1], top[1:]):
                d = b - a
                M = np.array([[-n[0], -d[0]], [-n[1], -d[1]]])
                rhs = a - mesh.X0[i]
                try:
                    t, u = np.linalg.solve(M, rhs)
                except np.linalg.LinAlgError:
                    continue
                if -1e-12 <= u <= 1 + 1e-12 and t > 0:
                    p = mesh.X0[i] - t * n
                    break
            if p is None:
                raise ValueError(f"liner of leaf {k_upper + 1}: no lower-leaf surface below node {i}")
            offs.append(p - mesh.X0[i])
        else:
            offs.append(bottom)
    return nodes, np.array(offs)


def assemble(spec: SpringSpec, settings: SolverSettings | None = None, *, contact: bool = True) -> Assembly:
    """Mesh ``spec`` and build the rig model (clamp group, roller, contact between all adjacent leaves).

    A spring that leaves the reference idealisation (``SpringSpec.needs_full_model``) is meshed whole with
    its own supports (``fem.assembly.assemble_full``); every other spring keeps the symmetric half model.
    """
    settings = settings or SolverSettings()
    if spec.needs_full_model:
        return assemble_full(spec, settings, contact)
    mesh = build_mesh(spec, settings.element_size, bonded_liners=settings.bonded_liners)
    mass = lumped_mass(mesh.X0, mesh.conn, mesh.rhoA, mesh.rhoI, settings.rotary_scaling)
    cl = mesh.clamp_nodes
    fixed = np.sort(np.concatenate([3 * cl, 3 * cl + 2, 3 * mesh.roller_nodes + 1])).astype(np.int64)
    group = (3 * cl + 1).astype(np.int64)
    with_contact = contact and spec.n_leaves > 1
    if with_contact:
        normals = node_normals(mesh)
        slaves = [_slave_offsets(mesh, spec, k + 1, normals) for k in range(spec.n_leaves - 1)]
        # selective rotary mass scaling at contact nodes: J >= m |offset|^2, so a contact point's effective
        # mass is not governed by a small J (liner corners sit ~20 mm from their node); the penalty, sized on
        # that effective mass, then stays mesh independent (rotary inertia only: translational mass unscaled)
        m_t = mass[0::3]
        J = mass[2::3]
        for nodes, offs in slaves:
            np.maximum.at(J, nodes, m_t[nodes] * np.einsum("ij,ij->i", offs, offs))
        r_all = 0.5 * mesh.node_thickness
        J[:] = np.maximum(J, np.where(mesh.leaf_of_node < spec.n_leaves - 1, m_t * r_all**2, 0.0))
    base = Model(mesh.X0, mesh.conn, mesh.EA, mesh.EI, mesh.GAs, mass, fixed, group, mesh.clamp_mass)
    w_max = float(np.max(element_max_frequency(base)))
    dt_beam = 2.0 / w_max
    if not with_contact:
        return Assembly(spec, settings, mesh, base, np.zeros(0), dt_beam, 0.0)
    sp_node, sp_off, sp_chain, kn_all, w2 = [], [], [], [], []
    mp_node, mp_off, chain_ptr = [], [], [0]
    for k in range(spec.n_leaves - 1):
        lower = mesh.leaf_nodes[k]
        mp_node.extend(lower.tolist())
        mp_off.extend((0.5 * mesh.node_thickness[lower][:, None] * normals[lower]).tolist())
        chain_ptr.append(len(mp_node))
        nodes, offs = slaves[k]
        r_m = 0.5 * mesh.node_thickness[lower]
        inv_m_master = float(np.max(1.0 / m_t[lower] + r_m**2 / J[lower]))
        for i, off in zip(nodes, offs):
            inv_m_slave = 1.0 / m_t[i] + float(off @ off) / J[i]
            # normal and tangential springs both act (factor 1/2 each on the omega^2 budget)
            kn = 0.5 * penalty_stiffness(1.0 / inv_m_slave, 1.0 / inv_m_master, w_max, settings.contact_dt_shrink)
            sp_node.append(i)
            sp_off.append(off)
            sp_chain.append(k)
            kn_all.append(kn)
            w2.append(2.0 * kn * (inv_m_slave + inv_m_master))
    kn_all = np.array(kn_all)
    inv_mass_slave = np.array([1.0 / m_t[i] for i in sp_node])
    cn = settings.contact_damping_ratio * 2.0 * np.sqrt(kn_all / inv_mass_slave)
    cs = ContactSet(sp_node=np.array(sp_node), sp_off=np.array(sp_off), sp_chain=np.array(sp_chain),
                    sp_kn=kn_all, sp_kt=kn_all.copy(), sp_cn=cn, mp_node=np.array(mp_node),
                    mp_off=np.array(mp_off), chain_ptr=np.array(chain_ptr))
    model = Model(mesh.X0, mesh.conn, mesh.EA, mesh.EI, mesh.GAs, mass, fixed, group, mesh.clamp_mass,
                  contact=cs, friction=settings.friction_law(spec))
    return Assembly(spec, settings, mesh, model, np.array(w2), dt_beam, float(kn_all.min()))


def contact_dr_stiffness(asm: Assembly) -> np.ndarray:
    """Row-sum stiffness of the contact springs per DOF, for the dynamic-relaxation masses, shape (3n,)."""
    extra = np.zeros(asm.model.n_dof)
    cs = asm.model.contact
    if cs is None:
        return extra
    k = cs.sp_kn + cs.sp_kt
    r2 = np.einsum("ij,ij->i", cs.sp_off, cs.sp_off)
    for d in (0, 1):
        np.add.at(extra, 3 * cs.sp_node + d, 2.0 * k)
    np.add.at(extra, 3 * cs.sp_node + 2, 2.0 * k * r2)
    # a master node can carry the springs of the slaves over its two segments
    kmax = float(np.max(k))
    rm2 = np.einsum("ij,ij->i", cs.mp_off, cs.mp_off)
    for d in (0, 1):
        np.add.at(extra, 3 * cs.mp_node + d, 4.0 * kmax)
    np.add.at(extra, 3 * cs.mp_node + 2, 4.0 * kmax * rm2)
    return extra
