"""2-D corotational Timoshenko beam element: numba kernels on plain arrays.

Element (Crisfield, *Non-linear Finite Element Analysis of Solids and
Structures*, Vol. 1, 1991, ch. 7; Battini & Pacoste 2002): two nodes with
(ux, uy, theta); the local frame follows the chord, so rigid rotations of any
size produce no strain (exact under large rotations). Local deformations:

    u_l  = l - l0                               axial elongation
    th1l = th1 - a,  th2l = th2 - a             nodal rotations relative to the chord,
                                                a = rotation of the chord from its initial direction

Linear Timoshenko element with one-point (reduced) integration, which is free of
shear locking (Hughes, *The Finite Element Method*, 1987, sec. 5.3):

    eps = u_l / l0,  kappa = (th2l - th1l) / l0,  gamma = -(th1l + th2l) / 2
    N = EA eps,      M = EI kappa,                Q = kGA gamma
    strain energy  U = l0/2 (EA eps^2 + EI kappa^2 + kGA gamma^2)
    local forces   p = [N, -M - Q l0/2, M - Q l0/2]   conjugate to (u_l, th1l, th2l)
    global forces  f = B^T p,  B = d(u_l, th1l, th2l)/d(u1x, u1y, th1, u2x, u2y, th2)

Stiffness-proportional (Rayleigh beta) damping acts on the local deformation
rates d = B w: p_d = beta * K_l d_f. The velocity w = v - phi v_ref is relative to a reference field
(phi v_ref, the rig's imposed motion; phi = 0: the absolute velocity), and d_f is d itself (``beta_a`` = 1,
classic Rayleigh beta, dissipation rate d . p_d >= 0) or d through a first-order low-pass filter,
d_f <- d_f + beta_a (d - d_f) with beta_a = 1 - exp(-dt / tau) (the frequency-range damping of
``leafspring.fem.rig.damping``: the filter takes the damping off the fast modes the time step resolves).
The damping power reported is the work rate with the absolute velocity, p_d . (B v); with the filter, whose
force lags the rates, at the step's midpoint: (p_d(n) + p_d(n-1))/2 . B v(n-1/2), so that summed over the
steps it is p_d(n) . B (v(n-1/2) + v(n+1/2))/2, the booking of every other force (``fem.solver.explicit``).
"""
from __future__ import annotations

import numpy as np
from numba import njit


# atan of Cephes (S. L. Moshier, Cephes Math Library, atan.c): range reduction to |x| <= 0.66 and a
# (4, 5) rational approximation; relative error ~1e-16 over the reals. About twice as fast as libm's atan2
# here, which was half the element's cost.
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 = 1.5707963267948966 + _MOREBITS


@njit(cache=True, inline="always")
def _atan(x):
    neg = x < 0.0
    if neg:
        x = -x
    if x > _T3P8:
        y = 0.5 * np.pi
        extra = _MOREBITS
        x = -1.0 / x
    elif x <= 0.66:
        y = 0.0
        extra = 0.0
    else:
        y = 0.25 * np.pi
        extra = 0.5 * _MOREBITS
        x = (x - 1.0) / (x + 1.0)
    z = x * x
    p = ((((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z
          - 1.228866684490136173410e2) * z - 6.485021904942025371773e1)
    q = (((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z
          + 4.853903996359136964868e2) * z + 1.945506571482613964425e2)
    y = y + (x * (z * p / q) + x + extra)
    return -y if neg else y


@njit(cache=True, inline="always")
def _atan2(y, x):
    """atan2 for a chord's rotation from its initial direction (result in (-pi, pi])."""
    if x > 0.0:
        return _atan(y / x)
    if x < 0.0:
        return _atan(y / x) + (np.pi if y >= 0.0 else -np.pi)
    return 0.5 * np.pi if y > 0.0 else (-0.5 * np.pi if y < 0.0 else 0.0)


# fast-math without 'nnan'/'ninf': NaN and inf still propagate, so the integrator's NaN check keeps working;
# the NumPy twin still agrees to 1e-12 (tests/test_fem_core.py)
@njit(cache=True)
def internal_forces(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, f, out):
    """:func:`internal_forces_relative` with the damping on the absolute velocity and no filter (Rayleigh beta).

    The empty reference field and filter state are zero-size views of ``f``: no allocation per call."""
    none = f[:0]
    internal_forces_relative(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, 1.0, none, 0.0, none.reshape((0, 6)),
                             f, out)


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def internal_forces_relative(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, phi, v_ref, d_f, f, out):
    """Internal (elastic + damping) nodal forces of all elements.

    Parameters
    ----------
    X0 : ndarray, shape (n_nodes, 2), [m]       initial node positions
    q, v : ndarray, shape (3 n_nodes,)          displacements [m, rad] and velocities [m/s, rad/s]
    conn : ndarray, shape (n_elem, 2), int64
    l0 : ndarray, shape (n_elem,), [m]          initial lengths; c0, s0 the initial chord direction cosines
    EA, EI, GAs : ndarray, shape (n_elem,)      [N], [N m^2], [N]
    beta : float, [s]                           stiffness-proportional damping coefficient (0 = none)
    beta_a : float, [-]                         low-pass weight of the damping's deformation rates (1 = no filter)
    phi : ndarray, shape (3 n_nodes,) or (0,)   reference velocity field per unit v_ref (empty: none)
    v_ref : float                               scale of the reference field (the clamp velocity) [m/s]
    d_f : ndarray, shape (n_elem, 6)            IN/OUT: filtered deformation rates [:, :3] and the last damping
                                                forces [:, 3:] (used when beta_a < 1)
    f : ndarray, shape (3 n_nodes,)             OUT: internal force vector (zeroed here)
    out : ndarray, shape (2,)                   OUT: [strain energy U [J], damping power [W]]
    """
    f[:] = 0.0
    U = 0.0
    P = 0.0
    for e in range(conn.shape[0]):
        i = conn[e, 0]
        j = conn[e, 1]
        x1 = X0[i, 0] + q[3 * i]
        y1 = X0[i, 1] + q[3 * i + 1]
        x2 = X0[j, 0] + q[3 * j]
        y2 = X0[j, 1] + q[3 * j + 1]
        dx = x2 - x1
        dy = y2 - y1
        l = np.sqrt(dx * dx + dy * dy)
        il = 1.0 / l
        c = dx * il
        s = dy * il
        # chord rotation from its initial direction (robust for any angle in (-pi, pi)), from the chord vector
        # itself (atan2 is scale free): the angle's chain of dependent operations then starts before the square
        # root and the division by l, which run beside it (the element with band damping took ~40 % less time)
        a = _atan2(c0[e] * dy - s0[e] * dx, c0[e] * dx + s0[e] * dy)
        L0 = l0[e]
        ul = l - L0
        t1 = q[3 * i + 2] - a
        t2 = q[3 * j + 2] - a
        ka = EA[e] / L0
        kb = EI[e] / L0
        ks = GAs[e] * L0 / 4.0
        # local forces conjugate to (u_l, t1, t2)
        pN = ka * ul
        pm = kb * (t2 - t1)
        ps = ks * (t1 + t2)
        p1 = -pm + ps
        p2 = pm + ps
        U += 0.5 * ka * ul * ul + 0.5 * kb * (t2 - t1) ** 2 + 0.5 * ks * (t1 + t2) ** 2
        if beta > 0.0:
            # deformation rates d = B v
            vi0 = v[3 * i]
            vi1 = v[3 * i + 1]
            vj0 = v[3 * j]
            vj1 = v[3 * j + 1]
            dul = c * (vj0 - vi0) + s * (vj1 - vi1)
            da = (c * (vj1 - vi1) - s * (vj0 - vi0)) * il
            dt1 = v[3 * i + 2] - da
            dt2 = v[3 * j + 2] - da
            rul = dul
            rt1 = dt1
            rt2 = dt2
            if phi.shape[0] > 0:
                # rates relative to the reference field: d - B phi v_ref
                wi0 = phi[3 * i] * v_ref
                wi1 = phi[3 * i + 1] * v_ref
                wj0 = phi[3 * j] * v_ref
                wj1 = phi[3 * j + 1] * v_ref
                wa = (c * (wj1 - wi1) - s * (wj0 - wi0)) * il
                rul = dul - (c * (wj0 - wi0) + s * (wj1 - wi1))
                rt1 = dt1 - (phi[3 * i + 2] * v_ref - wa)
                rt2 = dt2 - (phi[3 * j + 2] * v_ref - wa)
            if beta_a < 1.0:
                d_f[e, 0] += beta_a * (rul - d_f[e, 0])
                d_f[e, 1] += beta_a * (rt1 - d_f[e, 1])
                d_f[e, 2] += beta_a * (rt2 - d_f[e, 2])
                rul = d_f[e, 0]
                rt1 = d_f[e, 1]
                rt2 = d_f[e, 2]
            dN = beta * ka * rul
            dm = beta * kb * (rt2 - rt1)
            ds = beta * ks * (rt1 + rt2)
            d1 = -dm + ds
            d2 = dm + ds
            if beta_a < 1.0:
                P += 0.5 * ((dN + d_f[e, 3]) * dul + (d1 + d_f[e, 4]) * dt1 + (d2 + d_f[e, 5]) * dt2)
                d_f[e, 3] = dN
                d_f[e, 4] = d1
                d_f[e, 5] = d2
            else:
                P += dN * dul + d1 * dt1 + d2 * dt2
            pN += dN
            p1 += d1
            p2 += d2
        # f = B^T p
        fs = (p1 + p2) * il
        fx = c * pN + s * fs
        fy = s * pN - c * fs
        f[3 * i] -= fx
        f[3 * i + 1] -= fy
        f[3 * i + 2] += p1
        f[3 * j] += fx
        f[3 * j + 1] += fy
        f[3 * j + 2] += p2
    out[0] = U
    out[1] = P


def element_frames(X0, conn):
    """Initial lengths and chord direction cosines of the elements: (l0, c0, s0), each shape (n_elem,)."""
    d = X0[conn[:, 1]] - X0[conn[:, 0]]
    l0 = np.hypot(d[:, 0], d[:, 1])
    return l0, d[:, 0] / l0, d[:, 1] / l0


def local_stiffness(l0, EA, EI, GAs):
    """Small-strain element stiffness matrices in the local frame, shape (n_elem, 6, 6).

    DOF order (u1, v1, th1, u2, v2, th2); obtained as B0^T K_l B0 of the kernel's
    deformation modes, so it is exactly the kernel's tangent at the initial state.
    """
    ne = len(l0)
    K = np.zeros((ne, 6, 6))
    B = np.zeros((ne, 3, 6))
    B[:, 0, 0], B[:, 0, 3] = -1.0, 1.0
    B[:, 1, 1], B[:, 1, 4], B[:, 1, 2] = 1.0 / l0, -1.0 / l0, 1.0
    B[:, 2, 1], B[:, 2, 4], B[:, 2, 5] = 1.0 / l0, -1.0 / l0, 1.0
    ka, kb, ks = EA / l0, EI / l0, GAs * l0 / 4.0
    Kl = np.zeros((ne, 3, 3))
    Kl[:, 0, 0] = ka
    Kl[:, 1, 1] = kb + ks
    Kl[:, 2, 2] = kb + ks
    Kl[:, 1, 2] = Kl[:, 2, 1] = -kb + ks
    K = np.einsum("eai,eab,ebj->eij", B, Kl, B)
    return K
