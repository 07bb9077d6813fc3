"""Plain-NumPy twin of :func:`leafspring.fem.solver.beam.internal_forces`: slow and obviously right.

Every element is written out the textbook way (Crisfield 1991, vol. 1, sec. 7.3; Battini & Pacoste 2002):

* current chord vector ``d = x2 - x1``, length ``l``, direction ``e1 = d / l``, normal ``e2 = (-s, c)``;
* chord rotation ``a`` = angle between the initial and current chord, taken as the argument of the
  complex ratio (c + i s) / (c0 + i s0) (a different formula from the kernel's arctan2 of a cross/dot pair);
* local deformations ``d_l = (u_l, t1, t2) = (l - l0, th1 - a, th2 - a)``;
* ``B = d d_l / d q_e`` (3 x 6), built explicitly from d l / d q_e = (-e1, 0, e1, 0) and
  d a / d q_e = (-e2 / l, 0, e2 / l, 0) (so d t_k / d q_e = unit vector of th_k - d a / d q_e);
* local stiffness ``K_l`` (3 x 3) of the linear Timoshenko element with one-point integration
  (Hughes 1987, sec. 5.3): strain energy U = 1/2 d_l^T K_l d_l with
  eps = u_l/l0, kappa = (t2 - t1)/l0, gamma = -(t1 + t2)/2, i.e.
  K_l = EA/l0 [1,0,0] x [1,0,0] + EI/l0 [0,-1,1] x [0,-1,1] + kGA l0/4 [0,1,1] x [0,1,1];
* local forces ``p = K_l d_l + beta K_l (B v)``; element forces ``f_e = B^T p``, assembled with np.add.at;
* strain energy ``sum 1/2 d_l^T K_l d_l``; damping power ``sum (B v)^T beta K_l (B v)``.

Two forms, both asserted equal to the kernel: :func:`naive_internal_forces_loop` goes element by element
(a 3 x 6 B, a 3 x 3 K_l, ``B.T @ p``, np.add.at), the literal textbook loop; :func:`naive_internal_forces`
does the same vectorised over elements (arrays of B and K_l, one einsum each), the fast-as-NumPy-gets
baseline of ``benchmarks/bench_kernel.py``. Same signature and in-place outputs as the kernel.
"""
import numpy as np


def element_B(X0, q, conn, c0, s0):
    """Per element: B (n_elem, 3, 6), local deformations d_l (n_elem, 3), current length l (n_elem,)."""
    i, j = conn[:, 0], conn[:, 1]
    Q = q.reshape(-1, 3)
    x1 = X0[i] + Q[i, :2]
    x2 = X0[j] + Q[j, :2]
    d = x2 - x1
    l = np.sqrt(np.sum(d * d, axis=1))
    e1 = d / l[:, None]
    e2 = np.column_stack([-e1[:, 1], e1[:, 0]])
    a = np.angle((e1[:, 0] + 1j * e1[:, 1]) / (c0 + 1j * s0))
    dl = np.column_stack([l, Q[i, 2] - a, Q[j, 2] - a])
    ne = len(conn)
    dl_dq = np.zeros((ne, 6))
    dl_dq[:, 0:2] = -e1
    dl_dq[:, 3:5] = e1
    da_dq = np.zeros((ne, 6))
    da_dq[:, 0:2] = -e2 / l[:, None]
    da_dq[:, 3:5] = e2 / l[:, None]
    B = np.zeros((ne, 3, 6))
    B[:, 0, :] = dl_dq
    B[:, 1, :] = -da_dq
    B[:, 1, 2] += 1.0
    B[:, 2, :] = -da_dq
    B[:, 2, 5] += 1.0
    return B, dl, l


def element_Kl(l0, EA, EI, GAs):
    """Local stiffness of every element (n_elem, 3, 3), conjugate to (u_l, t1, t2)."""
    axial = np.array([1.0, 0.0, 0.0])
    bend = np.array([0.0, -1.0, 1.0])
    shear = np.array([0.0, 1.0, 1.0])
    return ((EA / l0)[:, None, None] * np.outer(axial, axial)
            + (EI / l0)[:, None, None] * np.outer(bend, bend)
            + (GAs * l0 / 4.0)[:, None, None] * np.outer(shear, shear))


def naive_internal_forces(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, f, out):
    """Same contract as ``leafspring.fem.solver.beam.internal_forces`` (fills ``f`` (3n,) and ``out`` = [U, P])."""
    B, dl, _ = element_B(X0, q, conn, c0, s0)
    dl = dl - np.column_stack([l0, np.zeros_like(l0), np.zeros_like(l0)])  # u_l = l - l0
    Kl = element_Kl(l0, EA, EI, GAs)
    p = np.einsum("eab,eb->ea", Kl, dl)
    U = 0.5 * np.einsum("ea,ea->", dl, p)
    P = 0.0
    dofs = np.column_stack([3 * conn[:, 0], 3 * conn[:, 0] + 1, 3 * conn[:, 0] + 2,
                            3 * conn[:, 1], 3 * conn[:, 1] + 1, 3 * conn[:, 1] + 2])
    if beta > 0.0:
        rate = np.einsum("eai,ei->ea", B, v[dofs])  # d = B v
        pd = beta * np.einsum("eab,eb->ea", Kl, rate)
        P = np.einsum("ea,ea->", rate, pd)
        p = p + pd
    fe = np.einsum("eai,ea->ei", B, p)  # B^T p
    f[:] = 0.0
    np.add.at(f, dofs, fe)
    out[0] = U
    out[1] = P
    return f


def naive_internal_forces_loop(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, f, out):
    """Same contract as ``leafspring.fem.solver.beam.internal_forces``, one element at a time."""
    f[:] = 0.0
    U = P = 0.0
    for e, (i, j) in enumerate(conn):
        dofs = np.array([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2])
        x1 = X0[i] + q[3 * i:3 * i + 2]
        x2 = X0[j] + q[3 * j:3 * j + 2]
        l = np.linalg.norm(x2 - x1)
        e1 = (x2 - x1) / l
        e2 = np.array([-e1[1], e1[0]])
        a = np.angle(complex(e1[0], e1[1]) / complex(c0[e], s0[e]))
        d_l = np.array([l - l0[e], q[3 * i + 2] - a, q[3 * j + 2] - a])
        dl_dq = np.concatenate([-e1, [0.0], e1, [0.0]])
        da_dq = np.concatenate([-e2 / l, [0.0], e2 / l, [0.0]])
        B = np.vstack([dl_dq, np.eye(6)[2] - da_dq, np.eye(6)[5] - da_dq])
        Kl = element_Kl(l0[e:e + 1], EA[e:e + 1], EI[e:e + 1], GAs[e:e + 1])[0]
        p = Kl @ d_l
        U += 0.5 * d_l @ p
        if beta > 0.0:
            rate = B @ v[dofs]
            pd = beta * Kl @ rate
            P += rate @ pd
            p = p + pd
        np.add.at(f, dofs, B.T @ p)
    out[0] = U
    out[1] = P
    return f


def assembled_linear_stiffness(X0, conn, EA, EI, GAs, l0=None):
    """Global small-strain stiffness (3n, 3n) = sum_e T_e^T K_e T_e, with B at q = 0 built above."""
    d = X0[conn[:, 1]] - X0[conn[:, 0]]
    l0 = np.hypot(d[:, 0], d[:, 1]) if l0 is None else l0
    c0, s0 = d[:, 0] / l0, d[:, 1] / l0
    B, _, _ = element_B(X0, np.zeros(3 * len(X0)), conn, c0, s0)
    Ke = np.einsum("eai,eab,ebj->eij", B, element_Kl(l0, EA, EI, GAs), B)
    n = 3 * len(X0)
    K = np.zeros((n, n))
    dofs = np.column_stack([3 * conn[:, 0] + k for k in range(3)] + [3 * conn[:, 1] + k for k in range(3)])
    for e in range(len(conn)):
        K[np.ix_(dofs[e], dofs[e])] += Ke[e]
    return K


def naive_internal_forces_relative(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, phi, v_ref, d_f, f, out):
    """Same contract as ``leafspring.fem.solver.beam.internal_forces_relative``: the damping acts on B (v - phi v_ref),
    low-passed (d_f <- d_f + beta_a (d - d_f)) when beta_a < 1; its power is reported with the absolute B v."""
    naive_internal_forces(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, 0.0, f, out)  # the elastic part
    if beta <= 0.0:
        return f
    B, _, _ = element_B(X0, q, conn, c0, s0)
    dofs = np.column_stack([3 * conn[:, 0], 3 * conn[:, 0] + 1, 3 * conn[:, 0] + 2,
                            3 * conn[:, 1], 3 * conn[:, 1] + 1, 3 * conn[:, 1] + 2])
    w = v - (phi * v_ref if phi.size else 0.0)
    rate = np.einsum("eai,ei->ea", B, w[dofs])
    if beta_a < 1.0:
        d_f[:, :3] += beta_a * (rate - d_f[:, :3])
        rate = d_f[:, :3]
    pd = beta * np.einsum("eab,eb->ea", element_Kl(l0, EA, EI, GAs), rate)
    np.add.at(f, dofs, np.einsum("eai,ea->ei", B, pd))
    absolute = np.einsum("eai,ei->ea", B, v[dofs])
    if beta_a < 1.0:  # midpoint booking of the lagging filtered force
        out[1] = np.einsum("ea,ea->", absolute, 0.5 * (pd + d_f[:, 3:]))
        d_f[:, 3:] = pd
    else:
        out[1] = np.einsum("ea,ea->", absolute, pd)
    return f
