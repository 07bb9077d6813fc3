"""Numba kernels: node-to-segment penalty contact with Coulomb/Stribeck friction, on plain arrays.

Only arrays and scalars in SI units go in; results are written into arrays passed in. Nothing is
allocated inside :func:`contact_forces`, so the explicit FE can call it once per time step.

Geometry and conventions (shared with ``leafspring.fem``; see :func:`contact_forces`)
------------------------------------------------------------------------------------
* node ``i`` has DOFs ``q[3i:3i+3] = (ux, uy, theta)``; a point with initial offset ``off`` attached
  to node ``i`` sits at ``x_i + R(theta_i) off`` with ``x_i = X0[i] + q[3i:3i+2]``;
* master chain ``c`` = master points ``chain_ptr[c]:chain_ptr[c+1]``, ordered along the span;
  segment ``j`` (global index of its first point) joins points ``j`` and ``j+1``;
  ``t = (p_{j+1} - p_j)/L``, ``n = (-t_y, t_x)``, gap ``g = (p_s - p_j).n`` (< 0: penetration);
* the force on the slave point is ``F_N n + T t``; ``T`` is a scalar along the *current* segment
  tangent, so it turns with the segment (objective under large rotation).

References
----------
.. [1] P. Wriggers, *Computational Contact Mechanics*, 2nd ed., Springer 2006: node-to-segment
   element (sec. 4.2, 9.1), penalty method (sec. 6.3), return mapping for Coulomb friction
   (sec. 5.2, 6.3).
.. [2] J.C. Simo, T.J.R. Hughes, *Computational Inelasticity*, Springer 1998, sec. 1.2 (1D
   elastoplastic return mapping, the template of the stick/slip update).
.. [3] T. Belytschko, W.K. Liu, B. Moran, *Nonlinear Finite Elements for Continua and Structures*,
   Wiley 2000, sec. 6.2.3 (energy balance of the explicit scheme, trapezoidal work).
"""
from math import cos, exp, inf, sin, sqrt

from numba import njit

OPEN = 0  # status: no force transmitted (gap >= 0, off the chain, or damping would pull)
STICK = 1  # status: tangential force inside the friction cone (elastic, through k_t)
SLIP = 2  # status: tangential force returned onto mu(v) * F_N

XI_END_TOL = 1e-9  # a point within this (in xi) of a chain's first or last point is still on the chain:
# exactly at a chain end, round-off in xi must not switch its contact on and off from call to call
SKIP_FRACTION = 0.5  # an open point is skipped while the motion since its last evaluation stays below
# this fraction of its gap (1 would be exact for a straight chain; the rest is margin for kinks, curvature
# and round-off), see contact_forces, Notes


@njit(cache=True)
def _point(X0, q, node, ox, oy):
    """Current position (px, py) of a rigid offset point and its arm (rx, ry) = p - x_node [m]."""
    i3 = 3 * node
    c = cos(q[i3 + 2])
    s = sin(q[i3 + 2])
    rx = c * ox - s * oy
    ry = s * ox + c * oy
    return X0[node, 0] + q[i3] + rx, X0[node, 1] + q[i3 + 1] + ry, rx, ry


@njit(cache=True)
def _point_velocity(v, node, rx, ry):
    """Velocity of a point with arm (rx, ry): v_node + theta_dot z x r [m/s]."""
    i3 = 3 * node
    w = v[i3 + 2]
    return v[i3] - w * ry, v[i3 + 1] + w * rx


@njit(cache=True)
def _add_point_force(f, node, rx, ry, fx, fy):
    """Add a point force (fx, fy) [N] at arm (rx, ry) to its node: force plus moment r x F [N m]."""
    i3 = 3 * node
    f[i3] += fx
    f[i3 + 1] += fy
    f[i3 + 2] += rx * fy - ry * fx


@njit(cache=True)
def _master_motion(v, mp_node, mp_off, mp_r=None):
    """Common velocity (ux, uy) and radius w [m/s]: every master point's velocity lies within w of
    (ux, uy), the centre of the box of the nodes' velocities (w = its half-diagonal plus the largest
    |theta_dot| |r| of a master point; ``mp_r`` the arms' lengths |r|, precomputed, or None). NaN in v gives a
    NaN radius."""
    lo_x = lo_y = inf
    hi_x = hi_y = -inf
    w_rot = 0.0
    for m in range(mp_node.shape[0]):
        i3 = 3 * mp_node[m]
        vx = v[i3]
        vy = v[i3 + 1]
        lo_x = min(lo_x, vx)
        hi_x = max(hi_x, vx)
        lo_y = min(lo_y, vy)
        hi_y = max(hi_y, vy)
        if mp_r is None:
            ox = mp_off[m, 0]
            oy = mp_off[m, 1]
            r = sqrt(ox * ox + oy * oy)
        else:
            r = mp_r[m]
        w = abs(v[i3 + 2]) * r + 0.0 * (vx + vy)  # NaN if any velocity is NaN or inf
        if w > w_rot or w != w:
            w_rot = w  # a NaN sticks (NaN > x is false): then no point is skipped
    if mp_node.shape[0] == 0:
        return 0.0, 0.0, 0.0
    dx = hi_x - lo_x
    dy = hi_y - lo_y
    return 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y), 0.5 * sqrt(dx * dx + dy * dy) + w_rot


@njit(cache=True)
def _relative_motion(v, node, r, h, ux, uy, w_m):
    """Bound [m] of the motion over h [s] of a slave point (node, offset) relative to its chain:
    ``h (|v_node - u| + |theta_dot| |r| + w_m)``, u = (ux, uy) and w_m from :func:`_master_motion`, r the
    length of the point's arm (distances do not change under a common translation, so the motion relative to u
    is what counts)."""
    i3 = 3 * node
    ex = v[i3] - ux
    ey = v[i3 + 1] - uy
    return h * (sqrt(ex * ex + ey * ey) + abs(v[i3 + 2]) * r + w_m)


@njit(cache=True, inline="always")
def _arm(sp_off, sp_r, s):
    """Length of slave point s's arm: precomputed (``sp_r``) or from its offset."""
    if sp_r is None:
        return sqrt(sp_off[s, 0] * sp_off[s, 0] + sp_off[s, 1] * sp_off[s, 1])
    return sp_r[s]


@njit(cache=True)
def _master(X0, q, mp_node, mp_off, k):
    """Current position and arm (px, py, rx, ry) [m] of master point k."""
    return _point(X0, q, mp_node[k], mp_off[k, 0], mp_off[k, 1])


@njit(cache=True)
def _foot(ax, ay, bx, by, px, py):
    """Local coordinate xi (0 at a, 1 at b) and gap [m] of (px, py) on the segment from a to b."""
    dx = bx - ax
    dy = by - ay
    L2 = dx * dx + dy * dy
    return ((px - ax) * dx + (py - ay) * dy) / L2, ((py - ay) * dx - (px - ax) * dy) / sqrt(L2)


@njit(cache=True)
def _locate(X0, q, mp_node, mp_off, first, last_seg, px, py):
    """One-off search: segment of the chain nearest to (px, py) (clamped projection; first on ties)."""
    best = first
    best_d2 = inf
    for j in range(first, last_seg + 1):
        ax, ay, _, _ = _point(X0, q, mp_node[j], mp_off[j, 0], mp_off[j, 1])
        bx, by, _, _ = _point(X0, q, mp_node[j + 1], mp_off[j + 1, 0], mp_off[j + 1, 1])
        dx = bx - ax
        dy = by - ay
        xi = ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)
        xi = min(1.0, max(0.0, xi))
        ex = px - ax - xi * dx
        ey = py - ay - xi * dy
        d2 = ex * ex + ey * ey
        if d2 < best_d2:
            best_d2 = d2
            best = j
    return best


NO_POINT = (0.0, 0.0, 0.0, 0.0)  # placeholder (px, py, rx, ry) of an empty window slot


@njit(cache=True)
def _carried(k, carry):
    """Master point k from a window ``carry = (j, have_m, m, a, b, have_n, n)`` (points j-1 .. j+2,
    each ``(px, py, rx, ry)``): ``(found, point)``."""
    wj, have_m, m, a, b, have_n, n = carry
    if k == wj:
        return True, a
    if k == wj + 1:
        return True, b
    if k == wj - 1 and have_m:
        return True, m
    if k == wj + 2 and have_n:
        return True, n
    return False, a


@njit(cache=True)
def _walk(X0, q, mp_node, mp_off, first, last_seg, j, px, py, carry):
    """:func:`find_segment`, also returning the points of the segment found and the window.

    Returns ``(seg, code, a, b, window)``: ``a``, ``b`` = ``(px, py, rx, ry)`` (position and arm [m])
    of the first and second point of segment ``seg``; ``window`` = ``(j, have_m, m, a, b, have_n,
    n)``, the master points j-1 .. j+2 at hand at the end (``have_m``/``have_n``: whether j-1/j+2
    are). The walk slides this window along the chain, so each master point is rotated into place at
    most once per call of the walk; passing the window of the previous slave point as ``carry``
    reuses its points too (slave points in order along the chain share most of them).
    """
    if j < first or j > last_seg:
        j = _locate(X0, q, mp_node, mp_off, first, last_seg, px, py)
    found, a = _carried(j, carry)
    if not found:
        a = _master(X0, q, mp_node, mp_off, j)
    found, b = _carried(j + 1, carry)
    if not found:
        b = _master(X0, q, mp_node, mp_off, j + 1)
    have_m, m = _carried(j - 1, carry)
    have_n, n = _carried(j + 2, carry)
    direction = 0
    g = 0.0
    for _ in range(last_seg - first + 2):
        xi, g = _foot(a[0], a[1], b[0], b[1], px, py)
        if xi < 0.0:
            if direction == 1:  # came forward: vertex wedge at the start of j
                return j, 1, a, b, (j, have_m, m, a, b, have_n, n)
            if j == first:
                if xi >= -XI_END_TOL:
                    break  # at the chain's start within round-off: on the chain
                return j, -1, a, b, (j, have_m, m, a, b, have_n, n)
            n = b
            have_n = True
            b = a
            a = m if have_m else _master(X0, q, mp_node, mp_off, j - 1)
            have_m = False
            j -= 1
            direction = -1
        elif xi > 1.0:
            if direction == -1:  # came backward: vertex wedge at the start of j + 1 (j + 2 at hand)
                return j + 1, 1, b, n, (j, have_m, m, a, b, have_n, n)
            if j == last_seg:
                if xi <= 1.0 + XI_END_TOL:
                    break  # at the chain's end within round-off: on the chain
                return j, -1, a, b, (j, have_m, m, a, b, have_n, n)
            m = a
            have_m = True
            a = b
            b = n if have_n else _master(X0, q, mp_node, mp_off, j + 2)
            have_n = False
            j += 1
            direction = 1
        else:
            break
    # where neighbouring segments also have a foot (near a vertex), keep the closest one: the gap
    # is then the distance to the chain, continuous when the point passes from one to the other
    best = abs(g)
    for _ in range(last_seg - first + 1):
        moved = False
        if j - 1 >= first:
            if not have_m:
                m = _master(X0, q, mp_node, mp_off, j - 1)
                have_m = True
            xi_k, g_k = _foot(m[0], m[1], a[0], a[1], px, py)
            if 0.0 <= xi_k <= 1.0 and abs(g_k) < best:
                best = abs(g_k)
                n = b
                have_n = True
                b = a
                a = m
                have_m = False
                j -= 1
                moved = True
        if not moved and j + 1 <= last_seg:
            if not have_n:
                n = _master(X0, q, mp_node, mp_off, j + 2)
                have_n = True
            xi_k, g_k = _foot(b[0], b[1], n[0], n[1], px, py)
            if 0.0 <= xi_k <= 1.0 and abs(g_k) < best:
                best = abs(g_k)
                m = a
                have_m = True
                a = b
                b = n
                have_n = False
                j += 1
                moved = True
        if not moved:
            break
    return j, 0, a, b, (j, have_m, m, a, b, have_n, n)


@njit(cache=True)
def find_segment(X0, q, mp_node, mp_off, first, last_seg, j, px, py):
    """Walk along one master chain from segment ``j`` to the segment (px, py) projects onto.

    Parameters
    ----------
    X0, q : ndarray
        Node positions (n, 2) [m] and displacements (3n,) [m, rad].
    mp_node, mp_off : ndarray
        Master point nodes (nm,) and initial offsets (nm, 2) [m].
    first, last_seg : int
        First master point of the chain and its last segment (``chain_ptr[c+1] - 2``).
    j : int
        Start segment (global index); outside ``[first, last_seg]`` (e.g. -1) triggers a one-off
        nearest-segment locate, O(chain length).
    px, py : float
        Slave point [m].

    Returns
    -------
    seg : int
        Segment found (the end segment when off the chain).
    code : int
        0 on the segment (0 <= xi <= 1; at the chain's first and last point -XI_END_TOL <= xi and
        xi <= 1 + XI_END_TOL, so that round-off cannot flip a point there on and off the chain); 1 in
        the wedge at a vertex where the point projects onto neither adjacent segment (xi > 1 on the
        one before, xi < 0 on the one after): ``seg`` is the segment starting at that vertex, use
        xi = 0; -1 off the chain's start or end.

    Notes
    -----
    The walk moves backward while xi < 0 and forward while xi > 1; a reversal of direction means
    the point lies in such a vertex wedge (no perpendicular foot on either segment). Where
    adjacent segments also have a foot, the one with the smallest ``|g|`` is taken, so the segment
    found carries the closest point of the chain (the gap is the signed distance to the chain).
    At most one pass over the chain, typically zero or one step per time step.
    """
    r = _walk(X0, q, mp_node, mp_off, first, last_seg, j, px, py, (-3, False, NO_POINT, NO_POINT, NO_POINT,
                                                                    False, NO_POINT))
    return r[0], r[1]


@njit(cache=True)
def friction_coefficient(vt, mu_static, mu_kinetic, v_stribeck):
    """Stribeck friction coefficient mu(v) = mu_k + (mu_s - mu_k) exp(-|v|/v_s) [-].

    ``v_stribeck <= 0`` gives plain Coulomb friction with ``mu_kinetic``.
    """
    if v_stribeck > 0.0:
        return mu_kinetic + (mu_static - mu_kinetic) * exp(-abs(vt) / v_stribeck)
    return mu_kinetic


@njit(cache=True)
def contact_forces(X0, q, v, dt,
                   sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn,
                   mp_node, mp_off, chain_ptr,
                   mu_static, mu_kinetic, v_stribeck,
                   sp_seg, sp_T, sp_gap, sp_xi, sp_status,
                   f_out, energy_out, sp_mu=None, sp_r=None, mp_r=None):
    """Penalty normal contact and Coulomb/Stribeck friction of slave points on master chains.

    Node-to-segment contact [1]_: each slave point is projected on its master chain (search by
    walking from the segment of the last call, O(ns + nm) per call), pressed out by a penalty
    spring with optional damping, and held tangentially by an elastic stick spring whose force is
    returned onto the friction limit when it exceeds it [1]_, [2]_. Open points that the motion
    since their last evaluation cannot have closed are skipped (see Notes).

    Parameters
    ----------
    X0 : ndarray, shape (n, 2), [m]
        Initial node positions.
    q : ndarray, shape (3n,), [m, rad]
        Current displacements ``[ux0, uy0, th0, ux1, ...]``.
    v : ndarray, shape (3n,), [m/s, rad/s]
        Velocities. In central difference pass ``v_{n-1/2} = (q_n - q_{n-1})/dt``, the velocity
        that brought the structure to ``q``: then ``v_t dt`` is the tangential slip of that step.
    dt : float, [s]
        Step over which ``v`` acts (the tangential force increment is ``-k_t v_t dt``).
    sp_node : ndarray, shape (ns,), int64
        Node of each slave point.
    sp_off : ndarray, shape (ns, 2), [m]
        Offset of each slave point from its node, in the initial configuration.
    sp_chain : ndarray, shape (ns,), int64
        Master chain each slave point can touch.
    sp_kn, sp_kt : ndarray, shape (ns,), [N/m]
        Normal penalty and tangential (stick) penalty stiffness, both > 0.
    sp_cn : ndarray, shape (ns,), [N s/m]
        Normal contact damping (>= 0).
    mp_node : ndarray, shape (nm,), int64
        Node of each master point.
    mp_off : ndarray, shape (nm, 2), [m]
        Offset of each master point from its node, in the initial configuration.
    chain_ptr : ndarray, shape (n_chains + 1,), int64
        Chain ``c`` is master points ``chain_ptr[c]:chain_ptr[c+1]`` (at least 2), along the span.
    mu_static, mu_kinetic : float, [-]
        Friction coefficients (equal: Coulomb; both 0: frictionless).
    v_stribeck : float, [m/s]
        Stribeck velocity; ``<= 0`` means Coulomb with ``mu_kinetic``.
    sp_seg : ndarray, shape (ns,), int64, in/out
        Current segment of each slave point (global index of its first master point); -1 (or any
        index outside its chain) = not located yet: a one-off search over the chain is done.
    sp_T : ndarray, shape (ns,), [N], in/out
        Tangential force on the slave point along the segment tangent ``t``.
    sp_gap : ndarray, shape (ns,), [m], in/out
        Gap (``+inf`` when off the chain). Exact for points in contact or penetrating; for an open
        point with a positive gap, a lower bound ``>= 0`` of it (exact when nothing moves), which
        lets later calls skip the point (see Notes). Set it to ``+inf`` (as a fresh state has it) to
        have every point evaluated at the next call.
    sp_xi : ndarray, shape (ns,), [-], out
        Local coordinate on the segment (raw value when off the chain; for a skipped open point, and
        likewise ``sp_seg``, the value of its last evaluation).
    sp_status : ndarray, shape (ns,), int8, out
        0 open (no force), 1 stick, 2 slip.
    f_out : ndarray, shape (3n,), [N, N m], out
        Zeroed, then filled with the contact forces and moments on the nodes.
    energy_out : ndarray, shape (>= 4,), [J], in/out
        ``[0]`` stored normal penalty energy sum(k_n g^2 / 2) over penetrating points (set);
        ``[1]`` stored tangential energy sum(T^2 / (2 k_t)) (set);
        ``[2]`` friction dissipation (accumulated: incremented by this call);
        ``[3]`` normal contact-damping dissipation (accumulated).
    sp_mu : ndarray, shape (ns,), [-], optional
        Per-slave factor on the friction coefficient (a liner with its own friction); None: 1 for all.
    sp_r, mp_r : ndarray, shapes (ns,), (nm,), [m], optional
        Lengths of the slave and master points' arms, ``|sp_off|`` and ``|mp_off|``, precomputed (the same
        values, so the same results, as computed here when None); they bound the motion of skipped points.

    Notes
    -----
    *Normal:* ``F_N = max(0, -k_n g - c_n gdot)`` if ``g < 0`` else 0, never tensile. In the wedge
    at a vertex where the point has a foot on neither adjacent segment, the closest chain point is
    the vertex: there ``g = +-|p_s - p_vertex|`` and ``n = (p_s - p_vertex)/g``, so the gap stays
    continuous and the normal force stays the exact gradient of ``k_n g^2 / 2``; ``t = (n_y, -n_x)``.

    *Tangential:* ``v_t = (v_s - v_m).t + g (v_{j+1} - v_j).n_seg / L`` (``= L dxi/dt``) is the
    convected (objective) slip rate: a rigid rotation of the whole pair gives ``v_t = 0``. The trial force
    ``T* = T_old - k_t v_t dt`` is kept if ``|T*| <= mu(v_t) F_N`` (stick), else returned to
    ``mu F_N sign(T*)`` (slip); ``T = 0`` when open. mu is evaluated at ``|v_t|``, which in stick
    is the elastic creep rate ``|dT/dt| / k_t``: take ``v_stribeck`` well above it.

    *Forces:* slave point ``F = F_N n + T t``; master points ``-(1-xi) F - (g T / L) n_seg`` and
    ``-xi F + (g T / L) n_seg`` (``n_seg`` = segment normal, equal to ``n`` except in a wedge).
    The small couple ``g T / L`` (zero at zero gap) makes the master side the exact reaction of
    the slip work ``T L dxi`` and balances the moment of the pair, so linear and angular momentum
    are conserved. Each point force reaches its node with the moment
    ``(p - x_node) x F``.

    *Skipping open points:* a point that is open with gap ``g > 0`` cannot touch before the
    relative motion of it and its chain has reached ``g`` (the signed distance to the chain is
    1-Lipschitz, and getting to the other side means crossing the chain or going round its end,
    a path longer than ``g``; exact for a straight chain, hence the margin ``SKIP_FRACTION``).
    Each call bounds the motion of a slave point relative to its chain over ``v dt`` by
    ``D = dt (|v_node - u| + |omega| |r| + w)``: distances do not change under a common translation
    ``u dt``, here the centre of the box of the master nodes' velocities, and every master point moves
    within ``w dt`` of it (``w`` = the box's half-diagonal plus the largest ``|omega| |r|`` of a
    master point); an open point stores
    ``g - D / SKIP_FRACTION`` (at least 0) in ``sp_gap``, and each later call first subtracts its
    own ``D / SKIP_FRACTION``: while the result stays > 0 the point is skipped (no geometry, no
    force, no energy: it contributes nothing anyway), otherwise it is evaluated afresh. This needs
    ``v dt`` to bound the motion since the previous call, as in central difference
    (``v_{n-1/2} dt = q_n - q_{n-1}``) and in incremental use ``v = q - q_ref, dt = 1`` about a fixed
    ``q_ref`` (the bound subtracted at the evaluation itself covers the motion up to ``q_ref``);
    a caller that moves ``q`` otherwise (a restart elsewhere with the same state) sets ``sp_gap`` to
    ``+inf`` first. Forces, energies, ``sp_T``, ``sp_status`` and, for points in contact, ``sp_seg``,
    ``sp_gap``, ``sp_xi`` are those of evaluating every point every call.

    *Energy:* with the trapezoidal work the FE uses [3]_, the work done *on* the contact by the
    structure, ``-sum((f_n + f_{n+1})/2 . (q_{n+1} - q_n))``, equals the change of
    ``energy_out[0] + energy_out[1]`` plus the increment of ``energy_out[2] + energy_out[3]``
    up to O(dt^2) per step (relative O(dt)), which comes from taking the slip increment as
    ``v_t dt`` at the end of the step; it vanishes with dt down to round-off. The friction increment
    is the plastic work ``-(T_old + T)/2 * (T - T*)/k_t``, i.e. ``mu F_N |slip increment|`` in
    steady slip; on opening, the stored tangential energy is released into it. The damping
    increment is ``-(F_N + k_n g) gdot dt >= 0``.
    """
    n_dof = f_out.shape[0]
    for k in range(n_dof):
        f_out[k] = 0.0
    e_normal = 0.0
    e_tangent = 0.0
    d_friction = 0.0
    d_damping = 0.0
    h = abs(dt)
    ux = uy = 0.0
    w_m = -1.0  # master points' common velocity (ux, uy) and spread about it [m/s]; computed when first needed
    window = (-3, False, NO_POINT, NO_POINT, NO_POINT, False, NO_POINT)  # master points at hand (none yet)
    ns = sp_node.shape[0]
    for s in range(ns):
        node = sp_node[s]
        T_old = sp_T[s]
        # an open point with a certified gap lower bound (sp_gap, see Notes) stays open while the motion
        # allowance does not use it up: skipped, it contributes nothing (no force, energy or dissipation)
        g_low = sp_gap[s]
        if sp_status[s] == OPEN and T_old == 0.0 and 0.0 < g_low < inf:
            if w_m < 0.0:
                ux, uy, w_m = _master_motion(v, mp_node, mp_off, mp_r)
            g_low -= _relative_motion(v, node, _arm(sp_off, sp_r, s), h, ux, uy, w_m) / SKIP_FRACTION
            if g_low > 0.0:
                sp_gap[s] = g_low
                continue
        px, py, rx, ry = _point(X0, q, node, sp_off[s, 0], sp_off[s, 1])
        c = sp_chain[s]
        first = chain_ptr[c]
        last_seg = chain_ptr[c + 1] - 2
        kt = sp_kt[s]
        j, code, pa, pb, window = _walk(X0, q, mp_node, mp_off, first, last_seg, sp_seg[s], px, py, window)
        ax, ay, rax, ray = pa
        bx, by, rbx, rby = pb
        sp_seg[s] = j

        # geometry of segment j
        na = mp_node[j]
        nb = mp_node[j + 1]
        dx = bx - ax
        dy = by - ay
        L = sqrt(dx * dx + dy * dy)
        tx = dx / L
        ty = dy / L
        nx = -ty
        ny = tx
        xi = ((px - ax) * tx + (py - ay) * ty) / L
        if code == -1:
            # off the chain's end: open; the stored stick energy is released (as friction loss)
            d_friction += 0.5 * T_old * T_old / kt
            sp_T[s] = 0.0
            sp_gap[s] = inf
            sp_xi[s] = xi
            sp_status[s] = OPEN
            continue
        # contact frame (normal cnx, cny; tangent ctx, cty) and gap
        ex = px - ax
        ey = py - ay
        g = ex * nx + ey * ny
        cnx = nx
        cny = ny
        if code == 1:
            # vertex wedge: the closest chain point is the vertex; normal along (p_s - p_vertex)
            xi = 0.0
            d = sqrt(ex * ex + ey * ey)
            if d > 0.0:
                g = d if g >= 0.0 else -d
                cnx = ex / g
                cny = ey / g
        ctx = cny
        cty = -cnx

        # relative velocity: slave minus interpolated master; gap rate and convected slip rate
        vsx, vsy = _point_velocity(v, node, rx, ry)
        vax, vay = _point_velocity(v, na, rax, ray)
        vbx, vby = _point_velocity(v, nb, rbx, rby)
        dvx = vsx - ((1.0 - xi) * vax + xi * vbx)
        dvy = vsy - ((1.0 - xi) * vay + xi * vby)
        gdot = dvx * cnx + dvy * cny
        vt = dvx * ctx + dvy * cty + g * ((vbx - vax) * nx + (vby - vay) * ny) / L

        # normal: penalty + damping, never tensile
        FN = 0.0
        if g < 0.0:
            kn = sp_kn[s]
            e_normal += 0.5 * kn * g * g
            F_el = -kn * g
            FN = F_el - sp_cn[s] * gdot
            if FN < 0.0:
                FN = 0.0
            d_damping -= (FN - F_el) * gdot * dt

        # tangential: elastic predictor, return mapping on mu(v_t) F_N
        trial = T_old - kt * vt * dt
        if FN > 0.0:
            mu = friction_coefficient(vt, mu_static, mu_kinetic, v_stribeck)
            if sp_mu is not None:
                mu = mu * sp_mu[s]
            limit = mu * FN
            if abs(trial) <= limit:
                T = trial
                sp_status[s] = STICK
            else:
                T = limit if trial > 0.0 else -limit
                sp_status[s] = SLIP
        else:
            T = 0.0
            sp_status[s] = OPEN
        d_friction -= 0.5 * (T_old + T) * (T - trial) / kt
        e_tangent += 0.5 * T * T / kt
        sp_T[s] = T
        sp_gap[s] = g
        sp_xi[s] = xi
        if FN == 0.0:
            if g > 0.0:
                # open: store the certified lower bound, less this call's motion allowance (see Notes)
                if w_m < 0.0:
                    ux, uy, w_m = _master_motion(v, mp_node, mp_off, mp_r)
                g_low = g - _relative_motion(v, node, _arm(sp_off, sp_r, s), h, ux, uy, w_m) / SKIP_FRACTION
                sp_gap[s] = g_low if g_low > 0.0 else 0.0
            continue

        # forces on the slave point, its reaction on the master points, then onto the nodes
        Fx = FN * cnx + T * ctx
        Fy = FN * cny + T * cty
        couple = g * T / L
        _add_point_force(f_out, node, rx, ry, Fx, Fy)
        _add_point_force(f_out, na, rax, ray, -(1.0 - xi) * Fx - couple * nx, -(1.0 - xi) * Fy - couple * ny)
        _add_point_force(f_out, nb, rbx, rby, -xi * Fx + couple * nx, -xi * Fy + couple * ny)

    energy_out[0] = e_normal
    energy_out[1] = e_tangent
    energy_out[2] += d_friction
    energy_out[3] += d_damping
