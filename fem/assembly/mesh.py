"""The 2-D beam mesh of a leaf spring (half model) and its meshio export.

Geometry (see the spring file's comments): leaf 1's mid-line is a circular arc of
arc length ``length`` whose centre rises ``camber`` above its tips; leaf k+1's arc
is concentric with leaf k's, its radius larger by (h0_k + h0_k+1)/2, so
neighbours touch at the centre. Thickness: h0 inside the clamp, h0*sqrt(s/l)
clipped at the tip thickness outside it (s = arc distance from the tip).

The rig load and the spring are symmetric about x = 0 and the centre lies inside
the rigid clamp, so only the half x >= 0 is meshed: each leaf from its clamp edge
(a node whose motion is prescribed, the clamp's) to its tip. Forces of the half
model are doubled by the rig protocols. Leaf 1's tip node sits on a roller
(vertical displacement fixed, horizontal and rotation free).

Contact surfaces are offsets of the beam nodes: the top surface of leaf k
(master chain) and the bottom surface of leaf k+1 (slave points). Under a liner
the slave point is the liner's bottom face, which in the free state lies exactly
on leaf k's (discretised) top surface: zero gap, zero pressure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from leafspring.fem.spring import SpringSpec

DEFAULT_ELEMENT_SIZE = 0.020  # [m] single-leaf static stiffness error 0.06 % (< 1 %, tests/test_fem_core.py)
GAUSS_POINTS = 5  # Gauss-Legendre points per element for section properties and mass
SHEAR_COEFFICIENT = 5.0 / 6.0  # Timoshenko shear coefficient of a rectangular section


@dataclass(frozen=True)
class LeafMesh:
    """Nodes and elements of a spring's half model (all SI).

    Attributes
    ----------
    X0 : ndarray, shape (n_nodes, 2), [m]      initial node positions
    conn : ndarray, shape (n_elem, 2), int     element node indices
    thickness : ndarray, shape (n_elem,), [m]  equivalent element thickness
    EA, EI, GAs : ndarray, shape (n_elem,)     axial [N], bending [N m^2], shear kGA [N] rigidities
    rhoA, rhoI : ndarray, shape (n_elem,)      mass per length [kg/m], rotary inertia per length [kg m]
    leaf_of_elem, leaf_of_node : int arrays    0-based leaf index
    s_from_tip_node : ndarray, shape (n_nodes,), [m]
    clamp_nodes : int array, one per leaf      clamp-edge nodes (motion prescribed)
    roller_nodes : int array                   leaf 1's tip node (uy fixed)
    leaf_nodes : tuple of int arrays           nodes of each leaf, clamp edge to tip
    clamp_mass : float [kg]                    mass of the half-spring inside the clamp (moves with it)
    symmetry_factor : float                    2 (half model: forces doubled) or 1 (whole spring)
    full : FullMeshInfo or None                whole-spring data (``fem.assembly.fullmesh``), None for the half model
    """

    X0: np.ndarray
    conn: np.ndarray
    thickness: np.ndarray
    EA: np.ndarray
    EI: np.ndarray
    GAs: np.ndarray
    rhoA: np.ndarray
    rhoI: np.ndarray
    leaf_of_elem: np.ndarray
    leaf_of_node: np.ndarray
    s_from_tip_node: np.ndarray
    node_thickness: np.ndarray
    clamp_nodes: np.ndarray
    roller_nodes: np.ndarray
    leaf_nodes: tuple
    clamp_mass: float
    element_size: float
    radii: tuple = field(default=())
    arc_centre_y: float = 0.0
    symmetry_factor: float = 2.0  # full-spring force / model force: 2 for this half model, 1 for a whole spring
    full: object = None  # fem.assembly.fullmesh.FullMeshInfo of a whole-spring mesh (None: the half model)

    @property
    def n_nodes(self) -> int:
        return len(self.X0)

    @property
    def n_elem(self) -> int:
        return len(self.conn)

    @property
    def l0(self) -> np.ndarray:
        d = self.X0[self.conn[:, 1]] - self.X0[self.conn[:, 0]]
        return np.hypot(d[:, 0], d[:, 1])


def _brentq(f, xa, xb, xtol=2e-12, rtol=4 * 2.220446049250313e-16, maxiter=100):
    """Brent's root of ``f`` bracketed by [xa, xb]: scipy.optimize.brentq's algorithm and defaults, step for step
    (its C code, scipy/optimize/Zeros/brentq.c, in Python), so the same root to the last bit.

    Here rather than imported: this module is imported by every rig command, and importing scipy.optimize alone
    is about 0.4 s of a static test's start. ``tests/test_fem_core.py`` checks it against scipy's, bit for bit.
    """
    xpre, xcur = float(xa), float(xb)
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = float(f(xpre)), float(f(xcur))
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError(f"f({xa}) and f({xb}) have the same sign: no root bracketed")
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # good short step
                spre, scur = scur, stry
            else:  # bisect
                spre = scur = sbis
        else:  # bisect
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = float(f(xcur))
    raise RuntimeError(f"no convergence in {maxiter} iterations")


def arc_geometry(spec: SpringSpec):
    """Radii of the leaves' mid-line arcs and the y of their common centre.

    Returns ``(radii, yc)``; ``radii`` is None for a flat spring (camber 0).
    Leaf 1: R*alpha = L/2, R*(1 - cos alpha) = camber, tips at y = 0.
    """
    if spec.camber == 0.0:
        return None, 0.0
    half = 0.5 * spec.leaves[0].length
    c = spec.camber
    alpha = _brentq(lambda a: half * (1.0 - math.cos(a)) / a - c, 1e-9, math.pi / 2)  # f rises monotonically up to pi/2 (half circle)
    R1 = half / alpha
    radii = [R1]
    for k in range(1, spec.n_leaves):
        radii.append(radii[-1] + 0.5 * (spec.leaves[k - 1].center_thickness + spec.leaves[k].center_thickness))
    return tuple(radii), c - R1


def _midline(spec, k, s, radii, yc):
    """Mid-line point and outward (upward) unit normal of leaf k at arc length s from the centre."""
    s = np.asarray(s, dtype=float)
    if radii is None:
        y0 = sum(0.5 * (spec.leaves[j - 1].center_thickness + spec.leaves[j].center_thickness) for j in range(1, k + 1))
        P = np.stack([s, np.full_like(s, y0)], axis=-1)
        N = np.stack([np.zeros_like(s), np.ones_like(s)], axis=-1)
        return P, N
    R = radii[k]
    phi = s / R
    N = np.stack([np.sin(phi), np.cos(phi)], axis=-1)
    P = np.stack([R * np.sin(phi), yc + R * np.cos(phi)], axis=-1)
    return P, N


def _breakpoints(spec, k, h):
    """Arc stations (from the centre) of leaf k: clamp edge, tip, liner end, spaced <= h.

    The thickness clip point is not a station: the Gauss averages of the section properties carry the kink
    of h(s) inside an element, and a station there would make a short element that sets the time step.
    """
    lf = spec.leaves[k]
    a, b = 0.5 * spec.clamp_length, 0.5 * lf.length
    keys = {a, b}
    if lf.liner_length > 0:
        keys.add(b - lf.liner_length)
    keys = sorted(keys)
    stations = [keys[0]]
    for lo, hi in zip(keys[:-1], keys[1:]):
        n = max(1, int(math.ceil((hi - lo) / h - 1e-9)))
        stations.extend(np.linspace(lo, hi, n + 1)[1:].tolist())
    return np.array(stations)


def liner_thickness(spec: SpringSpec, k: int, s_centre):
    """Thickness [m] of leaf k's tip liner pad at arc station ``s_centre`` of leaf k (from the centre).

    The pad fills, in the free state, the radial gap between leaf k's bottom surface and leaf k-1's top
    surface (spring file: zero gap, zero pressure). The arcs are concentric with radii differing by
    (h0_{k-1} + h0_k)/2, so along the radius through the station
    ``t = (h0_{k-1} + h0_k)/2 - (h_k(s) + h_{k-1}(s'))/2`` with ``s' = s R_{k-1}/R_k`` the same angle on
    leaf k-1 (``s' = s`` for a flat spring).
    """
    radii, _ = arc_geometry(spec)
    s = np.asarray(s_centre, dtype=float)
    s_low = s if radii is None else s * radii[k - 1] / radii[k]
    up, lo = spec.leaves[k], spec.leaves[k - 1]
    h_up = spec.thickness(k, 0.5 * up.length - s)
    h_lo = spec.thickness(k - 1, 0.5 * lo.length - s_low)
    return 0.5 * (up.center_thickness + lo.center_thickness) - 0.5 * (h_up + h_lo)


def build_mesh(spec: SpringSpec, element_size: float | None = None, *, bonded_liners: bool = True) -> LeafMesh:
    """Mesh the half spring with elements no longer than ``element_size`` [m] (default 20 mm).

    Section properties per element are Gauss averages over the element: the
    bending rigidity is the compliance average EI_e = 1 / mean(1/EI), the same for
    the shear rigidity; mass and rotary inertia are integrated exactly enough.

    ``bonded_liners``: a steel liner pad is part of the leaf that carries it (spring file: the pad under
    each tip of leaf k+1). Over the liner length the section is then the leaf and its pad as one steel
    rectangle of thickness h + t (:func:`liner_thickness`): a 10 mm tip with a 17 mm pad is about 20 times
    stiffer in bending than the bare tip. That tip zone carries the moment of the interleaf friction force
    about the leaf, so it sets how much a stuck liner couples the leaves (the stuck stiffness after a
    reversal and the micro-slip loop; issue 10). The composite's centroid lies t/2 below the leaf's
    mid-line, where the nodes are; the axial-bending coupling of that offset is left out (the zone is
    nearly rigid in bending; against the CalculiX continuum, which has it, the stuck stiffness after a
    reversal agrees within 1.6 %: benchmarks/results/accuracy_loops.md). ``False``: the bare
    leaf, the pad only a rigid offset of the contact points (the model before issue 10).
    """
    h = DEFAULT_ELEMENT_SIZE if element_size is None else float(element_size)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"element_size = {element_size!r} must be a positive length in metres (e.g. 0.01)")
    shortest = min(spec.half_free_length(k) for k in range(spec.n_leaves))
    if h > shortest:
        raise ValueError(f"element_size = {h} m is longer than the shortest half-leaf outside the clamp "
                         f"({shortest:.4g} m); use a smaller size, e.g. {shortest / 10:.3g}")
    radii, yc = arc_geometry(spec)
    E, G = spec.youngs_modulus, spec.youngs_modulus / (2.0 * (1.0 + spec.poisson_ratio))
    b, rho = spec.width, spec.density
    gx, gw = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    X, conn, th, EA, EI, GA, rA, rI, leaf_e, leaf_n, sft, hn = ([] for _ in range(12))
    clamp_nodes, leaf_nodes = [], []
    for k in range(spec.n_leaves):
        st = _breakpoints(spec, k, h)
        P, _ = _midline(spec, k, st, radii, yc)
        first = len(X)
        X.extend(P.tolist())
        half_len = 0.5 * spec.leaves[k].length
        sft.extend((half_len - st).tolist())
        hn.extend(spec.thickness(k, half_len - st).tolist())
        leaf_n.extend([k] * len(st))
        ids = np.arange(first, first + len(st))
        leaf_nodes.append(ids)
        clamp_nodes.append(first)
        for e in range(len(st) - 1):
            s0, s1 = st[e], st[e + 1]
            sg = 0.5 * (s0 + s1) + 0.5 * (s1 - s0) * gx
            hg = spec.thickness(k, half_len - sg)
            lf = spec.leaves[k]
            if bonded_liners and k >= 1 and lf.liner_length > 0:
                under_liner = half_len - sg <= lf.liner_length + 1e-12
                hg = hg + np.where(under_liner, liner_thickness(spec, k, sg), 0.0)
            w = 0.5 * gw  # weights of the mean over the element
            inv_h3 = float(np.sum(w / hg**3))
            inv_h = float(np.sum(w / hg))
            mean_h = float(np.sum(w * hg))
            mean_h3 = float(np.sum(w * hg**3))
            conn.append((first + e, first + e + 1))
            th.append((1.0 / inv_h3) ** (1.0 / 3.0))
            EI.append(E * b / 12.0 / inv_h3)
            EA.append(E * b / inv_h)
            GA.append(SHEAR_COEFFICIENT * G * b / inv_h)
            rA.append(rho * b * mean_h)
            rI.append(rho * b * mean_h3 / 12.0)
            leaf_e.append(k)
    X = np.asarray(X, dtype=float)
    conn = np.asarray(conn, dtype=np.int64)
    # mass inside the clamp (half spring): moves rigidly with the actuator
    clamp_mass = sum(rho * b * spec.leaves[k].center_thickness * 0.5 * spec.clamp_length for k in range(spec.n_leaves))
    return LeafMesh(
        X0=X, conn=conn, thickness=np.asarray(th), EA=np.asarray(EA), EI=np.asarray(EI), GAs=np.asarray(GA),
        rhoA=np.asarray(rA), rhoI=np.asarray(rI), leaf_of_elem=np.asarray(leaf_e, dtype=np.int64),
        leaf_of_node=np.asarray(leaf_n, dtype=np.int64), s_from_tip_node=np.asarray(sft),
        node_thickness=np.asarray(hn), clamp_nodes=np.asarray(clamp_nodes, dtype=np.int64),
        roller_nodes=np.asarray([leaf_nodes[0][-1]], dtype=np.int64), leaf_nodes=tuple(leaf_nodes),
        clamp_mass=float(clamp_mass), element_size=h, radii=radii or (), arc_centre_y=yc)


def node_normals(mesh: LeafMesh) -> np.ndarray:
    """Unit normals (upward, radial for cambered leaves) at the nodes in the free state, shape (n, 2)."""
    if mesh.full is not None:
        return mesh.full.normals.copy()
    N = np.zeros_like(mesh.X0)
    if mesh.radii:
        d = mesh.X0 - np.array([0.0, mesh.arc_centre_y])
        N = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    else:
        N[:, 1] = 1.0
    return N


def write_mesh(mesh: LeafMesh, path, displacements=None) -> Path:
    """Write the mesh (optionally displaced) as VTU or XDMF (by suffix) with thickness and leaf id cell data.

    The full spring is written (the half model mirrored about x = 0) so it looks like the part in ParaView.
    """
    import meshio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pts, cells, thick, leaf = full_geometry(mesh, displacements)
    m = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("line", cells)],
                    cell_data={"thickness": [thick], "leaf": [leaf]})
    fmt = "xdmf" if path.suffix == ".xdmf" else "vtu"
    if fmt == "vtu":
        tmp = path.with_name(f".{path.stem}.tmp.vtu")
        meshio.write(tmp, m, file_format="vtu")
        tmp.replace(path)
    else:
        write_xdmf_atomic(path, lambda p: meshio.write(p, m, file_format="xdmf"))
    return path


def write_xdmf_atomic(path, write):
    """Run ``write(tmp_path)`` in a private folder beside ``path``, then move the .xdmf and its .h5 into place.

    The XDMF file names its HDF5 file, so both are written under their final names first; meshio's
    time-series writer puts the HDF5 file in the working directory, hence the chdir.
    """
    import contextlib
    import shutil
    import tempfile

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.stem}.", dir=path.parent))
    try:
        with contextlib.chdir(tmpdir):
            write(path.name)
        for f in tmpdir.iterdir():
            f.replace(path.parent / f.name)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def full_geometry(mesh: LeafMesh, q=None):
    """Mirror the half model about x = 0: points (2n, 2), line cells, thickness, leaf id.

    A whole-spring mesh is written as it is, with each leaf's two clamp-edge nodes joined."""
    X = mesh.X0.copy()
    if q is not None:
        X = X + np.asarray(q).reshape(-1, 3)[:, :2]
    if mesh.full is not None:
        cl = mesh.clamp_nodes.reshape(-1, 2)
        cells = np.vstack([mesh.conn, cl])
        thick = np.concatenate([mesh.thickness, mesh.node_thickness[cl[:, 0]]])
        leaf = np.concatenate([mesh.leaf_of_elem, mesh.leaf_of_node[cl[:, 0]]]) + 1
        return X, cells, thick, leaf
    mirror = X * np.array([-1.0, 1.0])
    pts = np.vstack([X, mirror])
    n = len(X)
    cells = np.vstack([mesh.conn, mesh.conn + n])
    # close the clamp gap: join each leaf's two clamp-edge nodes
    cells = np.vstack([cells, np.column_stack([mesh.clamp_nodes, mesh.clamp_nodes + n])])
    k = mesh.leaf_of_node[mesh.clamp_nodes]
    h0 = mesh.node_thickness[mesh.clamp_nodes]
    thick = np.concatenate([mesh.thickness, mesh.thickness, h0])
    leaf = np.concatenate([mesh.leaf_of_elem, mesh.leaf_of_elem, k]) + 1
    return pts, cells, thick, leaf
