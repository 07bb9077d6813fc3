"""The beam mesh of a whole spring (both halves): asymmetric leaves, profile tables, own free cambers,
eyes, pins, shackles, rebound leaves.

Used when a spring file leaves the reference idealisation (``SpringSpec.needs_full_model``); a file with
only the reference keys keeps the symmetric half model of :mod:`leafspring.fem.assembly.mesh` and its results.

Each leaf is meshed in two pieces, front (front tip to front clamp edge) and rear (rear clamp edge to rear
tip), both ordered with x increasing, so the contact chains' normals point up (``contact.kernels``). The
nodes lie on the leaf's *free* mid-line (:func:`leafspring.fem.spring.shapes.free_arcs`), which is its stress-free
reference; where a free leaf would overlap the one it lies on (an upper leaf with more camber than its
neighbour: the "nip"), it is lifted until it just touches. Bolting the centre (``fem.rig.bolting``) then moves
every leaf's clamp edges to the stack the clamp holds (:func:`leafspring.fem.spring.shapes.stack_arcs`), given
here as ``clamp_targets``.

Supports act on leaf 1's tip nodes or, with eyes (``eye_diameter`` > 0), on an eye-centre node joined to
the tip by a rigid-like offset element (length (eye_diameter + h_tip)/2 along the tip's upward normal; a
steel section as thick as that length). Roller: uy fixed; pin: ux, uy fixed; shackle: a link element of
``shackle_length`` from a fixed frame node to the support node, free angle ``shackle_angle`` from the
vertical with the frame pin above and outboard (the link carries the upward support force in tension and
turns about the frame pin, so the support moves on that circle). The link is axially as stiff as leaf 1's
tip section and nearly without bending stiffness (``LINK_BENDING``), a pin-ended rod.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from leafspring.fem.spring import SpringSpec
from leafspring.fem.spring.shapes import free_arcs, ref_index, stack_arcs

from .mesh import DEFAULT_ELEMENT_SIZE, GAUSS_POINTS, SHEAR_COEFFICIENT, LeafMesh

LINK_BENDING = 1e-8  # link EI = LINK_BENDING x EA L^2: its bending stiffness 3 EI / L^3 is 3e-8 of its axial one
# clamp_x = "free": the frame (pin and shackle frame pins) translates horizontally as one body, the equivalent of a
# clamp free in x (the supports then carry no net horizontal force). The frame is a pin-ended link between the two
# frame points, FRAME_STIFFNESS x leaf 1's tip EA (far stiffer than any horizontal path through the spring) and
# FRAME_DENSITY x its mass per length (light: it adds ~1 kg of horizontal inertia; its axial mode stays far
# above the mesh's fastest, so it does not set the step)
FRAME_STIFFNESS = 300.0
FRAME_DENSITY = 0.1
FRAME_BENDING = 1e-14  # its EI = FRAME_BENDING x EA L^2: pin-ended (at LINK_BENDING the stiff, long frame link
#                        would still hold a pinned eye's rotation with a tenth of a leaf tip's bending stiffness)
POLYMER_POISSON = 0.45  # Poisson ratio of a polymer liner (nylon/PU 0.4-0.49): tangential stiffness G A / t


def _free_clamp_frame(spec, X, conn, props, leaf_e, fixed, frame):
    """``[supports] clamp_x = "free"``: release the x of the frame points (a pin's support node, a shackle's frame
    pin) and, with two of them, tie them by the frame link (see FRAME_STIFFNESS)."""
    from leafspring.fem.spring import SpringFileError

    pts = [n for n in frame if n is not None]
    if not pts:
        raise SpringFileError(f"{spec.source}: supports.clamp_x: \"free\" with rollers at both ends leaves nothing "
                              f"to locate the spring horizontally; use a pin or a shackle at one end, or "
                              f"clamp_x = \"held\"")
    for n in pts:
        fixed.remove(3 * n)
    if len(pts) == 2:
        a, b = pts
        L = float(np.hypot(*(np.asarray(X[b]) - np.asarray(X[a]))))
        lf0 = spec.leaves[0]
        ht, bt = float(lf0.tip_thickness), spec.width
        EA = FRAME_STIFFNESS * spec.youngs_modulus * bt * ht
        rA = FRAME_DENSITY * spec.density * bt * ht
        conn.append((a, b))
        props.append((ht, EA, FRAME_BENDING * EA * L * L, FRAME_BENDING * EA, rA, rA * ht**2 / 12.0))
        leaf_e.append(-1)


@dataclass(frozen=True)
class FullMeshInfo:
    """What the whole-spring mesh adds to :class:`~leafspring.fem.assembly.mesh.LeafMesh` (SI units).

    halves : tuple per leaf of (front node ids, rear node ids), each ordered with x increasing
    s_node : (n,) signed arc position of each leaf node from the spring centre [m] (nan for eye/link nodes)
    normals : (n, 2) free-state upward unit normals of the nodes
    clamp_targets : (n_clamp, 3) displacement (ux, uy, theta) [m, m, rad] that takes each clamp-edge node
        from its free position to the bolted stack (same order as ``LeafMesh.clamp_nodes``)
    lift : (n_leaves,) vertical shift [m] applied to each free leaf so it does not overlap its neighbour
    support_fixed : int array of DOFs held by the supports (rollers, pins, shackle frame pins)
    interfaces : tuple of (lower leaf, upper leaf) pairs in contact (leaf k on the one below it)
    support_nodes : (2,) nodes the front and rear supports act on
    pad : (n,) liner pad thickness under each node [m] (0 off the liners)
    on_liner : (n,) bool, the node carries a liner pad (its thickness may be 0: a zero free gap)
    """

    halves: tuple
    s_node: np.ndarray
    normals: np.ndarray
    clamp_targets: np.ndarray
    lift: np.ndarray
    support_fixed: np.ndarray
    interfaces: tuple
    support_nodes: np.ndarray
    pad: np.ndarray
    on_liner: np.ndarray


def interfaces(spec: SpringSpec) -> tuple:
    """(lower, upper) leaf pairs in contact: each graduated/helper leaf on the one below, each rebound leaf
    under the one above it."""
    out = []
    for k in range(1, spec.n_leaves):
        j = ref_index(spec, k)
        out.append((k, j) if spec.leaves[k].kind == "rebound" else (j, k))
    return tuple(out)


def _stations(lo, hi, keys, h):
    """Stations from lo to hi including ``keys`` inside, spaced <= h."""
    pts = sorted({lo, hi, *[x for x in keys if lo < x < hi]})
    st = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(1, int(math.ceil((b - a) / h - 1e-9)))
        st.extend(np.linspace(a, b, n + 1)[1:].tolist())
    return np.array(st)


def leaf_halves_stations(spec: SpringSpec, k: int, h: float):
    """Signed arc stations of leaf k: (front: tip -> clamp edge, rear: clamp edge -> tip) [m]."""
    lf = spec.leaves[k]
    a, b = lf.half_lengths
    c = 0.5 * spec.clamp_length
    keys_f, keys_r = [], []
    if lf.liner_length > 0:
        keys_f.append(-a + lf.liner_length)
        keys_r.append(b - lf.liner_length)
    return _stations(-a, -c, keys_f, h), _stations(c, b, keys_r, h)


def liner_pad_thickness(spec: SpringSpec, k: int, s) -> np.ndarray:
    """Thickness [m] of leaf k's liner pad at signed stations ``s``: ``liner_thickness`` if given, else the
    free-state radial gap to the leaf below in the bolted stack (zero gap there, as in the reference spring):
    (h0_j + h0_k)/2 - (h_k(s) + h_j(s'))/2, s' = s R_j / R_k the same angle on leaf j."""
    lf = spec.leaves[k]
    s = np.asarray(s, dtype=float)
    if lf.liner_thickness is not None:
        return np.full_like(s, lf.liner_thickness)
    j = ref_index(spec, k)
    arcs = stack_arcs(spec)
    kj, kk = arcs[j].kappa, arcs[k].kappa
    s_low = s if kk == 0.0 else s * kk / kj
    h0j, h0k = float(spec.leaf_thickness(j, 0.0)), float(spec.leaf_thickness(k, 0.0))
    return 0.5 * (h0j + h0k) - 0.5 * (spec.leaf_thickness(k, s) + spec.leaf_thickness(j, s_low))


def _section(spec, k, s0, s1, bonded_liners, gx, gw):
    """Compliance-averaged section properties of leaf k's element between stations s0 < s1."""
    E, G = spec.youngs_modulus, spec.youngs_modulus / (2.0 * (1.0 + spec.poisson_ratio))
    lf = spec.leaves[k]
    sg = 0.5 * (s0 + s1) + 0.5 * (s1 - s0) * gx
    hg = spec.leaf_thickness(k, sg)
    bg = spec.leaf_width(k, sg)
    if bonded_liners and lf.liner_length > 0 and lf.liner_modulus is None:
        a, b = lf.half_lengths
        under = (sg <= -a + lf.liner_length + 1e-12) | (sg >= b - lf.liner_length - 1e-12)
        hg = hg + np.where(under, liner_pad_thickness(spec, k, sg), 0.0)
    w = 0.5 * gw
    inv_bh3 = float(np.sum(w / (bg * hg**3)))
    inv_bh = float(np.sum(w / (bg * hg)))
    th = (float(np.sum(w / hg**3)) ** -1) ** (1.0 / 3.0)
    rho = spec.density
    return (th, E / inv_bh, E / 12.0 / inv_bh3, SHEAR_COEFFICIENT * G / inv_bh,
            rho * float(np.sum(w * bg * hg)), rho * float(np.sum(w * bg * hg**3)) / 12.0)


def _under_liner(lf, s):
    """True at the stations ``s`` of leaf ``lf`` that lie under its tip liners."""
    if not lf.liner_length > 0:
        return np.zeros(len(s), bool)
    a, b = lf.half_lengths
    return (s <= -a + lf.liner_length + 1e-9) | (s >= b - lf.liner_length - 1e-9)


def _pad_nodes(spec, k, stations, h):
    """Pad thickness [m] at leaf k's nodes (two pieces), 0 off the liner.

    ``liner_thickness`` if given; else, as in the half model, the distance along the node's normal from its
    bottom face to the *discrete* top surface of the leaf below in the bolted stack (chords between that
    leaf's nodes), so the pad closes the stack's gap exactly at the nodes: zero gap, zero pressure."""
    lf = spec.leaves[k]
    out = []
    stack = stack_arcs(spec)
    j = ref_index(spec, k)
    for side, s in enumerate(stations):
        under = _under_liner(lf, s)
        t = np.zeros(len(s))
        if lf.liner_thickness is not None:
            t[under] = lf.liner_thickness
        elif under.any():
            sl = leaf_halves_stations(spec, j, h)[side]
            Pl, Nl = stack[j].point(sl)
            top = Pl + 0.5 * spec.leaf_thickness(j, sl)[:, None] * Nl
            Pu, Nu = stack[k].point(s)
            hu = spec.leaf_thickness(k, s)
            for i in np.flatnonzero(under):
                x0, n = Pu[i] - 0.5 * hu[i] * Nu[i], Nu[i]
                for p, q in zip(top[:-1], top[1:]):
                    d = q - p
                    M = np.array([[-n[0], -d[0]], [-n[1], -d[1]]])
                    try:
                        tt, u = np.linalg.solve(M, p - x0)
                    except np.linalg.LinAlgError:
                        continue
                    if -1e-12 <= u <= 1 + 1e-12:
                        t[i] = tt
                        break
                else:
                    raise ValueError(f"liner of leaf {k + 1}: no lower-leaf surface below station {s[i]:.4g} m")
        out.append(t)
    return out


def _place(spec, h):
    """Free node positions, normals, stations and pad thicknesses of every leaf piece, lifted so no leaf
    overlaps the one it lies on. Returns (pieces, lift) with pieces[k] = [(s, P, N, pad)] x (front, rear)."""
    arcs = free_arcs(spec)
    pieces = []
    for k in range(spec.n_leaves):
        st = leaf_halves_stations(spec, k, h)
        pads = _pad_nodes(spec, k, st, h) if k > 0 else [np.zeros(len(x)) for x in st]
        pieces.append([(s, *arcs[k].point(s), t) for s, t in zip(st, pads)])
    lift = np.zeros(spec.n_leaves)
    for lower, upper in interfaces(spec):  # bottom-up for the graduated stack, top-down for rebound leaves
        moving = upper if spec.leaves[upper].kind != "rebound" else lower
        gap = np.inf
        for (sl, Pl, Nl, _), (su, Pu, Nu, tu) in zip(pieces[lower], pieces[upper]):
            top = Pl + 0.5 * spec.leaf_thickness(lower, sl)[:, None] * Nl
            bot = Pu - (0.5 * spec.leaf_thickness(upper, su) + tu)[:, None] * Nu
            inside = (bot[:, 0] >= top[0, 0]) & (bot[:, 0] <= top[-1, 0])
            if inside.any():
                g = bot[inside, 1] - np.interp(bot[inside, 0], top[:, 0], top[:, 1])
                gap = min(gap, float(g.min()))
        if gap < 0.0:
            dy = -gap if moving == upper else gap
            lift[moving] += dy
            pieces[moving] = [(s, P + np.array([0.0, dy]), N, t) for s, P, N, t in pieces[moving]]
    return pieces, lift


def _tangent_angle(N):
    """Angle [rad] of the tangent (t = (n_y, -n_x)) of unit normals N."""
    return np.arctan2(-N[..., 0], N[..., 1])


def build_full_mesh(spec: SpringSpec, element_size: float | None = None, *, bonded_liners: bool = True) -> LeafMesh:
    """Mesh the whole spring (module docstring); ``LeafMesh.full`` holds the whole-spring data."""
    h = DEFAULT_ELEMENT_SIZE if element_size is None else float(element_size)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"element_size = {element_size!r} must be a positive length in metres (e.g. 0.01)")
    shortest = min(min(lf.half_lengths) for lf in spec.leaves) - 0.5 * spec.clamp_length
    if h > shortest:
        raise ValueError(f"element_size = {h} m is longer than the shortest half-leaf outside the clamp "
                         f"({shortest:.4g} m); use a smaller size, e.g. {shortest / 10:.3g}")
    gx, gw = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    pieces, lift = _place(spec, h)
    stack = stack_arcs(spec)
    X, S, NN, hn, sft, leaf_n, pad, on_liner = [], [], [], [], [], [], [], []
    conn, props, leaf_e = [], [], []
    halves, clamp_nodes, targets, leaf_nodes = [], [], [], []
    for k in range(spec.n_leaves):
        a, b = spec.leaves[k].half_lengths
        ids_k = []
        for side, (s, P, N, t) in enumerate(pieces[k]):
            first = len(X)
            ids = np.arange(first, first + len(s))
            X.extend(P.tolist()), S.extend(s.tolist()), NN.extend(N.tolist()), pad.extend(t.tolist())
            on_liner.extend(_under_liner(spec.leaves[k], s).tolist() if k > 0 else [False] * len(s))
            hn.extend(spec.leaf_thickness(k, s).tolist())
            sft.extend(np.where(s < 0, s + a, b - s).tolist())
            leaf_n.extend([k] * len(s))
            for e in range(len(s) - 1):
                conn.append((first + e, first + e + 1))
                props.append(_section(spec, k, s[e], s[e + 1], bonded_liners, gx, gw))
                leaf_e.append(k)
            edge = ids[-1] if side == 0 else ids[0]
            s_edge = s[-1] if side == 0 else s[0]
            Pt, Nt = stack[k].point(np.array([s_edge]))
            j = edge - first
            d = Pt[0] - P[j]
            dth = float(_tangent_angle(Nt[0]) - _tangent_angle(N[j]))
            clamp_nodes.append(edge)
            targets.append((d[0], d[1], dth))
            ids_k.append(ids)
        halves.append(tuple(ids_k))
        leaf_nodes.append(np.concatenate(ids_k))
    # eyes and supports on leaf 1's tips
    support_nodes, fixed, frame = [], [], []
    E = spec.youngs_modulus
    G = E / (2.0 * (1.0 + spec.poisson_ratio))
    lf0 = spec.leaves[0]
    for side, end in enumerate(("front", "rear")):
        tip = int(halves[0][0][0] if side == 0 else halves[0][1][-1])
        node = tip
        if lf0.eye_diameter > 0:
            s_tip = S[tip]
            ht = float(spec.leaf_thickness(0, s_tip))
            bt = float(spec.leaf_width(0, s_tip))
            r = 0.5 * (lf0.eye_diameter + ht)
            node = len(X)
            X.append((np.array(X[tip]) + r * np.array(NN[tip])).tolist())
            S.append(math.nan), NN.append(NN[tip]), hn.append(ht), sft.append(0.0), leaf_n.append(0), pad.append(0.0)
            on_liner.append(False)
            # the rolled eye as a rigid-like offset: a steel section as thick as the offset is long; mass of
            # the ring (pi (D + h) h b rho) spread over the offset
            he = 2.0 * r
            m_ring = math.pi * (lf0.eye_diameter + ht) * ht * bt * spec.density
            conn.append((tip, node) if side == 1 else (node, tip))
            props.append((he, E * bt * he, E * bt * he**3 / 12.0, SHEAR_COEFFICIENT * G * bt * he,
                          m_ring / r, m_ring / r * he**2 / 12.0))
            leaf_e.append(0)
        kind = spec.support_front if side == 0 else spec.support_rear
        if kind == "roller":
            fixed.append(3 * node + 1)
        elif kind == "pin":
            fixed.extend([3 * node, 3 * node + 1])
        else:  # shackle: frame pin above and outboard of the support node
            L = spec.shackle_length
            ang = math.radians(spec.shackle_angle)
            out = -1.0 if side == 0 else 1.0
            pin = len(X)
            X.append([X[node][0] + out * L * math.sin(ang), X[node][1] + L * math.cos(ang)])
            S.append(math.nan), NN.append([0.0, 1.0]), hn.append(float(lf0.tip_thickness)), sft.append(0.0)
            leaf_n.append(-1), pad.append(0.0), on_liner.append(False)
            fixed.extend([3 * pin, 3 * pin + 1, 3 * pin + 2])
            ht, bt = float(lf0.tip_thickness), spec.width
            EA = E * bt * ht
            conn.append((pin, node) if side == 0 else (node, pin))
            rA = spec.density * bt * ht
            # bending and shear both nearly nil: with a stiff shear term the one-point Timoshenko element
            # would tie the support node's rotation to the link's sway (mean rotation = chord rotation)
            props.append((ht, EA, LINK_BENDING * EA * L * L, LINK_BENDING * EA, rA, rA * ht**2 / 12.0))
            leaf_e.append(-1)
        support_nodes.append(node)
        frame.append(None if kind == "roller" else (node if kind == "pin" else pin))
    if spec.clamp_x == "free":
        _free_clamp_frame(spec, X, conn, props, leaf_e, fixed, frame)
    for k in range(1, spec.n_leaves):
        lf = spec.leaves[k]
        ids = leaf_nodes[k]
        if lf.liner_modulus is not None and np.any(np.asarray(on_liner)[ids] & (np.asarray(pad)[ids] <= 0.0)):
            from leafspring.fem.spring import SpringFileError

            raise SpringFileError(f"{spec.source}: leaf[{k + 1}].liner_thickness: missing, and the free gap its "
                                  f"polymer liner would fill is zero (leaves touching at the tips); give "
                                  f"liner_thickness > 0 [m]")
    X = np.asarray(X, dtype=float)
    P = np.asarray(props, dtype=float)
    clamp_mass = sum(spec.density * float(spec.leaf_width(k, 0.0)) * float(spec.leaf_thickness(k, 0.0))
                     * spec.clamp_length for k in range(spec.n_leaves))
    info = FullMeshInfo(halves=tuple(halves), s_node=np.asarray(S), normals=np.asarray(NN, dtype=float),
                        clamp_targets=np.asarray(targets, dtype=float), lift=lift,
                        support_fixed=np.asarray(sorted(fixed), dtype=np.int64), interfaces=interfaces(spec),
                        support_nodes=np.asarray(support_nodes, dtype=np.int64), pad=np.asarray(pad),
                        on_liner=np.asarray(on_liner, dtype=bool))
    return LeafMesh(
        X0=X, conn=np.asarray(conn, dtype=np.int64), thickness=P[:, 0], EA=P[:, 1], EI=P[:, 2], GAs=P[:, 3],
        rhoA=P[:, 4], rhoI=P[:, 5], leaf_of_elem=np.asarray(leaf_e, dtype=np.int64),
        leaf_of_node=np.asarray(leaf_n, dtype=np.int64), s_from_tip_node=np.asarray(sft),
        node_thickness=np.asarray(hn), clamp_nodes=np.asarray(clamp_nodes, dtype=np.int64),
        roller_nodes=np.asarray(support_nodes, dtype=np.int64), leaf_nodes=tuple(leaf_nodes),
        clamp_mass=float(clamp_mass), element_size=h, symmetry_factor=1.0, full=info)
