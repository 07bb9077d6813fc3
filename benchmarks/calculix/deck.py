"""CalculiX deck of a leafspring spring file: 2-D plane stress CPS8R model of the symmetric half spring.

Model (all SI units, the spring file's frame: x along the spring, y up, x >= 0 half):

* each leaf is meshed along its circular-arc mid-line (radii and centre from
  ``leafspring.fem.mesh.arc_geometry``) from the clamp edge to the tip, with the spring file's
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from leafspring.fem.mesh import arc_geometry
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
                i0, j0 = 2 * e, 2 * t
                conn = (grid[i0, j0], grid[i0 + 2, j0], grid[i0 + 2, j0 + 2], grid[i0, j0 + 2],
                        grid[i0 + 1, j0], grid[i0 + 2, j0 + 1], grid[i0 + 1, j0 + 2], grid[i0, j0 + 1])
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
                i0, j0 = 2 * e, 2 * t
                conn = (pg[i0, j0], pg[i0 + 2, j0], pg[i0 + 2, j0 + 2], pg[i0, j0 + 2],
                        pg[i0 + 1, j0], pg[i0 + 2, j0 + 1], pg[i0 + 1, j0 + 2], pg[i0, j0 + 1])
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
    L.append("*NODE")
    L += [f"{i}, {x:.12e}, {y:.12e}" for i, (x, y) in enumerate(m.nodes, start=1)]
    L.append("*ELEMENT, TYPE=CPS8R, ELSET=EALL")
    L += [f"{i}, " + ", ".join(map(str, c)) for i, c in enumerate(m.elements, start=1)]
    for name, ids in m.elsets.items():
        L += [f"*ELSET, ELSET={name}", _fmt_ids(ids)]
    for name, ids in m.nsets.items():
        L += [f"*NSET, NSET={name}", _fmt_ids(ids)]
    for name, fl in m.faces.items():
        if not fl:
            continue
        L.append(f"*SURFACE, NAME={name}, TYPE=ELEMENT")
        L += [f"{e}, {f}" for e, f in fl]
    L += ["*MATERIAL, NAME=STEEL", "*ELASTIC", f"{spec.youngs_modulus:.6e}, {spec.poisson_ratio}",
          "*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL", f"{THICKNESS:.6e}"]
    L += ["*SURFACE INTERACTION, NAME=LEAVES", "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
          f"{contact_k:.6e}, 1.0"]
    if mu > 0:
        L += ["*FRICTION", f"{mu}, {stick_slope:.6e}"]
    for k in range(1, spec.n_leaves):
        L += ["*CONTACT PAIR, INTERACTION=LEAVES, TYPE=NODE TO SURFACE", f"SLAVE{k}, MASTER{k}"]
    L.append("*AMPLITUDE, NAME=PATH")
    pts = [(0.0, 0.0)] + [(float(i), float(v)) for i, v in enumerate(d, start=1)]
    L += [", ".join(f"{t:.1f}, {v:.9e}" for t, v in pts[j:j + 4]) for j in range(0, len(pts), 4)]
    # automatic incrementation (a fixed increment diverges at the stick/slip change right after a
    # reversal; there CalculiX cuts the increment back), with every path point a TIME POINT, so that
    # increments end exactly on the path points (reversals included) and output is written only there
    n = len(d)
    L.append("*TIME POINTS, NAME=TP")
    L += [", ".join(f"{float(i):.1f}" for i in range(j, min(j + 8, n + 1))) for j in range(1, n + 1, 8)]
    L += [f"*STEP, NLGEOM, INC={20 * n + 1000}", "*STATIC", f"1.0, {float(n):.1f}, 1e-5, 1.0",
          "*BOUNDARY, AMPLITUDE=PATH", "NCLAMP, 2, 2, -1.0",
          "*BOUNDARY", "NCLAMP, 1, 1, 0.0", "NROLL, 2, 2, 0.0",
          "*NODE PRINT, NSET=NREF, TIME POINTS=TP", "U",
          "*NODE PRINT, NSET=NCLAMP, TOTALS=ONLY, TIME POINTS=TP", "RF",
          "*NODE PRINT, NSET=NROLL, TOTALS=ONLY, TIME POINTS=TP", "RF",
          "*END STEP"]
    Path(path).write_text("\n".join(L) + "\n")
    return m


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spring", default=None, help="spring file (default: the shipped reference spring)")
    ap.add_argument("--mu", type=float, default=None)
    ap.add_argument("--out", default="spring.inp")
    ap.add_argument("--d", type=float, default=0.0276, help="clamp displacement of a single load ramp [m]")
    ap.add_argument("--n", type=int, default=28, help="increments of the ramp")
    a = ap.parse_args()
    mesh = write_deck(a.out, np.linspace(0, a.d, a.n + 1)[1:], load_spring(a.spring), a.mu)
    print(f"{a.out}: {len(mesh.nodes)} nodes, {mesh.n_elements} CPS8R elements")
