"""Free shapes of the leaves of a whole spring (no symmetry assumed), in the rig frame.

Each leaf's free mid-line is a circular arc (a straight line for zero rise) with arc length ``a`` from the
spring centre (s = 0) to the front tip and ``b`` to the rear tip. Its rise ``f`` is the distance of the
centre point from the chord through the leaf's own two tips, measured at right angles to that chord. On a
circle of curvature kappa the tips lie at angles -a kappa and +b kappa from the centre point's radius, so

    f = (2 / kappa) sin(a kappa / 2) sin(b kappa / 2)                                            (1)

(for a = b this is R (1 - cos(a / R)), the reference spring's arc). Leaf 1 (the main leaf) is turned so
that its chord is horizontal with both tips at y = 0 and its centre point at x = 0, y = f; it sets the
centre's tangent direction. A leaf without ``free_camber`` is concentric with the leaf it lies on (its
radius larger by (h0_k + h0_k+1)/2 above leaf 1, smaller for rebound leaves below it), as in the reference
spring; a leaf with its own ``free_camber`` has the radius of (1) and touches its neighbour at the centre
with the same tangent there.

Frame: x along the spring, front at x < 0, y up; leaf 1 lowest of the graduated stack (rebound leaves
below it). SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["arc_curvature", "rise_limit", "LeafArc", "free_arcs", "stack_arcs"]


def _rise(kappa, a, b):
    """Rise (1) of an arc of curvature ``kappa`` [1/m] with halves a, b [m]."""
    if kappa == 0.0:
        return 0.0
    return 2.0 / kappa * math.sin(0.5 * a * kappa) * math.sin(0.5 * b * kappa)


def rise_limit(a: float, b: float) -> float:
    """Largest rise [m] of an arc with halves a, b whose longer half turns at most a quarter circle."""
    return _rise(0.5 * math.pi / max(a, b), a, b)


def arc_curvature(a: float, b: float, rise: float) -> float:
    """Curvature kappa [1/m] of the arc with halves ``a``, ``b`` [m] and ``rise`` [m] (eq. 1; sign of rise)."""
    if rise == 0.0:
        return 0.0
    k_max = 0.5 * math.pi / max(a, b)
    f = abs(rise)
    if f >= _rise(k_max, a, b):
        raise ValueError(f"rise {rise} m is too large for halves {a}, {b} m (limit {rise_limit(a, b):.4g})")
    from scipy.optimize import brentq  # here, not at the top: reading a spring file must not import scipy.optimize

    k = brentq(lambda x: _rise(x, a, b) - f, 1e-12, k_max, xtol=1e-15, rtol=1e-15)  # (1) rises monotonically
    return math.copysign(k, rise)


@dataclass(frozen=True)
class LeafArc:
    """A leaf's mid-line arc in the rig frame: the centre point ``p0`` (s = 0), its unit tangent ``t0``
    (towards the rear) and normal ``n0`` (up, away from the centre of curvature), curvature ``kappa``."""

    p0: tuple
    t0: tuple
    kappa: float

    @property
    def n0(self):
        return (-self.t0[1], self.t0[0])

    def point(self, s):
        """Mid-line points (n, 2) and unit normals (n, 2) at signed arc positions ``s`` [m]."""
        s = np.asarray(s, dtype=float)
        p0, t0, n0 = np.array(self.p0), np.array(self.t0), np.array(self.n0)
        if self.kappa == 0.0:
            P = p0 + s[..., None] * t0
            N = np.broadcast_to(n0, P.shape).copy()
            return P, N
        phi = s * self.kappa
        R = 1.0 / self.kappa
        # on the circle: p0 + R sin(phi) t0 - R (1 - cos phi) n0; the normal turns with phi
        P = p0 + (R * np.sin(phi))[..., None] * t0 - (R * (1.0 - np.cos(phi)))[..., None] * n0
        N = np.cos(phi)[..., None] * n0 + np.sin(phi)[..., None] * t0
        return P, N

    def offset(self, d: float) -> "LeafArc":
        """The concentric arc ``d`` [m] further out along the normal (radius 1/kappa + d)."""
        p0 = (self.p0[0] + d * self.n0[0], self.p0[1] + d * self.n0[1])
        k = 0.0 if self.kappa == 0.0 else 1.0 / (1.0 / self.kappa + d)
        return LeafArc(p0, self.t0, k)

    def moved(self, dy: float) -> "LeafArc":
        """The same arc moved by ``dy`` [m] vertically."""
        return LeafArc((self.p0[0], self.p0[1] + dy), self.t0, self.kappa)


def _main_arc(a, b, rise):
    """Leaf 1: chord horizontal at y = 0, centre point at (0, rise)."""
    k = arc_curvature(a, b, rise)
    # the chord's normal makes the angle psi = (b - a) kappa / 2 with the centre point's radius
    psi = 0.5 * (b - a) * k
    t0 = (math.cos(psi), math.sin(psi))  # turned by -psi: the chord becomes horizontal
    return LeafArc((0.0, rise), t0, k)


def stack_arcs(spec):
    """Mid-line arcs of every leaf as the bolted stack holds them inside the clamp: each leaf concentric
    with leaf 1's free arc, offset by the half thicknesses at the centre. Returns a list of LeafArc."""
    return _arcs(spec, own_cambers=False)


def free_arcs(spec):
    """Free (stress-free) mid-line arcs of every leaf, touching their neighbours at the centre (module doc)."""
    return _arcs(spec, own_cambers=True)


def _arcs(spec, own_cambers):
    lf0 = spec.leaves[0]
    a, b = lf0.half_lengths
    rise0 = spec.camber if lf0.free_camber is None else lf0.free_camber
    arcs = [_main_arc(a, b, rise0)]
    below = arcs[0]  # the lowest rebound leaf so far (leaf 1 before any)
    top = arcs[0]  # the highest graduated / helper leaf so far
    for k in range(1, spec.n_leaves):
        lf = spec.leaves[k]
        rebound = lf.kind == "rebound"
        ref = below if rebound else top
        h_ref = _centre_thickness(spec, ref_index(spec, k))
        d = 0.5 * (h_ref + _centre_thickness(spec, k))
        arc = ref.offset(-d if rebound else d)
        if own_cambers and lf.free_camber is not None:
            fa, fb = lf.half_lengths
            kap = arc_curvature(fa, fb, lf.free_camber)
            arc = LeafArc(arc.p0, arc.t0, kap)
        if rebound:
            below = arc
        else:
            top = arc
        arcs.append(arc)
    return arcs


def ref_index(spec, k):
    """Index of the leaf that leaf k lies on: the previous graduated leaf, or for a rebound leaf the one
    above it (leaf 1 or the previous rebound leaf)."""
    kinds = [lf.kind for lf in spec.leaves]
    if kinds[k] == "rebound":
        prev = [j for j in range(k) if kinds[j] == "rebound"]
        return prev[-1] if prev else 0
    prev = [j for j in range(k) if kinds[j] != "rebound"]
    return prev[-1]


def _centre_thickness(spec, k):
    return float(spec.leaf_thickness(k, 0.0))
