"""The rig model of a whole spring (``fem.assembly.fullmesh``): clamp group, supports, contact, polymer liners.

Boundary conditions: every leaf's two clamp-edge nodes are held by the rigid clamp (no rotation, no
horizontal motion, one common vertical motion; the bolting step first moves them to the bolted stack,
``fem.rig.bolting``); the supports are those of the spring file (``fem.assembly.fullmesh``). Contact: for every
interface (a leaf on the one below it, ``fem.assembly.fullmesh.interfaces``) two master chains (front piece, rear
piece) of the longer leaf's facing surface against the shorter leaf's facing surface points: a graduated
leaf's bottom face and liners on the top of the leaf below, a rebound leaf's top face on the bottom of the
leaf above.

Liners: a steel pad (no ``liner_modulus``) is bonded into the section and touches through the steel
penalty, as in the half model. A polymer pad (``liner_modulus`` E_l) is a compliant layer instead: the
contact springs of the points under it are its normal and shear stiffness over each point's tributary pad
area A = width x tributary length, k_n = E_l A / t and k_t = G_l A / t with G_l = E_l / (2 (1 + nu_l)),
nu_l = ``fem.assembly.fullmesh.POLYMER_POISSON``; the stable step then takes them into account. A liner's own
``liner_friction`` mu_l acts on its points as the factor mu_l / mu on the contact's friction law (``[contact]
friction`` mu, or the Stribeck law of the solver settings, scaled alike).
"""
from __future__ import annotations

import numpy as np

from leafspring.contact.model import ContactSet, penalty_stiffness

from leafspring.fem.solver.model import Model, element_max_frequency, lumped_mass
from leafspring.fem.spring import SpringSpec

from .fullmesh import POLYMER_POISSON, build_full_mesh
from .settings import Assembly


def assemble_full(spec: SpringSpec, settings, contact: bool = True):
    """Mesh ``spec`` whole and build its rig model; returns an :class:`~leafspring.fem.assembly.assemble.Assembly`."""
    mesh = build_full_mesh(spec, settings.element_size, bonded_liners=settings.bonded_liners)
    info = mesh.full
    mass = lumped_mass(mesh.X0, mesh.conn, mesh.rhoA, mesh.rhoI, settings.rotary_scaling)
    cl = mesh.clamp_nodes
    fixed = np.unique(np.concatenate([3 * cl, 3 * cl + 2, info.support_fixed])).astype(np.int64)
    group = (3 * cl + 1).astype(np.int64)
    with_contact = contact and spec.n_leaves > 1
    normals = info.normals
    m_t = mass[0::3]
    J = mass[2::3]
    slaves = []
    if with_contact:
        # the shorter leaf of each interface gives the slave points, the longer one the master chain (so the
        # shorter leaf's tip, where the force concentrates, is a slave point): a graduated leaf's bottom face
        # and liners on the top face of the leaf below (chain along +x, normal up), as in the half model; the
        # top face of a rebound leaf on the bottom face of the leaf above (chain along -x, normal down)
        for lower, upper in info.interfaces:
            rebound = spec.leaves[lower].kind == "rebound"
            slave, master, sign = (lower, upper, -1.0) if rebound else (upper, lower, 1.0)
            for side in (0, 1):
                nodes = info.halves[slave][side]
                nodes = nodes[:-1] if side == 0 else nodes[1:]  # the clamp-edge node moves with the clamp
                depth = 0.5 * mesh.node_thickness[nodes] + info.pad[nodes]
                offs = -sign * depth[:, None] * normals[nodes]
                slaves.append((master, slave, side, sign, nodes, offs))
        # selective rotary mass scaling at contact nodes, as in the half model (fem.assembly.assemble)
        for *_, nodes, offs in slaves:
            np.maximum.at(J, nodes, m_t[nodes] * np.einsum("ij,ij->i", offs, offs))
        masters = {m for m, *_ in slaves}
        is_master = np.isin(mesh.leaf_of_node, list(masters))
        r_all = 0.5 * mesh.node_thickness
        J[:] = np.maximum(J, np.where(is_master, m_t * r_all**2, 0.0))
    base = Model(mesh.X0, mesh.conn, mesh.EA, mesh.EI, mesh.GAs, mass, fixed, group, mesh.clamp_mass)
    w_max = float(np.max(element_max_frequency(base)))
    dt_beam = 2.0 / w_max
    if not with_contact:
        return Assembly(spec, settings, mesh, base, np.zeros(0), dt_beam, 0.0, chains_per_interface=2)
    sp_node, sp_off, sp_chain, kn_all, kt_all, w2, sp_mu = [], [], [], [], [], [], []
    mp_node, mp_off, chain_ptr = [], [], [0]
    for c, (master, slave_leaf, side, sign, nodes, offs) in enumerate(slaves):
        chain = info.halves[master][side]
        if sign < 0:
            chain = chain[::-1]  # along -x: the segment normals point down, to the rebound leaf below
        mp_node.extend(chain.tolist())
        mp_off.extend((sign * 0.5 * mesh.node_thickness[chain][:, None] * normals[chain]).tolist())
        chain_ptr.append(len(mp_node))
        r_m = 0.5 * mesh.node_thickness[chain]
        inv_m_master = float(np.max(1.0 / m_t[chain] + r_m**2 / J[chain]))
        lf = spec.leaves[slave_leaf]
        trib = _tributary(mesh, info.halves[slave_leaf][side], nodes, info.on_liner)
        for i, off, L in zip(nodes, offs, trib):
            inv_m_slave = 1.0 / m_t[i] + float(off @ off) / J[i]
            if lf.liner_modulus is not None and info.on_liner[i]:  # pad > 0 (fem.assembly.fullmesh checks it)
                area = float(spec.leaf_width(slave_leaf, info.s_node[i])) * L
                kn = lf.liner_modulus * area / info.pad[i]
                kt = kn / (2.0 * (1.0 + POLYMER_POISSON))
            else:
                kn = 0.5 * penalty_stiffness(1.0 / inv_m_slave, 1.0 / inv_m_master, w_max, settings.contact_dt_shrink)
                kt = kn
            sp_node.append(i), sp_off.append(off), sp_chain.append(c)
            on_liner = lf.liner_friction is not None and info.on_liner[i]
            sp_mu.append(lf.liner_friction / spec.friction if on_liner else 1.0)
            kn_all.append(kn), kt_all.append(kt)
            w2.append((kn + kt) * (inv_m_slave + inv_m_master))
    kn_all = np.array(kn_all)
    inv_mass_slave = np.array([1.0 / m_t[i] for i in sp_node])
    cn = settings.contact_damping_ratio * 2.0 * np.sqrt(kn_all / inv_mass_slave)
    cs = ContactSet(sp_node=np.array(sp_node), sp_off=np.array(sp_off), sp_chain=np.array(sp_chain),
                    sp_kn=kn_all, sp_kt=np.array(kt_all), sp_cn=cn, mp_node=np.array(mp_node),
                    mp_off=np.array(mp_off), chain_ptr=np.array(chain_ptr), sp_mu=np.array(sp_mu))
    model = Model(mesh.X0, mesh.conn, mesh.EA, mesh.EI, mesh.GAs, mass, fixed, group, mesh.clamp_mass,
                  contact=cs, friction=settings.friction_law(spec))
    return Assembly(spec, settings, mesh, model, np.array(w2), dt_beam, float(kn_all.min()), chains_per_interface=2)


def _tributary(mesh, piece, nodes, on_liner):
    """Tributary pad length [m] of each of ``nodes`` along its leaf piece: half of each adjacent element whose
    other end is under the pad too (``on_liner`` (n,) bool)."""
    X = mesh.X0[piece]
    seg = np.hypot(*np.diff(X, axis=0).T)
    on = on_liner[piece]
    both = on[:-1] & on[1:]  # elements of the piece wholly under the pad
    t = np.zeros(len(piece))
    t[:-1] += 0.5 * seg * both
    t[1:] += 0.5 * seg * both
    where = {int(n): j for j, n in enumerate(piece)}
    return np.array([t[where[int(n)]] for n in nodes])
