"""CalculiX deck of a leafspring spring file: 2-D plane stress CPS8R model of the symmetric half spring.

Model (all SI units, the spring file's frame: x along the spring, y up, x >= 0 half):

* each leaf is meshed along its circular-arc mid-line (radii and centre from
  ``leafspring.fem.assembly.mesh.arc_geometry``) from the clamp edge to the tip, with the spring file's
  thickness law ``spec.thickness(k, s_from_tip)`` (h0 at the clamp edge, h0*sqrt(s/l) clipped at the
  tip thickness), symmetric about the mid-line;
* leaf k+1 (k >= 1) carries under its tip a steel liner pad of ``liner_length`` that fills, radially,
  exactly the free-state gap to the top face of leaf k; the pad shares its nodes with the upper leaf
  (bonded);
* the clamp zone is rigid: every node of each leaf's clamp-edge cross-section moves by (0, -d); this
  also carries the symmetry condition; leaf 1's tip mid-line node is on a roller (uy = 0);
* node-to-surface penalty contact with Coulomb friction between each leaf's top face (master) and the
  next leaf's lower face and liner pad (slave);
* plane stress with a THIN out-of-plane element thickness (``THICKNESS`` = 1 mm): CalculiX expands
  plane-stress elements into one brick layer of that thickness, and a layer as wide as the real leaf
  (0.120 m) would behave like a plate (about 9 % stiffer).  Forces are scaled back to the spring's
  width by width / THICKNESS (see ``parse.py``).

Usage as a module: ``write_deck(path, path_points, spec=..., mu=...)`` with ``path_points`` the clamp
displacement d [m, positive down] at step times 1, 2, ... (one increment per point).

Full-spring model (issue-16 spring files: per-leaf free cambers, eyes, pin / shackle / roller supports,
asymmetric halves, profile tables): ``write_full_deck(path, path_points, read_full_spring(file))``, both
halves meshed, an assembly step before the rig test; see the second half of this file and README.md.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from leafspring.fem.assembly.mesh import arc_geometry
from leafspring.fem.spring import SpringSpec, load_spring

THICKNESS = 1.0e-3  # [m] out-of-plane element thickness in *SOLID SECTION (forces scale by width / THICKNESS)


@dataclass(frozen=True)
class MeshOptions:
    """Element sizes [m] and element counts of the structured mesh."""

    h_along: float = 10e-3  # element length along the leaves away from the liners
    h_fine: float = 2.0e-3  # element length near the liner edges (both leaves of a contact pair)
    fine_halfwidth: float = 6e-3  # arc half-width of each refined zone around a liner edge
    n_thick: int = 2  # elements through each leaf's thickness (even: a corner node on the mid-line)
    n_pad: int = 2  # elements through each liner pad

    @classmethod
    def uniform(cls, h: float) -> "MeshOptions":
        return cls(h_along=h, h_fine=min(h, 1.25e-3), fine_halfwidth=6e-3, n_thick=4, n_pad=4)


# contact defaults: normal penalty [N/m^3] (pressure per overclosure), stick slope [N/m^3]
CONTACT_K = 1.0e15
STICK_SLOPE = 1.0e15


def _stations(a, b, keys, zones, h, h_fine):
    """Arc stations from a to b [m]: every key point hit exactly, spacing <= h_fine inside zones, <= h elsewhere."""
    pts = sorted({a, b, *[k for k in keys if a < k < b], *[z for lo, hi in zones for z in (lo, hi) if a < z < b]})
    out = [pts[0]]
    for lo, hi in zip(pts[:-1], pts[1:]):
        mid = 0.5 * (lo + hi)
        fine = any(zlo - 1e-12 <= mid <= zhi + 1e-12 for zlo, zhi in zones)
        step = h_fine if fine else h
        n = max(1, int(math.ceil((hi - lo) / step - 1e-9)))
        out.extend(np.linspace(lo, hi, n + 1)[1:].tolist())
    return np.array(out)


def _quad8(g, i0, j0):
    """CPS8R connectivity (corners counter-clockwise, then mid-sides) of the element whose lower-left corner is
    g[i0, j0] in a node grid ``g`` (array or dict indexed [i, j]; corners on even, mid-sides on odd indices)."""
    return (g[i0, j0], g[i0 + 2, j0], g[i0 + 2, j0 + 2], g[i0, j0 + 2],
            g[i0 + 1, j0], g[i0 + 2, j0 + 1], g[i0 + 1, j0 + 2], g[i0, j0 + 1])


def _quad_line(st):
    """Corner stations interleaved with midside stations."""
    q = np.empty(2 * len(st) - 1)
    q[0::2] = st
    q[1::2] = 0.5 * (st[:-1] + st[1:])
    return q


class Mesh:
    """Nodes, CPS8R elements, node sets and contact faces of the half spring."""

    def __init__(self, spec: SpringSpec, opts: MeshOptions = MeshOptions()):
        radii, yc = arc_geometry(spec)
        if radii is None:
            raise ValueError("flat springs (camber 0) are not supported by the CalculiX deck writer")
        self.spec, self.opts, self.radii, self.yc = spec, opts, radii, yc
        self.nodes: list[tuple[float, float]] = []
        self.elements: list[tuple[int, ...]] = []
        self.elsets: dict[str, list[int]] = {}
        self.nsets: dict[str, list[int]] = {"NCLAMP": [], "NROLL": []}
        self.faces: dict[str, list[tuple[int, str]]] = {}
        nl = spec.n_leaves
        a = 0.5 * spec.clamp_length
        # angles of liner edges (on the upper leaf), used to refine both leaves of each pair
        edge_phi = []
        for k in range(1, nl):
            lf = spec.leaves[k]
            if lf.liner_length > 0:
                b = 0.5 * lf.length
                edge_phi.append((k, (b - lf.liner_length) / radii[k], b / radii[k]))
        self.stations = []
        for k in range(nl):
            R, b = radii[k], 0.5 * spec.leaves[k].length
            keys, zones = [], []
            for kk, p0, p1 in edge_phi:
                if kk == k or kk == k + 1:  # leaf carrying the pad, or the leaf it bears on
                    for p in (p0, p1):
                        keys.append(p * R)
                        zones.append((p * R - opts.fine_halfwidth, p * R + opts.fine_halfwidth))
            self.stations.append(_stations(a, b, keys, zones, opts.h_along, opts.h_fine))
        self.grids = []
        for k in range(nl):
            self.grids.append(self._leaf(k))
        for k in range(1, nl):
            if spec.leaves[k].liner_length > 0:
                self._pad(k)
        for k in range(1, nl):
            # slave: lower face of leaf k outside its pad + pad bottom; master: top face of leaf k-1
            self.faces.setdefault(f"SLAVE{k}", [])
            own = [(eid, "S1") for eid, _ in self._bottom_faces[k]] if spec.leaves[k].liner_length <= 0 else self._bottom_faces[k]
            self.faces[f"SLAVE{k}"] = own + self.faces.get(f"PADBOT{k}", [])
            self.faces[f"MASTER{k}"] = self._top_faces[k - 1]

    _bottom_faces: dict
    _top_faces: dict

    def _node(self, x, y):
        self.nodes.append((float(x), float(y)))
        return len(self.nodes)

    def _xy(self, R, phi):
        return R * math.sin(phi), self.yc + R * math.cos(phi)

    def _leaf(self, k):
        spec, o = self.spec, self.opts
        R, b = self.radii[k], 0.5 * spec.leaves[k].length
        s = _quad_line(self.stations[k])
        nt = 2 * o.n_thick
        h = spec.thickness(k, b - s)
        grid = {}
        for i, si in enumerate(s):
            phi = si / R
            for j in range(nt + 1):
                if i % 2 == 1 and j % 2 == 1:
                    continue
                r = R + (j / nt - 0.5) * h[i]
                grid[i, j] = self._node(*self._xy(r, phi))
        self.nsets["NCLAMP"] += [grid[0, j] for j in range(nt + 1)]
        if k == 0:
            self.nsets["NROLL"].append(grid[len(s) - 1, nt // 2])
            self.nsets["NREF"] = [grid[0, nt // 2]]
        els = []
        bottom, top = [], []
        ne = len(self.stations[k]) - 1
        for e in range(ne):
            for t in range(o.n_thick):
                conn = _quad8(grid, 2 * e, 2 * t)
                self.elements.append(conn)
                eid = len(self.elements)
                els.append(eid)
                if t == 0 and e > 0:  # the first element's lower edge starts at the clamped section
                    bottom.append((eid, e))
                if t == o.n_thick - 1:
                    top.append((eid, "S3"))
        self.elsets[f"LEAF{k + 1}"] = els
        self.__dict__.setdefault("_bottom_faces", {})
        self.__dict__.setdefault("_top_faces", {})
        self._bottom_faces[k] = bottom  # (eid, station index), filtered against the pad in _pad
        self._top_faces[k] = top
        return grid

    def _pad(self, k):
        """Liner pad under the tip of leaf k (0-based, k >= 1), bonded to leaf k, bridging to leaf k-1."""
        spec, o = self.spec, self.opts
        lf, lo_leaf = spec.leaves[k], spec.leaves[k - 1]
        R, Rl = self.radii[k], self.radii[k - 1]
        b, bl = 0.5 * lf.length, 0.5 * lo_leaf.length
        st = self.stations[k]
        i_start = int(np.argmin(np.abs(st - (b - lf.liner_length))))
        assert abs(st[i_start] - (b - lf.liner_length)) < 1e-9
        s = _quad_line(st)
        grid = self.grids[k]
        h = spec.thickness(k, b - s)
        npd = 2 * o.n_pad
        pg = {}
        for i in range(2 * i_start, len(s)):
            phi = s[i] / R
            r_top = R - 0.5 * h[i]
            s_low = phi * Rl
            r_bot = Rl + 0.5 * float(spec.thickness(k - 1, bl - s_low))
            for j in range(npd + 1):
                if i % 2 == 1 and j % 2 == 1:
                    continue
                if j == npd:
                    pg[i, j] = grid[i, 0]
                    continue
                r = r_bot + (j / npd) * (r_top - r_bot)
                pg[i, j] = self._node(*self._xy(r, phi))
        els, padbot = [], []
        for e in range(i_start, len(st) - 1):
            for t in range(o.n_pad):
                conn = _quad8(pg, 2 * e, 2 * t)
                self.elements.append(conn)
                eid = len(self.elements)
                els.append(eid)
                if t == 0:
                    padbot.append((eid, "S1"))
        self.elsets[f"PAD{k + 1}"] = els
        self.faces[f"PADBOT{k}"] = padbot
        # the leaf's own lower face is covered by the pad there
        self._bottom_faces[k] = [(eid, "S1") if isinstance(ix, int) and ix < i_start else None
                                 for eid, ix in self._bottom_faces[k]]
        self._bottom_faces[k] = [f for f in self._bottom_faces[k] if f is not None]

    @property
    def n_elements(self):
        return len(self.elements)


def _fmt_ids(ids, per=12):
    ids = list(ids)
    return "\n".join(", ".join(str(i) for i in ids[j:j + per]) for j in range(0, len(ids), per))


def _mesh_lines(m) -> list:
    """Deck lines of a mesh's nodes, CPS8R elements, element sets and node sets (half and full model)."""
    L = ["*NODE"]
    L += [f"{i}, {x:.12e}, {y:.12e}" for i, (x, y) in enumerate(m.nodes, start=1)]
    L.append("*ELEMENT, TYPE=CPS8R, ELSET=EALL")
    L += [f"{i}, " + ", ".join(map(str, c)) for i, c in enumerate(m.elements, start=1)]
    for name, ids in m.elsets.items():
        L += [f"*ELSET, ELSET={name}", _fmt_ids(ids)]
    for name, ids in m.nsets.items():
        L += [f"*NSET, NSET={name}", _fmt_ids(ids)]
    return L


def _surface_lines(m) -> list:
    """Deck lines of a mesh's element-face surfaces (empty ones left out)."""
    L = []
    for name, fl in m.faces.items():
        if fl:
            L.append(f"*SURFACE, NAME={name}, TYPE=ELEMENT")
            L += [f"{e}, {f}" for e, f in fl]
    return L


def _path_lines(d) -> list:
    """Deck lines of the clamp path: amplitude PATH (point i at time i) and time points TP at every path point."""
    pts = [(0.0, 0.0)] + [(float(i), float(v)) for i, v in enumerate(d, start=1)]
    L = ["*AMPLITUDE, NAME=PATH"]
    L += [", ".join(f"{t:.1f}, {v:.9e}" for t, v in pts[j:j + 4]) for j in range(0, len(pts), 4)]
    n = len(d)
    L.append("*TIME POINTS, NAME=TP")
    L += [", ".join(f"{float(i):.1f}" for i in range(j, min(j + 8, n + 1))) for j in range(1, n + 1, 8)]
    return L


def write_deck(path, path_points, spec: SpringSpec | None = None, mu: float | None = None,
               opts: MeshOptions = MeshOptions(), contact_k: float = CONTACT_K,
               stick_slope: float = STICK_SLOPE) -> Mesh:
    """Write a CalculiX input deck to ``path``.

    ``path_points``: clamp displacements d_i [m, positive down] reached at step times i = 1, 2, ...
    (the step starts from d = 0 at time 0; at most one increment per point, cut back where needed;
    output exactly at the points).
    Returns the :class:`Mesh` (element count etc.).
    """
    spec = load_spring(None) if spec is None else spec
    mu = spec.friction if mu is None else float(mu)
    m = Mesh(spec, opts)
    d = np.asarray(path_points, dtype=float)
    L = ["*HEADING", f"leafspring half spring, CPS8R plane stress, mu={mu}, thickness {THICKNESS} m"]
    L += _mesh_lines(m) + _surface_lines(m)
    L += ["*MATERIAL, NAME=STEEL", "*ELASTIC", f"{spec.youngs_modulus:.6e}, {spec.poisson_ratio}",
          "*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL", f"{THICKNESS:.6e}"]
    L += ["*SURFACE INTERACTION, NAME=LEAVES", "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
          f"{contact_k:.6e}, 1.0"]
    if mu > 0:
        L += ["*FRICTION", f"{mu}, {stick_slope:.6e}"]
    for k in range(1, spec.n_leaves):
        L += ["*CONTACT PAIR, INTERACTION=LEAVES, TYPE=NODE TO SURFACE", f"SLAVE{k}, MASTER{k}"]
    # automatic incrementation (a fixed increment diverges at the stick/slip change right after a
    # reversal; there CalculiX cuts the increment back), with every path point a TIME POINT, so that
    # increments end exactly on the path points (reversals included) and output is written only there
    L += _path_lines(d)
    n = len(d)
    L += [f"*STEP, NLGEOM, INC={20 * n + 1000}", "*STATIC", f"1.0, {float(n):.1f}, 1e-5, 1.0",
          "*BOUNDARY, AMPLITUDE=PATH", "NCLAMP, 2, 2, -1.0",
          "*BOUNDARY", "NCLAMP, 1, 1, 0.0", "NROLL, 2, 2, 0.0",
          "*NODE PRINT, NSET=NREF, TIME POINTS=TP", "U",
          "*NODE PRINT, NSET=NCLAMP, TOTALS=ONLY, TIME POINTS=TP", "RF",
          "*NODE PRINT, NSET=NROLL, TOTALS=ONLY, TIME POINTS=TP", "RF",
          "*END STEP"]
    Path(path).write_text("\n".join(L) + "\n")
    return m


# =====================================================================================================
# Full-spring model (issue-16 schema): both halves, per-leaf free arcs (nip), eyes, pin / shackle /
# roller supports, asymmetric halves, profile tables.  The geometry is read from the spring file itself
# (tomllib), independently of leafspring's loader and beam model.
# =====================================================================================================

ALPHA = 1.0e-5  # [1/K] expansion coefficient of the eigen-curvature "temperature" (any value; T scales as 1/ALPHA)
RIGID_FACTOR = 10.0  # eye blocks and shackle links: Young's modulus x this (effectively rigid)
EYE_BLOCK_LENGTH = 20e-3  # [m] arc length of leaf 1's tip covered by the rigid eye block
SHACKLE_WIDTH = 4e-3  # [m] in-plane width of the shackle strip (pinned through one node at each end)
# stick slope of the full model: the default 1e15 N/m^3 does not converge in the full nip-and-shackle model
# (the second or third increment after the top reversal: a stick/slip flip-flop between the two corners of the
# rear liner pad, see README); 1e14 N/m^3 does
STICK_SLOPE_FULL = 1.0e14
MU_ASSEMBLY = 1e-4  # friction during the assembly step (CalculiX needs mu > 0 once friction is defined)


@dataclass(frozen=True)
class LeafDef:
    kind: str
    front: float  # arc length centre -> front tip (x < 0) [m]
    rear: float  # arc length centre -> rear tip (x > 0) [m]
    h0: float  # thickness at the centre (in the clamp) [m]
    h_tip: float | None
    profile: tuple | None  # (s from the centre, thickness), piecewise linear
    width: float
    liner_length: float
    free_camber: float | None
    eye_diameter: float | None

    def thickness(self, u, clamp_half):
        """Thickness at signed arc position u from the centre (negative: front)."""
        u = np.asarray(u, dtype=float)
        if self.profile is not None:
            return np.interp(u, self.profile[0], self.profile[1])
        b = np.where(u < 0, self.front, self.rear)
        l = b - clamp_half
        st = b - np.abs(u)
        h = np.maximum(self.h0 * np.sqrt(np.clip(st, 0.0, None) / l), self.h_tip)
        return np.where(st >= l, self.h0, h)

    def length(self, side):
        return self.front if side < 0 else self.rear


@dataclass(frozen=True)
class FullSpring:
    youngs_modulus: float
    poisson_ratio: float
    width: float
    clamp_length: float
    camber: float
    leaves: tuple
    friction: float
    preload: float
    front: str
    rear: str
    shackle_length: float
    shackle_angle_deg: float
    source: str
    clamp_x: str | None = None  # [supports] clamp_x of the file ("held" / "free"); None: clamp_x_free_default's rule

    @property
    def n_leaves(self):
        return len(self.leaves)

    def support(self, side):
        return self.front if side < 0 else self.rear


SUPPORTS = ("roller", "pin", "shackle")


def read_full_spring(path) -> FullSpring:
    """Parse a spring file (reference or issue-16 schema) with tomllib into a :class:`FullSpring`."""
    path = Path(path)
    d = tomllib.loads(path.read_text())
    mat, geo = d["material"], d["geometry"]
    width = float(geo["width"])
    leaves = []
    for i, lf in enumerate(d["leaf"]):
        prof = lf.get("profile")
        liner = float(lf.get("liner_length", 0.0))
        if prof is not None:
            s = np.asarray(prof["s"], float)
            t = np.asarray(prof["thickness"], float)
            if not np.all(np.diff(s) > 0) or s[0] >= 0 or s[-1] <= 0:
                raise ValueError(f"{path}: leaf[{i}].profile.s must increase strictly from the front tip to the rear tip")
            w = np.asarray(prof.get("width", [width] * len(s)), float)
            if np.ptp(w) > 1e-12:
                raise ValueError(f"{path}: leaf[{i}]: a width varying along the leaf is not supported by the CalculiX deck")
            leaves.append(LeafDef(lf.get("kind", ""), -float(s[0]), float(s[-1]), float(np.interp(0.0, s, t)), None,
                                  (s, t), float(w[0]), liner, lf.get("free_camber"), lf.get("eye_diameter")))
            continue
        if "length" in lf:
            fr = re = 0.5 * float(lf["length"])
        else:
            fr, re = float(lf["front_length"]), float(lf["rear_length"])
        leaves.append(LeafDef(lf.get("kind", ""), fr, re, float(lf["center_thickness"]), float(lf["tip_thickness"]),
                              None, width, liner, lf.get("free_camber"), lf.get("eye_diameter")))
    sup = d.get("supports", {})
    front, rear = sup.get("front", "roller"), sup.get("rear", "roller")
    for v in (front, rear):
        if v not in SUPPORTS:
            raise ValueError(f"{path}: supports: {v!r} is not one of {SUPPORTS}")
    return FullSpring(float(mat["youngs_modulus"]), float(mat["poisson_ratio"]), width, float(geo["clamp_length"]),
                      float(geo["camber"]), tuple(leaves), float(d.get("contact", {}).get("friction", 0.3)),
                      float(d.get("test", {}).get("preload", 63743.2)), front, rear,
                      float(sup.get("shackle_length", 0.0)), float(sup.get("shackle_angle", 0.0)), str(path),
                      clamp_x=sup.get("clamp_x"))


def arc_rise(R, front, rear):
    """Rise of a circular arc's point at the spring centre (tangent horizontal) above the chord through its tips."""
    af, ar = front / R, rear / R
    xf, yf = -R * math.sin(af), R * math.cos(af)
    xr, yr = R * math.sin(ar), R * math.cos(ar)
    return R - (yf + (0.0 - xf) * (yr - yf) / (xr - xf))


def radius_for_rise(rise, front, rear):
    from scipy.optimize import brentq

    lo = max(front, rear) / (0.5 * math.pi) * 1.0001
    return brentq(lambda R: arc_rise(R, front, rear) - rise, lo, 1e6, xtol=1e-14, rtol=1e-15)


def full_geometry(sp: FullSpring):
    """Concentric (default) radii, common centre y, free radii and eigen-curvatures 1/R_free - 1/R_default."""
    l0 = sp.leaves[0]
    c1 = sp.camber if l0.free_camber is None else float(l0.free_camber)
    R = [radius_for_rise(c1, l0.front, l0.rear)]
    for k in range(1, sp.n_leaves):
        R.append(R[-1] + 0.5 * (sp.leaves[k - 1].h0 + sp.leaves[k].h0))
    yc = c1 - R[0]
    R_free, kappa = [], []
    for k, lf in enumerate(sp.leaves):
        if k == 0 or lf.free_camber is None:
            R_free.append(R[k])
            kappa.append(0.0)
        else:
            rf = radius_for_rise(float(lf.free_camber), lf.front, lf.rear)
            R_free.append(rf)
            kappa.append(1.0 / rf - 1.0 / R[k])
    return tuple(R), yc, tuple(R_free), tuple(kappa)


class FullMesh:
    """Nodes, CPS8R elements, sets and contact faces of the full spring (both halves).

    Every leaf is meshed in the CONCENTRIC default geometry (leaf k+1's arc concentric with leaf k's,
    radius offset (h0_k + h0_k+1)/2), which is also the geometry its clamp zone is held in; a leaf whose
    free camber differs carries the difference as an eigen-curvature (a through-thickness thermal strain
    gradient kappa*eta, switched on in the assembly step), so that its stress-free shape is its own free arc.
    """

    def __init__(self, sp: FullSpring, opts: MeshOptions = MeshOptions()):
        self.sp, self.opts = sp, opts
        self.radii, self.yc, self.radii_free, self.kappa = full_geometry(sp)
        self.nodes: list[tuple[float, float]] = []
        self.temps: dict[int, float] = {}
        self.elements: list[tuple[int, ...]] = []
        self.elsets: dict[str, list[int]] = {}
        self.nsets: dict[str, list[int]] = {"NCLAMP": []}
        self.faces: dict[str, list[tuple[int, str]]] = {}
        self.support_nodes: dict[int, int] = {}  # side -> node where the support acts (eye centre or tip mid-line)
        self.shackle_top: dict[int, int] = {}  # side -> fixed frame-pin node of a shackle
        self.eye_centre: dict[int, tuple[float, float]] = {}
        a = 0.5 * sp.clamp_length
        nl = sp.n_leaves
        self.a = a
        self.grids = {}
        self.tstations = {}
        for k in range(nl):
            for side in (-1, 1):
                self.tstations[k, side] = self._arm_stations(k, side)
        self._bottom, self._top = {}, {}
        for k in range(nl):
            for side in (-1, 1):
                self._leaf_arm(k, side)
        for k in range(1, nl):
            if sp.leaves[k].liner_length > 0:
                for side in (-1, 1):
                    self._pad(k, side)
        l0 = sp.leaves[0]
        for side in (-1, 1):
            if l0.eye_diameter:
                self._eye(side)
            else:
                g, st = self.grids[0, side], self.tstations[0, side]
                i_tip = 0 if side < 0 else 2 * (len(st) - 1)
                self.support_nodes[side] = g[i_tip, opts.n_thick]
            if sp.support(side) == "shackle":
                self._shackle(side)
        for k in range(1, nl):
            for side, nm in ((-1, "F"), (1, "R")):
                self.faces[f"SLAVE{k}{nm}"] = self._bottom[k, side] + self.faces.get(f"PADBOT{k}{nm}", [])
                self.faces[f"MASTER{k}{nm}"] = self._top[k - 1, side]
        self.nsets["NREF"] = [self.grids[0, 1][0, opts.n_thick]]
        self.nsets["NCLAMPA"] = list(self.nsets["NCLAMP"])
        self.nsets["NSUP"] = [self.support_nodes[s] if self.sp.support(s) != "shackle" else self.shackle_top[s]
                              for s in (-1, 1)]

    # ------------------------------------------------------------------ helpers
    def _node(self, x, y, T=None):
        self.nodes.append((float(x), float(y)))
        n = len(self.nodes)
        if T is not None:
            self.temps[n] = float(T)
        return n

    def _xy(self, r, phi):
        return r * math.sin(phi), self.yc + r * math.cos(phi)

    def _arm_stations(self, k, side):
        """Distances t from the centre (a .. tip) of leaf k's arm on ``side``, ascending."""
        sp, o = self.sp, self.opts
        R, b = self.radii[k], sp.leaves[k].length(side)
        keys, zones = [], []

        def refine(t):
            keys.append(t)
            zones.append((t - o.fine_halfwidth, t + o.fine_halfwidth))

        for kk in (k, k + 1):  # liner of this leaf, and the liner of the next leaf bearing on it
            if 1 <= kk < sp.n_leaves and sp.leaves[kk].liner_length > 0:
                bk = sp.leaves[kk].length(side)
                for t in (bk - sp.leaves[kk].liner_length, bk):
                    refine(t * R / self.radii[kk])
        if k == 0 and sp.leaves[0].eye_diameter:
            keys.append(b - EYE_BLOCK_LENGTH)
        lf = sp.leaves[k]
        if lf.profile is not None:  # profile breakpoints as stations
            keys += [abs(s) for s in lf.profile[0] if (s > 0) == (side > 0)]
        return _stations(self.a, b, keys, zones, o.h_along, o.h_fine)

    def _u(self, k, side):
        """Quad-line signed arc positions of leaf k's arm, ascending in x."""
        t = _quad_line(self.tstations[k, side])
        return t if side > 0 else -t[::-1]

    def _leaf_arm(self, k, side):
        sp, o = self.sp, self.opts
        lf, R, kap = sp.leaves[k], self.radii[k], self.kappa[k]
        u = self._u(k, side)
        h = lf.thickness(u, self.a)
        nt = 2 * o.n_thick
        g = {}
        for i, ui in enumerate(u):
            phi = ui / R
            for j in range(nt + 1):
                if i % 2 == 1 and j % 2 == 1:
                    continue
                eta = (j / nt - 0.5) * h[i]
                g[i, j] = self._node(*self._xy(R + eta, phi), T=(kap * eta / ALPHA) if kap else None)
        self.grids[k, side] = g
        i_clamp = len(u) - 1 if side < 0 else 0  # clamp edge: last column (front arm) / first column (rear arm)
        self.nsets["NCLAMP"] += [g[i_clamp, j] for j in range(nt + 1)]
        self.nsets[f"NCL{k + 1}{'F' if side < 0 else 'R'}"] = [g[i_clamp, j] for j in range(nt + 1)]
        ne = (len(u) - 1) // 2
        els, bottom, top = [], [], []
        for e in range(ne):
            for t in range(o.n_thick):
                self.elements.append(_quad8(g, 2 * e, 2 * t))
                eid = len(self.elements)
                els.append(eid)
                # the lower edge of the element at the clamp edge starts on the clamped section, whose
                # corner node coincides with the (clamped) top corner of the leaf below: not a slave face
                if t == 0 and e != (ne - 1 if side < 0 else 0):
                    bottom.append((eid, e))
                if t == o.n_thick - 1:
                    top.append((eid, e))
        self.elsets.setdefault(f"LEAF{k + 1}", []).extend(els)
        self._bottom[k, side] = [(eid, "S1") for eid, e in bottom]
        self._top[k, side] = [(eid, "S3") for eid, e in top]
        self._bottom_e = getattr(self, "_bottom_e", {})
        self._top_e = getattr(self, "_top_e", {})
        self._bottom_e[k, side] = bottom
        self._top_e[k, side] = top

    def _pad(self, k, side):
        """Liner pad under leaf k's tip on ``side``: bonded to leaf k, filling the concentric gap to leaf k-1."""
        sp, o = self.sp, self.opts
        lf, lo = sp.leaves[k], sp.leaves[k - 1]
        R, Rl, kap = self.radii[k], self.radii[k - 1], self.kappa[k]
        st = self.tstations[k, side]
        b = lf.length(side)
        ist = int(np.argmin(np.abs(st - (b - lf.liner_length))))
        assert abs(st[ist] - (b - lf.liner_length)) < 1e-9
        u = self._u(k, side)
        n = len(st)
        # element index range (in x-ascending numbering) covered by the pad
        e_pad = range(ist, n - 1) if side > 0 else range(0, n - 1 - ist)
        g = self.grids[k, side]
        h = lf.thickness(u, self.a)
        npd = 2 * o.n_pad
        pg = {}
        i_lo, i_hi = 2 * e_pad[0], 2 * e_pad[-1] + 2
        for i in range(i_lo, i_hi + 1):
            phi = u[i] / R
            r_top = R - 0.5 * h[i]
            r_bot = Rl + 0.5 * float(lo.thickness(phi * Rl, self.a))
            Tb = kap * (-0.5 * h[i]) / ALPHA if kap else None
            for j in range(npd + 1):
                if i % 2 == 1 and j % 2 == 1:
                    continue
                if j == npd:
                    pg[i, j] = g[i, 0]
                    continue
                pg[i, j] = self._node(*self._xy(r_bot + (j / npd) * (r_top - r_bot), phi), T=Tb)
        els, padbot = [], []
        for e in e_pad:
            for t in range(o.n_pad):
                self.elements.append(_quad8(pg, 2 * e, 2 * t))
                eid = len(self.elements)
                els.append(eid)
                if t == 0:
                    padbot.append((eid, "S1"))
        nm = "F" if side < 0 else "R"
        self.elsets.setdefault(f"PAD{k + 1}", []).extend(els)
        self.faces[f"PADBOT{k}{nm}"] = padbot
        self._bottom[k, side] = [(eid, "S1") for eid, e in self._bottom_e[k, side] if e not in e_pad]

    def _eye(self, side):
        """Rigid eye block on top of leaf 1's tip; its outboard top corner is the eye centre."""
        sp, o = self.sp, self.opts
        l0, R = sp.leaves[0], self.radii[0]
        st = self.tstations[0, side]
        b = l0.length(side)
        ib = int(np.argmin(np.abs(st - (b - EYE_BLOCK_LENGTH))))
        assert abs(st[ib] - (b - EYE_BLOCK_LENGTH)) < 1e-9
        n = len(st)
        e_blk = range(ib, n - 1) if side > 0 else range(0, n - 1 - ib)
        g = self.grids[0, side]
        nt = 2 * o.n_thick
        u = self._u(0, side)
        i_tip = len(u) - 1 if side > 0 else 0
        u_tip = u[i_tip]
        h_tip = float(l0.thickness(u_tip, self.a))
        mx, my = self._xy(R, u_tip / R)
        E = (mx, my + 0.5 * (float(l0.eye_diameter) + h_tip))
        self.eye_centre[side] = E
        T = self.nodes[g[i_tip, nt] - 1]
        nup = 2
        bg = {}
        i_lo, i_hi = 2 * e_blk[0], 2 * e_blk[-1] + 2
        for i in range(i_lo, i_hi + 1):
            P = self.nodes[g[i, nt] - 1] if (i, nt) in g else None
            if P is None:  # midside column: top node exists at j = nt (even j) always
                raise AssertionError
            lam = (abs(u[i]) - (b - EYE_BLOCK_LENGTH)) / EYE_BLOCK_LENGTH
            Q = (P[0] + (E[0] - T[0]) * lam, E[1])
            for j in range(2 * nup + 1):
                if i % 2 == 1 and j % 2 == 1:
                    continue
                if j == 0:
                    bg[i, j] = g[i, nt]
                    continue
                f = j / (2 * nup)
                bg[i, j] = self._node(P[0] + f * (Q[0] - P[0]), P[1] + f * (Q[1] - P[1]))
        els = []
        for e in e_blk:
            for t in range(nup):
                self.elements.append(_quad8(bg, 2 * e, 2 * t))
                els.append(len(self.elements))
        self.elsets.setdefault("EYES", []).extend(els)
        self.support_nodes[side] = bg[i_tip, 2 * nup]
        self._top[0, side] = [(eid, "S3") for eid, e in self._top_e[0, side] if e not in e_blk]

    def _shackle(self, side):
        """Shackle link: a rigid strip from the eye centre (or tip) to the frame pin, outboard and above."""
        sp = self.sp
        L, th = sp.shackle_length, math.radians(sp.shackle_angle_deg)
        if L <= 0:
            raise ValueError(f"{sp.source}: shackle support needs shackle_length > 0")
        En = self.support_nodes[side]
        E = self.nodes[En - 1]
        ex, ey = side * math.sin(th), math.cos(th)
        px, py = -ey, ex
        ns = 10
        sg = {}
        for i in range(2 * ns + 1):
            for j in range(5):
                if i % 2 == 1 and j % 2 == 1:
                    continue
                if i == 0 and j == 2:
                    sg[i, j] = En
                    continue
                t, q = L * i / (2 * ns), SHACKLE_WIDTH * (j / 4 - 0.5)
                sg[i, j] = self._node(E[0] + t * ex + q * px, E[1] + t * ey + q * py)
        els = []
        for e in range(ns):
            for t in range(2):
                self.elements.append(_quad8(sg, 2 * e, 2 * t))
                els.append(len(self.elements))
        self.elsets.setdefault("SHACKLES", []).extend(els)
        self.shackle_top[side] = sg[2 * ns, 2]

    @property
    def n_elements(self):
        return len(self.elements)


def _clamp_prints(sp, extra):
    """Clamp reactions of each leaf arm: the stack of arms above an interface is loaded only by its clamp
    reactions and by that interface's contact forces, so these give the interleaf forces per interface."""
    L = []
    for k in range(sp.n_leaves):
        for nm in ("F", "R"):
            L += [f"*NODE PRINT, NSET=NCL{k + 1}{nm}, TOTALS=ONLY{extra}", "RF"]
    return L


def _friction_change(mu_model, mu_step, stick_slope):
    """Friction of the step (the assembly step is frictionless: a path-independent assembled state)."""
    if mu_model <= 0:
        return []
    return ["*CHANGE FRICTION, INTERACTION=LEAVES", "*FRICTION", f"{mu_step}, {stick_slope:.6e}"]


def clamp_x_free_default(sp: FullSpring) -> bool:
    """The spring file's ``[supports] clamp_x`` when it has one; else free horizontally when a pin locates the
    spring (as on a vehicle), held otherwise."""
    if sp.clamp_x is not None:
        if sp.clamp_x not in ("held", "free"):
            raise ValueError(f"{sp.source}: supports.clamp_x: {sp.clamp_x!r} is not 'held' or 'free'")
        return sp.clamp_x == "free"
    return "pin" in (sp.front, sp.rear)


def write_full_deck(path, path_points, sp: FullSpring, mu: float | None = None,
                    opts: MeshOptions = MeshOptions(), contact_k: float = CONTACT_K,
                    stick_slope: float = STICK_SLOPE_FULL, clamp_x_free: bool | None = None,
                    assembly_increments: int = 20) -> FullMesh:
    """Write the full-spring deck: step 1 assembly (clamp closes the leaves, supports not yet acting),
    step 2 the rig test along ``path_points`` (clamp displacement from the assembled free state)."""
    mu = sp.friction if mu is None else float(mu)
    clamp_x_free = clamp_x_free_default(sp) if clamp_x_free is None else clamp_x_free
    m = FullMesh(sp, opts)
    d = np.asarray(path_points, dtype=float)
    L = ["*HEADING", f"leafspring full spring, CPS8R plane stress, mu={mu}, thickness {THICKNESS} m, "
                     f"supports {sp.front}/{sp.rear}, clamp x {'free' if clamp_x_free else 'held'}"]
    L += _mesh_lines(m)
    for s, n in m.support_nodes.items():
        L += [f"*NSET, NSET=NSUP{'F' if s < 0 else 'R'}", str(n)]
    for s, n in m.shackle_top.items():
        L += [f"*NSET, NSET=NSHK{'F' if s < 0 else 'R'}", str(n)]
    L += _surface_lines(m)
    any_kappa = any(m.kappa)
    L += ["*MATERIAL, NAME=STEEL", "*ELASTIC", f"{sp.youngs_modulus:.6e}, {sp.poisson_ratio}"]
    if any_kappa:
        L += ["*EXPANSION", f"{ALPHA:.6e}"]
    L += ["*MATERIAL, NAME=RIGID", "*ELASTIC", f"{RIGID_FACTOR * sp.youngs_modulus:.6e}, {sp.poisson_ratio}"]
    for k, lf in enumerate(sp.leaves):
        t = THICKNESS * lf.width / sp.width
        L += [f"*SOLID SECTION, ELSET=LEAF{k + 1}, MATERIAL=STEEL", f"{t:.6e}"]
        if f"PAD{k + 1}" in m.elsets:
            L += [f"*SOLID SECTION, ELSET=PAD{k + 1}, MATERIAL=STEEL", f"{t:.6e}"]
    for nm in ("EYES", "SHACKLES"):
        if nm in m.elsets:
            L += [f"*SOLID SECTION, ELSET={nm}, MATERIAL=RIGID", f"{THICKNESS:.6e}"]
    L += ["*SURFACE INTERACTION, NAME=LEAVES", "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
          f"{contact_k:.6e}, 1.0"]
    if mu > 0:
        L += ["*FRICTION", f"{mu}, {stick_slope:.6e}"]
    for k in range(1, sp.n_leaves):
        for nm in ("F", "R"):
            L += ["*CONTACT PAIR, INTERACTION=LEAVES, TYPE=NODE TO SURFACE", f"SLAVE{k}{nm}, MASTER{k}{nm}"]
    # frame nodes: where a pin or a shackle's top pin holds the spring horizontally.  "Clamp free in x" is
    # modelled by its equivalent: clamp held in x, the frame free to translate horizontally as one body
    # (all frame nodes share one x motion; the supports then carry no net horizontal force).
    frame = [m.support_nodes[s_] for s_ in (-1, 1) if sp.support(s_) == "pin"] + \
            [m.shackle_top[s_] for s_ in (-1, 1) if sp.support(s_) == "shackle"]
    if clamp_x_free:
        if not frame or (len(frame) > 1 and "pin" not in (sp.front, sp.rear)):
            raise ValueError("a horizontally free clamp needs a pin support (else the spring has no horizontal location)")
        if len(frame) > 1:
            L.append("*EQUATION")
            for nn in frame[1:]:
                L += ["2", f"{nn}, 1, 1.0, {frame[0]}, 1, -1.0"]
    if any_kappa:
        L += ["*NSET, NSET=NALL, GENERATE", f"1, {len(m.nodes)}, 1",
              "*INITIAL CONDITIONS, TYPE=TEMPERATURE", "NALL, 0.0"]
    L += _path_lines(d)
    n = len(d)
    # ---- step 1: assembly.  The clamp holds every leaf's clamp-edge section (concentric geometry), the
    # eigen-curvatures ramp up, contact settles; the supports do not act yet, so the assembled spring is
    # free (no external load) and the clamp's total reaction stays zero.
    # Without eigen-curvatures (concentric leaves, zero-pressure liners) there is nothing to assemble, and a
    # load-free step does not converge in CalculiX (its residual test is relative to the forces): no step 1.
    m.t_test0 = 1.0 if any_kappa else 0.0
    na = assembly_increments
    L += [f"*STEP, NLGEOM, INC={20 * na + 100}", "*STATIC", f"{1.0 / na:.6f}, 1.0, 1e-6, {1.0 / na:.6f}",
          "*BOUNDARY", "NCLAMP, 1, 2, 0.0"]
    if not clamp_x_free:  # the shackle hangs free of the frame: only its sideways swing is held
        for s_, nn in m.shackle_top.items():
            L.append(f"{nn}, 1, 1, 0.0")
    if any_kappa:
        L.append("*TEMPERATURE")
        L += [f"{nid}, {m.temps.get(nid, 0.0):.9e}" for nid in range(1, len(m.nodes) + 1)]
    L += _friction_change(mu, MU_ASSEMBLY, stick_slope)
    L += ["*NODE PRINT, NSET=NCLAMPA, TOTALS=ONLY", "RF"] + _clamp_prints(sp, "") + ["*END STEP"]
    if not any_kappa:
        L = L[:L.index(f"*STEP, NLGEOM, INC={20 * na + 100}")]
    # ---- step 2: rig test from the assembled free state; the supports take hold where the assembly left them
    L += [f"*STEP, NLGEOM, INC={20 * n + 1000}", "*STATIC", f"1.0, {float(n):.1f}, 1e-5, 1.0",
          "*BOUNDARY, OP=NEW, AMPLITUDE=PATH", "NCLAMP, 2, 2, -1.0"]
    if any_kappa:
        L += _friction_change(mu, mu, stick_slope)
    # the supports take hold where the assembly left them (FIXED: the displacement at the end of step 1)
    L += ["*BOUNDARY", "NCLAMP, 1, 1, 0.0", "*BOUNDARY, FIXED" if any_kappa else "*BOUNDARY"]
    x_dof = 2 if clamp_x_free else 1  # first fixed dof of a pin / shackle top (frame free in x: only y)
    zero = "" if any_kappa else ", 0.0"
    for s_ in (-1, 1):
        kind, nm = sp.support(s_), ("F" if s_ < 0 else "R")
        if kind == "roller":
            L.append(f"NSUP{nm}, 2, 2{zero}")
        elif kind == "pin":
            L.append(f"NSUP{nm}, {x_dof}, 2{zero}")
        else:
            L.append(f"NSHK{nm}, {x_dof}, 2{zero}")
    L += ["*NODE PRINT, NSET=NREF, TIME POINTS=TP", "U",
          "*NODE PRINT, NSET=NCLAMP, TOTALS=ONLY, TIME POINTS=TP", "RF",
          "*NODE PRINT, NSET=NSUP, TOTALS=ONLY, TIME POINTS=TP", "RF",
          ] + _clamp_prints(sp, ", TIME POINTS=TP") + ["*END STEP"]
    Path(path).write_text("\n".join(L) + "\n")
    return m


ISSUE16_KEYS = ("free_camber", "eye_diameter", "front_length", "rear_length", "profile")


def needs_full_model(path) -> bool:
    """True for spring files that the symmetric half model cannot represent (issue-16 schema keys)."""
    d = tomllib.loads(Path(path).read_text())
    sup = d.get("supports", {})
    if sup.get("front", "roller") != "roller" or sup.get("rear", "roller") != "roller":
        return True
    return any(key in lf for lf in d.get("leaf", []) for key in ISSUE16_KEYS)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spring", default=None, help="spring file (default: the shipped reference spring)")
    ap.add_argument("--mu", type=float, default=None)
    ap.add_argument("--out", default="spring.inp")
    ap.add_argument("--d", type=float, default=0.0276, help="clamp displacement of a single load ramp [m]")
    ap.add_argument("--n", type=int, default=28, help="increments of the ramp")
    ap.add_argument("--full", action="store_true", help="full-spring model (default for issue-16 spring files)")
    a = ap.parse_args()
    pts = np.linspace(0, a.d, a.n + 1)[1:]
    spring = a.spring or str(Path(__file__).resolve().parents[2] / "leafspring/data/reference-spring.toml")
    if a.full or needs_full_model(spring):
        mesh = write_full_deck(a.out, pts, read_full_spring(spring), a.mu)
    else:
        mesh = write_deck(a.out, pts, load_spring(a.spring), a.mu)
    print(f"{a.out}: {len(mesh.nodes)} nodes, {mesh.n_elements} CPS8R elements")
