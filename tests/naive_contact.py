"""Plain-NumPy twin of :func:`leafspring.contact.kernels.contact_forces`: slow and obviously right.

Every slave point is tested against *all* segments of its chain (no walk); positions use explicit
rotation matrices and moments use cross products. Same signature and in-place outputs as the kernel,
except that the twin never skips open points: its ``sp_gap`` is always the exact gap, where the
kernel may store a lower bound (>= 0) for open points (see the kernel's Notes).

Segment choice, stated declaratively: the closest point of the chain to the slave point (all
segments tried, clamped projection). If it is a perpendicular foot on segment ``j``, that is the
segment; if it is the first or last point of the chain with the foot outside (by more than
``XI_END_TOL`` in xi on the end segment), the point is off the chain (open); if it is an interior
vertex ``k`` (a wedge with no foot on either adjacent segment), the segment is ``k`` with xi = 0,
the gap is the signed distance to the vertex and the normal points along (point - vertex). (On a
gently curved chain with points near its surface this is what the kernel's walk finds from any
start segment.)
"""
import numpy as np

XI_END_TOL = 1e-9  # as the kernel: xi within this of a chain end counts as on the chain


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _points(X0, q, nodes, offs):
    """Positions (k, 2), arms p - x_node (k, 2)."""
    arms = np.array([_rot(q[3 * i + 2]) @ o for i, o in zip(nodes, offs)]).reshape(-1, 2)
    pos = np.array([X0[i] + q[3 * i:3 * i + 2] for i in nodes]).reshape(-1, 2) + arms
    return pos, arms


def _velocity(v, node, arm):
    w = v[3 * node + 2]
    return v[3 * node:3 * node + 2] + w * np.array([-arm[1], arm[0]])


def _choose_segment(P, p):
    """Local segment index (0-based in the chain) and flag: 'on', 'vertex' or 'off'."""
    A, B = P[:-1], P[1:]
    D = B - A
    xi = np.einsum("ij,ij->i", p - A, D) / np.einsum("ij,ij->i", D, D)
    xc = np.clip(xi, 0.0, 1.0)
    dist = np.linalg.norm(p - A - xc[:, None] * D, axis=1)
    j = int(np.argmin(dist))
    if 0.0 < xc[j] < 1.0 or xc[j] == xi[j]:
        return j, "on"
    k = j + int(xc[j] == 1.0)  # the closest point is vertex k
    if k == 0 or k == len(P) - 1:
        jj = min(k, len(D) - 1)
        if (k == 0 and xi[jj] >= -XI_END_TOL) or (k > 0 and xi[jj] <= 1.0 + XI_END_TOL):
            return jj, "on"  # within round-off of the chain's end: on the chain
        return jj, "off"
    return k, "vertex"


def naive_contact_forces(X0, q, v, dt, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn,
                         mp_node, mp_off, chain_ptr, mu_static, mu_kinetic, v_stribeck,
                         sp_seg, sp_T, sp_gap, sp_xi, sp_status, f_out, energy_out, sp_mu=None):
    """Same contract as the kernel (see its docstring); all-pairs search, NumPy vectors."""
    f_out[:] = 0.0
    Ps, arms_s = _points(X0, q, sp_node, sp_off)
    Pm, arms_m = _points(X0, q, mp_node, mp_off)
    stored_n = stored_t = loss_f = loss_d = 0.0
    for s in range(len(sp_node)):
        first, end = chain_ptr[sp_chain[s]], chain_ptr[sp_chain[s] + 1]
        p = Ps[s]
        jl, flag = _choose_segment(Pm[first:end], p)
        j = first + jl
        sp_seg[s] = j
        a, b = Pm[j], Pm[j + 1]
        L = np.linalg.norm(b - a)
        t = (b - a) / L
        n = np.array([-t[1], t[0]])
        xi = np.dot(p - a, t) / L
        kt, T_old = sp_kt[s], sp_T[s]
        if flag == "off":
            loss_f += T_old ** 2 / (2 * kt)
            sp_T[s], sp_gap[s], sp_xi[s], sp_status[s] = 0.0, np.inf, xi, 0
            continue
        n_seg = n
        if flag == "vertex":  # closest chain point = the vertex a: gap is the signed distance to it
            xi = 0.0
            g = np.linalg.norm(p - a) * (1.0 if np.dot(p - a, n_seg) >= 0 else -1.0)
            if g != 0.0:
                n = (p - a) / g
            t = np.array([n[1], -n[0]])
        else:
            g = np.dot(p - (a + xi * (b - a)), n)
        va = _velocity(v, mp_node[j], arms_m[j])
        vb = _velocity(v, mp_node[j + 1], arms_m[j + 1])
        dv = _velocity(v, sp_node[s], arms_s[s]) - ((1 - xi) * va + xi * vb)
        gdot = np.dot(dv, n)
        seg_rate = np.dot(vb - va, n_seg) / L  # angular velocity of the segment
        vt = np.dot(dv, t) + g * seg_rate
        FN = 0.0
        if g < 0:
            stored_n += 0.5 * sp_kn[s] * g ** 2
            FN = max(0.0, -sp_kn[s] * g - sp_cn[s] * gdot)
            loss_d += -(FN + sp_kn[s] * g) * gdot * dt
        trial = T_old - kt * vt * dt
        if v_stribeck > 0:
            mu = mu_kinetic + (mu_static - mu_kinetic) * np.exp(-abs(vt) / v_stribeck)
        else:
            mu = mu_kinetic
        if sp_mu is not None:
            mu = mu * sp_mu[s]
        if FN > 0 and abs(trial) <= mu * FN:
            T, status = trial, 1
        elif FN > 0:
            T, status = np.sign(trial) * mu * FN, 2
        else:
            T, status = 0.0, 0
        loss_f += -0.5 * (T_old + T) * (T - trial) / kt
        stored_t += T ** 2 / (2 * kt)
        sp_T[s], sp_gap[s], sp_xi[s], sp_status[s] = T, g, xi, status
        if FN == 0:
            continue
        F = FN * n + T * t
        Fa = -(1 - xi) * F - (g * T / L) * n_seg
        Fb = -xi * F + (g * T / L) * n_seg
        for node, arm, Fp in ((sp_node[s], arms_s[s], F), (mp_node[j], arms_m[j], Fa),
                              (mp_node[j + 1], arms_m[j + 1], Fb)):
            f_out[3 * node:3 * node + 2] += Fp
            f_out[3 * node + 2] += _cross(arm, Fp)
    energy_out[0] = stored_n
    energy_out[1] = stored_t
    energy_out[2] += loss_f
    energy_out[3] += loss_d
