"""Contact kernels: naive twin, block on a plane, objectivity, no tension, energy identity, Stribeck.

All drivers here are kernel-level (plain arrays, a few lines of explicit integration in the test).
"""
import numpy as np
import pytest
from numba import njit

from leafspring.contact.kernels import OPEN, SLIP, STICK, contact_forces
from leafspring.contact.model import (ContactSet, FrictionLaw, max_penetration, penalty_stiffness)

from naive_contact import naive_contact_forces


def cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


# ---------------------------------------------------------------------------------------------
# random configurations: curved master chains on rotated nodes, slave points near their surface
# ---------------------------------------------------------------------------------------------

def random_case(seed, n_master=9, n_slave=10, cn_scale=1e3):
    """Two master chains (a hump and a valley) and slave points, all rotated by a random angle.

    Slave points 0 and 1 lie beyond the ends of the chains, 2 and 3 just below an interior vertex,
    the others at random places along the segments, within -0.3 .. +0.15 mm of the surface.

    Returns a dict with the kernel's arguments (state arrays are fresh copies on every call of
    ``args``) plus ``X0``, ``q``, ``v``, ``dt``.
    """
    rng = np.random.default_rng(seed)
    psi = rng.uniform(0, 2 * np.pi)
    Q = rot(psi)
    h = 0.02
    X, TH, mp_node, mp_off, chain_ptr = [], [], [], [], [0]
    for c, radius in enumerate((1.5, -2.0)):
        xs = np.linspace(-0.4, 0.4, n_master)
        base = np.c_[xs, -xs ** 2 / (2 * radius) + 0.1 * c]
        slope = np.arctan(-xs / radius)
        for x, th in zip(base, slope):
            mp_node.append(len(X))
            mp_off.append((0.0, h / 2))
            X.append(Q @ x)
            TH.append(psi + th + rng.normal(0, 0.05))
        chain_ptr.append(len(mp_node))
    mp_node, mp_off = np.array(mp_node), np.array(mp_off)
    chain_ptr = np.array(chain_ptr)
    Xm = np.array(X)
    Pm = Xm[mp_node] + np.array([rot(TH[i]) @ o for i, o in zip(mp_node, mp_off)])

    sp_node, sp_off, sp_chain, seg_true = [], [], [], []
    for s in range(n_slave):
        c = s % 2
        first, last = chain_ptr[c], chain_ptr[c + 1] - 2
        if s < 2:  # off the chain: beyond the first or last point
            a, b = (Pm[first], Pm[first + 1]) if s == 0 else (Pm[last + 1], Pm[last])
            t = (b - a) / np.linalg.norm(b - a)
            target = a - 0.01 * t + 1e-5 * np.array([-t[1], t[0]])
            j = first if s == 0 else last
        elif s < 4:  # just below an interior vertex: of a hump (two feet, s=2), of a valley (none, s=3)
            turn = np.array([cross2(Pm[k] - Pm[k - 1], Pm[k + 1] - Pm[k])
                             for k in range(first + 1, last + 1)])
            j = first + 1 + rng.choice(np.flatnonzero(turn < 0 if s == 2 else turn > 0))
            nrm = sum(np.array([-d[1], d[0]]) / np.linalg.norm(d)
                      for d in (Pm[j] - Pm[j - 1], Pm[j + 1] - Pm[j]))  # bisector of the normals
            nrm /= np.linalg.norm(nrm)
            target = Pm[j] - 1e-4 * nrm
            if s == 2:  # off the bisector (where both gaps tie), still within the overlap of the feet
                lengths = [np.linalg.norm(Pm[k + 1] - Pm[k]) for k in (j - 1, j)]
                alpha = abs(np.arcsin(turn[j - first - 1] / np.prod(lengths)))  # kink angle
                target += rng.choice([-1, 1]) * rng.uniform(0.2, 0.4) * 1e-4 * alpha * np.array([nrm[1], -nrm[0]])
        else:
            j = rng.integers(first, last + 1)
            a, b = Pm[j], Pm[j + 1]
            t = (b - a) / np.linalg.norm(b - a)
            target = a + rng.uniform(0, 1) * (b - a) + rng.uniform(-3e-4, 1.5e-4) * np.array([-t[1], t[0]])
        off = np.array([rng.uniform(-0.01, 0.01), -h / 2])
        th = psi + rng.normal(0, 0.3)
        sp_node.append(len(X))
        sp_off.append(off)
        sp_chain.append(c)
        seg_true.append(j)
        X.append(target - rot(th) @ off)
        TH.append(th)
    X, TH = np.array(X), np.array(TH)
    n = len(X)
    X0 = X + rng.normal(0, 0.01, X.shape)
    q = np.zeros(3 * n)
    q[0::3], q[1::3], q[2::3] = X[:, 0] - X0[:, 0], X[:, 1] - X0[:, 1], TH
    v = np.zeros(3 * n)
    v[0::3], v[1::3], v[2::3] = rng.normal(0, 0.05, n), rng.normal(0, 0.05, n), rng.normal(0, 0.5, n)
    ns = n_slave
    kn = 1e8 * rng.uniform(0.5, 2, ns)
    kt = 5e7 * rng.uniform(0.5, 2, ns)
    cn = cn_scale * rng.uniform(0, 1, ns) * (rng.uniform(size=ns) < 0.5)
    seg0 = np.array(seg_true)
    pick = rng.integers(0, 3, ns)  # 0: unlocated, 1: right segment, 2: a neighbour
    for s in range(ns):
        c = sp_chain[s]
        if pick[s] == 0:
            seg0[s] = -1
        elif pick[s] == 2:
            seg0[s] = np.clip(seg0[s] + rng.choice([-1, 1]), chain_ptr[c], chain_ptr[c + 1] - 2)
    T0 = rng.uniform(-1.3, 1.3, ns) * 0.3 * kn * 2e-4
    return dict(X0=X0, q=q, v=v, dt=1e-5, sp_node=np.array(sp_node), sp_off=np.array(sp_off),
                sp_chain=np.array(sp_chain), sp_kn=kn, sp_kt=kt, sp_cn=cn, mp_node=mp_node,
                mp_off=mp_off, chain_ptr=chain_ptr, seg0=seg0, T0=T0)


def state_of(case):
    ns = len(case["sp_node"])
    return [case["seg0"].copy(), case["T0"].copy(), np.zeros(ns), np.zeros(ns), np.zeros(ns, np.int8)]


def call(fn, case, q, v, dt, law, st, energy):
    f = np.zeros(len(q))
    fn(case["X0"], q, v, dt, case["sp_node"], case["sp_off"], case["sp_chain"], case["sp_kn"],
       case["sp_kt"], case["sp_cn"], case["mp_node"], case["mp_off"], case["chain_ptr"],
       *law, *st, f, energy)
    return f


def assert_matches_twin(f_k, f_n, e_k, e_n, st_k, st_n):
    """Kernel outputs equal the twin's; for open points on the chain the kernel's gap may be a
    lower bound >= 0 of the twin's exact gap (skipped points), and their segment and xi may be those
    of their last evaluation."""
    scale = np.abs(f_n).max()
    np.testing.assert_allclose(f_k, f_n, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(e_k, e_n, rtol=1e-12, atol=1e-12 * np.abs(e_n).max())
    np.testing.assert_array_equal(st_k[4], st_n[4])  # status
    np.testing.assert_allclose(st_k[1], st_n[1], rtol=1e-12, atol=1e-12 * np.abs(st_n[1]).max())  # T
    gap_k, gap_n = st_k[2], st_n[2]
    exact = (st_n[4] != OPEN) | ~np.isfinite(gap_n) | (gap_n <= 0)
    np.testing.assert_array_equal(st_k[0][exact], st_n[0][exact])  # segment
    for a, b in ((gap_k, gap_n), (st_k[3], st_n[3])):  # gap, xi
        np.testing.assert_allclose(a[exact], b[exact], rtol=1e-12, atol=1e-12 * np.abs(b[np.isfinite(b)]).max())
    lower = ~exact
    tol = 1e-12 * np.abs(gap_n[np.isfinite(gap_n)]).max()
    assert np.all(gap_k[lower] >= 0.0) and np.all(gap_k[lower] <= gap_n[lower] + tol)


@pytest.mark.parametrize("seed", range(6))
def test_kernel_equals_naive_twin(seed):
    case = random_case(seed)
    law = (0.35, 0.25, 0.02)
    st_k, st_n = state_of(case), state_of(case)
    e_k, e_n = np.zeros(4), np.zeros(4)
    q, v, dt = case["q"].copy(), case["v"], case["dt"]
    seen = set()
    for step in range(4):  # a few steps: the state carried between calls must agree too
        f_k = call(contact_forces, case, q, v, dt, law, st_k, e_k)
        f_n = call(naive_contact_forces, case, q, v, dt, law, st_n, e_n)
        if step == 0:  # the point under the valley vertex has no foot: clamped to the vertex, pressed
            assert st_k[3][3] == 0.0 and st_k[2][3] < 0 and st_k[4][3] != OPEN
            np.testing.assert_array_equal(st_k[0], st_n[0])  # from any start segment, the twin's segment
        assert_matches_twin(f_k, f_n, e_k, e_n, st_k, st_n)
        seen |= set(st_k[4].tolist())
        dt = 20 * case["dt"]  # move on (points slide, some cross segments), v dt = the motion of the step
        q = q + dt * v
    assert seen == {OPEN, STICK, SLIP}, seen  # the comparison covered open, stick and slip points
    assert np.isinf(st_k[2][:2]).all()  # the two points placed beyond the chain ends are off


# ---------------------------------------------------------------------------------------------
# a block (one slave node) on fixed master chains, explicit central difference in the test
# ---------------------------------------------------------------------------------------------

def run_block(chain, force, n_steps, dt, law, mass=1.0, inertia=1e-4, k_rot=0.0, off=(0.0, 0.0),
              x0=(0.0, 0.0), kn=1e7, kt=1e6, cn=0.0, Q=np.eye(2)):
    """Slave node 0 (mass, inertia, torsion spring to ground) pressed on fixed chain points.

    ``force(t)`` gives the external (fx, fy, m) on the slave node in the unrotated frame; the whole
    setup (chain, offsets, start point, forces) is rotated by ``Q``. Returns histories.
    """
    chain = np.asarray(chain, float)
    nm = len(chain)
    X0 = np.vstack([Q @ np.asarray(x0, float), chain @ Q.T])
    n = nm + 1
    args = (np.array([0]), (Q @ np.asarray(off, float))[None, :], np.array([0]), np.array([kn]),
            np.array([kt]), np.array([cn]), np.arange(1, n), np.zeros((nm, 2)), np.array([0, nm]),
            *law)
    seg, T, gap, xi, status = np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8)
    e = np.zeros(4)
    q, v, f = np.zeros(3 * n), np.zeros(3 * n), np.zeros(3 * n)
    M = np.array([mass, mass, inertia])
    contact_forces(X0, q, v, dt, *args, seg, T, gap, xi, status, f, e)
    e_start = e.copy()
    hist = {k: [] for k in ("t", "q", "f", "T", "gap", "seg", "status", "e", "work")}
    work = 0.0
    for k in range(n_steps):
        t = k * dt
        fe = np.asarray(force(t), float)
        fe = np.r_[Q @ fe[:2], fe[2]]
        f_old = f[:3].copy()
        v[:3] += dt * (fe + f[:3] - np.r_[0, 0, k_rot * q[2]]) / M
        dq = dt * v[:3]
        q[:3] += dq
        contact_forces(X0, q, v, dt, *args, seg, T, gap, xi, status, f, e)
        work -= 0.5 * (f_old + f[:3]) @ dq  # work done on the contact by the block
        for key, val in (("t", t + dt), ("q", q[:3].copy()), ("f", f[:3].copy()), ("T", T[0]),
                         ("gap", gap[0]), ("seg", seg[0]), ("status", status[0]), ("e", e.copy()),
                         ("work", work)):
            hist[key].append(val)
    out = {k: np.array(val) for k, val in hist.items()}
    out["e_start"] = e_start
    return out


FLAT = [(-1.0, 0.0), (1.0, 0.0)]


def test_block_sticks_then_slips_at_mu_N_and_dissipates_mu_N_slip():
    mu, N, kn, kt, dt = 0.3, 1000.0, 1e7, 1e6, 2e-5
    rate, hold = 600.0, 1.2 * mu * N  # tangential ramp [N/s] up to 1.2 mu N, then held
    law = FrictionLaw.coulomb(mu).kernel_args()
    n_steps = int(0.65 / dt)
    h = run_block(FLAT, lambda t: (min(rate * t, hold), -N, 0.0), n_steps, dt, law,
                  x0=(0.0, -N / kn), kn=kn, kt=kt, cn=2 * 0.5 * np.sqrt(kn))
    T_app = np.minimum(rate * h["t"], hold)
    x = h["q"][:, 0]
    first_slip = int(np.argmax(h["status"] == SLIP))
    assert first_slip > 0 and np.all(h["status"][:first_slip] == STICK)
    # stick: only the elastic pre-slip of the tangential penalty, x = T / k_t
    pre = slice(0, first_slip)
    assert np.max(np.abs(x[pre] - T_app[pre] / kt)) < 0.01 * mu * N / kt
    assert np.all(h["e"][pre, 2] == 0.0)
    # slip starts when the applied force reaches mu N
    assert T_app[first_slip] == pytest.approx(mu * N, rel=0.01)
    # dissipation = mu N x plastic slip (total slide minus the elastic part T / k_t)
    slip = x[-1] + h["T"][-1] / kt
    assert slip > 100 * mu * N / kt  # a real slide, not just pre-slip
    assert h["e"][-1, 2] == pytest.approx(mu * N * slip, rel=0.01)
    assert h["T"][-1] == pytest.approx(-mu * N, rel=1e-9)


def test_frictionless_block_slides_freely():
    N, P, dt, n = 1000.0, 10.0, 2e-5, 2000
    h = run_block(FLAT, lambda t: (P, -N, 0.0), n, dt, FrictionLaw.coulomb(0.0).kernel_args(),
                  x0=(0.0, -N / 1e7))
    assert np.all(h["f"][:, 0] == 0.0) and np.all(h["T"] == 0.0)
    assert np.all(h["e"][:, 1] == 0.0) and np.all(h["e"][:, 2] == 0.0)
    t = h["t"]
    assert h["q"][-1, 0] == pytest.approx(0.5 * P * t[-1] ** 2, rel=1e-3)


KINKED = [(-0.05, 0.0), (0.05, 4e-4), (0.15, 1e-4), (0.25, 3e-4)]  # a hump vertex then a valley vertex


def _slide_over_kinks(Q):
    mu, N, kn, dt = 0.3, 1000.0, 1e7, 2e-5
    return run_block(KINKED, lambda t: (1.5 * mu * N, -N, 0.0), 2600, dt,
                     FrictionLaw(0.35, 0.3, 0.05).kernel_args(), off=(0.0, -0.005),
                     x0=(0.0, 0.005 + 2e-4 - N / kn), k_rot=1e3, kn=kn, cn=50.0, Q=Q)


def test_sliding_across_segments_is_objective_under_60_degree_rotation():
    Q = rot(np.pi / 3)
    a, b = _slide_over_kinks(np.eye(2)), _slide_over_kinks(Q)
    assert set(a["seg"].tolist()) == {0, 1, 2}  # crossed both segment boundaries
    assert np.mean(a["status"] == SLIP) > 0.9
    np.testing.assert_array_equal(a["seg"], b["seg"])
    np.testing.assert_array_equal(a["status"], b["status"])
    np.testing.assert_allclose(b["q"][:, :2], a["q"][:, :2] @ Q.T, atol=1e-9 * np.abs(a["q"][:, 0]).max())
    np.testing.assert_allclose(b["q"][:, 2], a["q"][:, 2], atol=1e-9)
    np.testing.assert_allclose(b["f"][:, :2], a["f"][:, :2] @ Q.T, atol=1e-7 * np.abs(a["f"]).max())
    np.testing.assert_allclose(b["e"], a["e"], rtol=1e-7, atol=1e-9 * a["e"].max())
    # the slide's own energy balance: work on the contact = stored + dissipated, within 1 %
    assert a["work"][-1] == pytest.approx(a["e"][-1].sum() - a["e_start"].sum(), rel=0.01)


def test_stuck_pair_rotated_rigidly_by_60_degrees_keeps_its_tangential_force():
    """Objective slip rate: a rigid rotation of slave and master nodes must not slip or load T."""
    rng = np.random.default_rng(3)
    masters = np.array([[-0.1, 0.0], [0.0, 0.001], [0.1, 0.0]])
    mp_off = np.array([[0.0, 0.005]] * 3)
    surf = masters + mp_off
    t = (surf[2] - surf[1]) / np.linalg.norm(surf[2] - surf[1])
    g0 = -1e-4
    point = surf[1] + 0.23 * (surf[2] - surf[1]) + g0 * np.array([-t[1], t[0]])
    sp_off = np.array([[0.003, -0.004]])
    X0 = np.vstack([point - sp_off[0], masters])  # slave node, then the 3 master nodes
    args = (np.array([0]), sp_off, np.array([0]), np.array([1e7]), np.array([1e6]), np.array([100.0]),
            np.array([1, 2, 3]), mp_off, np.array([0, 3]), 0.3, 0.3, 0.0)
    T0 = 0.5 * 0.3 * 1e7 * abs(g0)
    seg, T, gap, xi, status = np.array([-1]), np.array([T0]), np.zeros(1), np.zeros(1), np.zeros(1, np.int8)
    e = np.zeros(4)
    f = np.zeros(12)
    c = rng.normal(0, 0.05, 2)  # centre of rotation
    omega, n = 20.0, 600
    dt = (np.pi / 3) / omega / n
    fs, Ts, gaps = [], [], []
    for k in range(n + 1):
        phi = omega * k * dt
        R = rot(phi)
        X = c + (X0 - c) @ R.T
        q = np.zeros(12)
        q[0::3], q[1::3], q[2::3] = X[:, 0] - X0[:, 0], X[:, 1] - X0[:, 1], phi
        v = np.zeros(12)
        v[0::3], v[1::3], v[2::3] = -omega * (X[:, 1] - c[1]), omega * (X[:, 0] - c[0]), omega
        contact_forces(X0, q, v, dt, *args, seg, T, gap, xi, status, f, e)
        fs.append(rot(-phi) @ f[:2])
        Ts.append(T[0])
        gaps.append(gap[0])
        assert status[0] == STICK
    assert gaps[0] == pytest.approx(g0, rel=1e-9)
    np.testing.assert_allclose(Ts, T0, rtol=1e-9)
    np.testing.assert_allclose(gaps, gaps[0], rtol=1e-9)
    np.testing.assert_allclose(fs, np.repeat(fs[:1], len(fs), axis=0), rtol=0,
                               atol=1e-9 * np.abs(fs[0]).max())
    assert e[2] == 0.0 and e[3] == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# no tension, frictionless
# ---------------------------------------------------------------------------------------------

def test_no_tensile_force_when_separating():
    """Press a point in slowly, pull it out fast with strong damping: F_N >= 0 throughout, and 0
    exactly while the damping would pull (still penetrating) and after separation."""
    X0 = np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])
    kn, cn = 1e7, 1e5
    args = (np.array([0]), np.zeros((1, 2)), np.array([0]), np.array([kn]), np.array([1e6]),
            np.array([cn]), np.array([1, 2]), np.zeros((2, 2)), np.array([0, 2]), 0.3, 0.3, 0.0)
    st = (np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8))
    e = np.zeros(4)
    f = np.zeros(9)
    dt = 1e-5
    path = np.r_[np.linspace(1e-4, -2e-4, 301), np.linspace(-2e-4, 3e-4, 11)]  # in slowly, out fast
    FN, clipped = [], 0
    for k in range(1, len(path)):
        q = np.zeros(9)
        q[0], q[1] = 1e-5 * k, path[k]
        v = np.zeros(9)
        v[0], v[1] = 1e-5 / dt, (path[k] - path[k - 1]) / dt
        contact_forces(X0, q, v, dt, *args, *st, f, e)
        FN.append(f[1])
        if path[k] < 0 and f[1] == 0.0:
            clipped += 1
            assert st[4][0] == OPEN and st[1][0] == 0.0 and np.all(f == 0.0)
        if path[k] > 0:
            assert np.all(f == 0.0) and st[4][0] == OPEN and st[1][0] == 0.0
    assert min(FN) >= 0.0
    assert max(FN) > 0.5 * kn * 2e-4  # it was pressed
    assert clipped > 0  # the damping really tried to pull
    assert e[3] > 0.0


def test_frictionless_random_configurations():
    case = random_case(11)
    st, e = state_of(case), np.zeros(4)
    st[1][:] = 0.0  # frictionless from the start: no tangential force to carry over
    q, v, dt = case["q"].copy(), case["v"], case["dt"]
    for _ in range(3):
        f = call(contact_forces, case, q, v, dt, (0.0, 0.0, 0.0), st, e)
        assert np.all(st[1] == 0.0)
        assert e[1] == 0.0 and e[2] == 0.0
        assert e[0] > 0 and np.abs(f).max() > 0
        q = q + 20 * dt * v
    # with mu = 0 the kernel is the pure normal problem of its twin
    st_n, e_n = state_of(case), np.zeros(4)
    st_n[1][:] = 0.0
    st2 = state_of(case)
    st2[1][:] = 0.0
    f_n = call(naive_contact_forces, case, q, v, dt, (0.0, 0.0, 0.0), st_n, e_n)
    f_k = call(contact_forces, case, q, v, dt, (0.0, 0.0, 0.0), st2, np.zeros(4))
    np.testing.assert_allclose(f_k, f_n, atol=1e-12 * np.abs(f_n).max())


# ---------------------------------------------------------------------------------------------
# energy identity: work done on the contact = change of stored + increment of dissipated
# ---------------------------------------------------------------------------------------------

def _identity_residual(case, n_steps, law, amplitude=1.0):
    """Drive the random case along a smooth path; return (residual, |work| scale, statuses seen)."""
    rng = np.random.default_rng(99)
    q0 = case["q"].copy()
    ndof = len(q0)
    A = np.zeros(ndof)
    A[0::3] = rng.normal(0, 1e-4, ndof // 3) * amplitude
    A[1::3] = rng.normal(0, 1e-4, ndof // 3) * amplitude
    A[2::3] = rng.normal(0, 3e-3, ndof // 3) * amplitude
    period = 2e-3  # [s]
    dt = period / n_steps
    st, e = state_of(case), np.zeros(4)
    f = call(contact_forces, case, q0, case["v"], case["dt"], law, st, e)
    stored0, lost0 = e[0] + e[1], e[2] + e[3]
    q = q0
    work = scale = 0.0
    seen = set()
    for k in range(1, n_steps + 1):
        q_new = q0 + A * np.sin(2 * np.pi * k / n_steps)
        dq = q_new - q
        f_new = call(contact_forces, case, q_new, dq / dt, dt, law, st, e)
        dw = -0.5 * (f + f_new) @ dq
        work += dw
        scale += abs(dw)
        seen |= set(st[4].tolist())
        q, f = q_new, f_new
    residual = work - ((e[0] + e[1] - stored0) + (e[2] + e[3] - lost0))
    return residual, scale, seen, e


@pytest.mark.parametrize("cn_scale", [0.0, 1e3])
def test_energy_identity_over_random_small_motion(cn_scale):
    case = random_case(5, cn_scale=cn_scale)
    law = (0.35, 0.25, 0.02)
    r1, s1, seen, e = _identity_residual(case, 400, law)
    r2, s2, _, _ = _identity_residual(case, 800, law)
    assert {STICK, SLIP} <= seen and e[2] > 0.01 * s1
    if cn_scale:
        assert e[3] > 0
    assert abs(r2) < 1e-4 * s2  # closes to a small fraction of the work moved through the contact
    assert abs(r2) < 0.6 * abs(r1)  # and the residual is a time-discretisation error: it vanishes


def test_energy_identity_single_small_step():
    """One step of size h from a loaded state (stick and slip points): the residual of the
    identity is O(h^2) while the work is O(h), so the relative residual falls like h until it meets
    round-off (about 4e-7 here, at h ~ 1e-8, from the cancellation in the stored energies)."""
    case = random_case(7, cn_scale=0.0)
    law = (0.3, 0.3, 0.0)
    rng = np.random.default_rng(1)
    w = rng.normal(0, 1, len(case["q"])) * np.tile([0.05, 0.05, 0.5], len(case["q"]) // 3)
    rel = []
    for h in (1e-6, 1e-7):
        st, e = state_of(case), np.zeros(4)
        f0 = call(contact_forces, case, case["q"], case["v"], case["dt"], law, st, e)
        e0 = e.copy()
        dq = h * w
        f1 = call(contact_forces, case, case["q"] + dq, w, h, law, st, e)
        assert {STICK, SLIP} <= set(st[4].tolist()) and e[2] > e0[2]
        work = -0.5 * (f0 + f1) @ dq
        rel.append(abs(work - (e - e0).sum()) / abs(work))
    assert rel[1] < 1e-5
    assert rel[1] < 0.2 * rel[0]


# ---------------------------------------------------------------------------------------------
# Stribeck
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("speed_ratio, expect", [(200.0, "kinetic"), (1e-4, "static"), (1.0, "mid")])
def test_stribeck_limits(speed_ratio, expect):
    mu_s, mu_k, vs = 0.4, 0.2, 0.01
    X0 = np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])
    kn, kt, g = 1e7, 1e12, -1e-4  # very stiff k_t: even the slowest slip exceeds the cone at once
    N = -kn * g
    args = (np.array([0]), np.zeros((1, 2)), np.array([0]), np.array([kn]), np.array([kt]),
            np.array([0.0]), np.array([1, 2]), np.zeros((2, 2)), np.array([0, 2]), mu_s, mu_k, vs)
    st = (np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8))
    q = np.zeros(9)
    q[1] = g
    v = np.zeros(9)
    v[0] = speed_ratio * vs
    f, e = np.zeros(9), np.zeros(4)
    contact_forces(X0, q, v, 1e-3, *args, *st, f, e)
    assert st[4][0] == SLIP
    ratio = -f[0] / N
    if expect == "kinetic":
        assert ratio == pytest.approx(mu_k, rel=1e-6)
    elif expect == "static":
        assert ratio == pytest.approx(mu_s, rel=1e-3)
    else:
        assert ratio == pytest.approx(mu_k + (mu_s - mu_k) * np.exp(-1.0), rel=1e-12)
    law = FrictionLaw(mu_s, mu_k, vs)
    assert law.mu(speed_ratio * vs) == pytest.approx(ratio, rel=1e-12)


def test_stribeck_block_breaks_away_at_static_and_slides_at_kinetic():
    """mu is evaluated at the relative tangential velocity, which in stick is the elastic creep
    rate dT/dt / k_t (here 8e-5 m/s): v_stribeck must be well above it (here 0.05 m/s)."""
    mu_s, mu_k, vs, N, kt, dt = 0.4, 0.25, 0.05, 1000.0, 1e7, 2e-5
    rate, hold = 800.0, 0.45 * N
    h = run_block([(-1.0, 0.0), (100.0, 0.0)], lambda t: (min(rate * t, hold), -N, 0.0), int(0.8 / dt),
                  dt, (mu_s, mu_k, vs), x0=(0.0, -N / 1e7), kt=kt)
    first_slip = int(np.argmax(h["status"] == SLIP))
    assert min(rate * h["t"][first_slip], hold) == pytest.approx(mu_s * N, rel=0.01)
    speed = np.gradient(h["q"][:, 0], dt)[-1]
    assert speed > 20 * vs  # well past the Stribeck velocity
    assert -h["T"][-1] == pytest.approx(mu_k * N, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# model: penalty sizing, penetration report, ContactSet wrapper, allocation-free kernel
# ---------------------------------------------------------------------------------------------

def test_penalty_stiffness_bound_holds_and_is_attained():
    rng = np.random.default_rng(0)
    for _ in range(20):  # random 1D spring-mass chains, contact spring between two masses
        n = 6
        m = rng.uniform(0.5, 2.0, n)
        k = rng.uniform(1e5, 1e6, n - 1)
        K = np.zeros((n, n))
        for i, ki in enumerate(k):
            K[np.ix_([i, i + 1], [i, i + 1])] += ki * np.array([[1, -1], [-1, 1]])
        Mi = np.diag(m ** -0.5)
        w_max = np.sqrt(np.linalg.eigvalsh(Mi @ K @ Mi).max())
        a, b = rng.choice(n, 2, replace=False)
        kn = penalty_stiffness(m[a], m[b], w_max, 0.9)
        Kc = K.copy()
        Kc[np.ix_([a, b], [a, b])] += kn * np.array([[1, -1], [-1, 1]])
        w_new = np.sqrt(np.linalg.eigvalsh(Mi @ Kc @ Mi).max())
        assert w_max / w_new >= 0.9 - 1e-12
    # two masses joined by a spring: the contact spring in parallel attains the bound exactly
    m1, m2, k0 = 2.0, 3.0, 1e6
    w = np.sqrt(k0 * (1 / m1 + 1 / m2))
    kn = penalty_stiffness(m1, m2, w, 0.9)
    assert w / np.sqrt((k0 + kn) * (1 / m1 + 1 / m2)) == pytest.approx(0.9, rel=1e-12)
    with pytest.raises(ValueError):
        penalty_stiffness(1.0, 1.0, 1.0, 1.2)


def test_max_penetration_fraction():
    p = max_penetration([np.inf, 1e-4, -2e-5, -3e-5], [0.01, 0.01, 0.001, 0.01])
    assert p.index == 2 and p.fraction == pytest.approx(0.02) and p.depth == pytest.approx(2e-5)
    assert max_penetration([np.inf, 1e-4], [0.01, 0.01]).fraction == 0.0


def test_contact_set_wrapper_matches_kernel_and_validates():
    case = random_case(2)
    cs = ContactSet(case["sp_node"], case["sp_off"], case["sp_chain"], case["sp_kn"], case["sp_kt"],
                    case["sp_cn"], case["mp_node"], case["mp_off"], case["chain_ptr"])
    law = FrictionLaw(0.35, 0.25, 0.02)
    st = cs.state()
    assert np.all(st.seg == -1) and st.energy.shape == (4,)
    f = cs.forces(case["X0"], case["q"], case["v"], case["dt"], law, st)
    st_k, e_k = state_of(case), np.zeros(4)
    st_k[0][:] = -1
    st_k[1][:] = 0.0
    f_k = call(contact_forces, case, case["q"], case["v"], case["dt"], law.kernel_args(), st_k, e_k)
    np.testing.assert_array_equal(f, f_k)
    np.testing.assert_array_equal(st.energy, e_k)
    with pytest.raises(ValueError, match="chain_ptr"):
        ContactSet(case["sp_node"], case["sp_off"], case["sp_chain"], case["sp_kn"], case["sp_kt"],
                   case["sp_cn"], case["mp_node"], case["mp_off"], np.array([0, 1, len(case["mp_node"])]))
    with pytest.raises(ValueError, match="node indices"):
        cs.check_nodes(3)
    assert FrictionLaw.coulomb(0.3) == FrictionLaw(0.3, 0.3, 0.0)


@njit
def _repeat_kernel(n_calls, X0, q, v, dt, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off,
                   chain_ptr, mu_s, mu_k, v_s, seg, T, gap, xi, status, f, e):
    for _ in range(n_calls):
        contact_forces(X0, q, v, dt, sp_node, sp_off, sp_chain, sp_kn, sp_kt, sp_cn, mp_node, mp_off,
                       chain_ptr, mu_s, mu_k, v_s, seg, T, gap, xi, status, f, e)


def test_kernel_allocates_nothing():
    """Calls from jitted code (as in the FE's loop) allocate nothing: 1 and 6 calls allocate the
    same (only the unboxing of the arguments at the Python boundary)."""
    nrt = pytest.importorskip("numba.core.runtime._nrt_python")
    from numba.core.runtime import rtsys
    case = random_case(4)
    st, e = state_of(case), np.zeros(4)
    f = np.zeros(len(case["q"]))
    a = (case["X0"], case["q"], case["v"], case["dt"], case["sp_node"], case["sp_off"], case["sp_chain"],
         case["sp_kn"], case["sp_kt"], case["sp_cn"], case["mp_node"], case["mp_off"], case["chain_ptr"],
         0.35, 0.25, 0.02, *st, f, e)
    _repeat_kernel(1, *a)  # compile outside the count
    counts = []
    nrt.memsys_enable_stats()
    try:
        for n_calls in (1, 6):
            before = rtsys.get_allocation_stats()
            _repeat_kernel(n_calls, *a)
            after = rtsys.get_allocation_stats()
            counts.append(after.alloc - before.alloc)
    finally:
        nrt.memsys_disable_stats()
    assert counts[0] == counts[1], counts


# ---------------------------------------------------------------------------------------------
# skipping open points; chain ends under round-off
# ---------------------------------------------------------------------------------------------

LIFT = 1e-3  # [m] the lift of the slave nodes off their chains in the skip test
ITER = 3  # relaxation calls per increment in the skip test's quasi-static mode


@pytest.mark.parametrize("mode", ["explicit", "quasi-static"])
def test_skipping_open_points_changes_nothing_along_a_path(mode):
    """Along a smooth path on which points close, slide and open again, the kernel (which skips
    points whose gap the motion since their last evaluation cannot have closed) equals the twin
    (which evaluates every point every call) at every call. explicit: ``v = (q_k - q_{k-1}) / dt``;
    quasi-static as the FE's dynamic relaxation: increments, each of ``ITER`` calls about the converged
    state of the previous increment (``v = q - q_conv``, ``dt = 1``; the tangential force and the energies
    reset to the converged state before every call, the increment's last call at its target, which becomes
    the next converged state).

    The situation the skip needs is built, not hoped for: in the middle third of the path the slave nodes
    are lifted LIFT = 1 mm off their chains (along the chains' common normal, which the 0.27 largest slope
    tilts by < 4 %) and held there, so that the open points' gaps exceed the motion of a call (< 10 um)
    a hundredfold, and then lowered back into contact; the test asserts that points were skipped, opened
    and closed. The margins (gap / motion ~ 100, SKIP_FRACTION 0.5) leave no decision near a tie, so the
    counts do not depend on the last bits of the arithmetic."""
    case = random_case(8)
    law = (0.35, 0.25, 0.02)
    rng = np.random.default_rng(5)
    q0 = case["q"].copy()
    ndof = len(q0)
    A = np.zeros(ndof)
    A[0::3] = rng.normal(0, 2e-4, ndof // 3)
    A[1::3] = rng.normal(0, 2e-4, ndof // 3)
    A[2::3] = rng.normal(0, 3e-3, ndof // 3)
    X = case["X0"] + np.c_[q0[0::3], q0[1::3]]
    last = case["chain_ptr"][1] - 1  # the first chain's ends lie level in its own frame (a symmetric hump)
    psi = np.arctan2(X[last, 1] - X[0, 1], X[last, 0] - X[0, 0])
    up = np.array([-np.sin(psi), np.cos(psi)])  # the chains' common normal, towards the slave side
    L = np.zeros(ndof)
    for node in case["sp_node"]:
        L[3 * node:3 * node + 2] = LIFT * up
    n_steps = 300
    ramp = 20

    def lift(k):  # 0 in the first and last thirds; up over `ramp` steps, held, down over `ramp` steps
        a, b = n_steps // 3, 2 * n_steps // 3
        return float(np.clip(min(k - a, b - k) / ramp, 0.0, 1.0))

    def target(k):
        return q0 + A * np.sin(2 * np.pi * k / n_steps) + lift(k) * L

    st_k, st_n = state_of(case), state_of(case)
    e_k, e_n = np.zeros(4), np.zeros(4)
    call(contact_forces, case, q0, case["v"], case["dt"], law, st_k, e_k)
    call(naive_contact_forces, case, q0, case["v"], case["dt"], law, st_n, e_n)
    if mode == "explicit":
        calls = [(target(k), None) for k in range(1, n_steps + 1)]
    else:  # ITER calls per increment, the last at the increment's target
        calls, q_prev = [], q0
        for k in range(1, n_steps // ITER + 1):
            q_inc = target(ITER * k)
            calls += [(q_prev + (q_inc - q_prev) * (j / ITER), q_prev) for j in range(1, ITER + 1)]
            q_prev = q_inc
    dt = 1e-5
    q = q0
    conv = [(st_k[1].copy(), e_k.copy()), (st_n[1].copy(), e_n.copy())]
    skipped, opened, closed, was_lifted_open = 0, 0, 0, False
    for i, (q_new, q_ref) in enumerate(calls):
        if q_ref is None:
            v, h = (q_new - q) / dt, dt
        else:
            v, h = q_new - q_ref, 1.0
            for (st, e), (T_c, e_c) in zip(((st_k, e_k), (st_n, e_n)), conv):
                st[1][:] = T_c
                e[:] = e_c
        status_old = st_n[4].copy()
        f_k = call(contact_forces, case, q_new, v, h, law, st_k, e_k)
        f_n = call(naive_contact_forces, case, q_new, v, h, law, st_n, e_n)
        assert_matches_twin(f_k, f_n, e_k, e_n, st_k, st_n)
        is_open = (st_n[4] == OPEN) & np.isfinite(st_n[2]) & (st_n[2] > 0)
        skipped += int(np.sum(is_open & (st_k[3] != st_n[3])))  # skipped: xi of the last evaluation
        opened += int(np.sum((status_old != OPEN) & (st_n[4] == OPEN)))
        closed += int(np.sum((status_old == OPEN) & (st_n[4] != OPEN)))
        was_lifted_open |= bool(np.sum(is_open & (st_n[2] > 0.5 * LIFT)) >= 4)
        if q_ref is not None and (i + 1) % ITER == 0:  # end of an increment: the new converged state
            conv = [(st_k[1].copy(), e_k.copy()), (st_n[1].copy(), e_n.copy())]
        q = q_new
    assert was_lifted_open  # the lift opened points by more than half of it
    assert skipped > 0.2 * len(calls)  # the skip was really used
    assert opened > 0 and closed > 0  # and points did open and close along the path


def test_stored_gap_of_open_points_is_a_lower_bound_that_is_exact_at_rest():
    """At rest (v = 0) an open point's stored gap is its exact gap; moving, a lower bound >= 0."""
    case = random_case(3)
    law = (0.35, 0.25, 0.02)
    for v, exact in ((np.zeros_like(case["v"]), True), (case["v"], False)):
        st_k, st_n = state_of(case), state_of(case)
        call(contact_forces, case, case["q"], v, case["dt"], law, st_k, np.zeros(4))
        call(naive_contact_forces, case, case["q"], v, case["dt"], law, st_n, np.zeros(4))
        is_open = (st_n[4] == OPEN) & np.isfinite(st_n[2]) & (st_n[2] > 0)
        assert is_open.sum() >= 2
        if exact:
            np.testing.assert_allclose(st_k[2], st_n[2], rtol=1e-12)
        else:
            assert np.all(st_k[2][is_open] < st_n[2][is_open]) and np.all(st_k[2][is_open] >= 0)


def test_open_point_skipped_at_rest_is_evaluated_again_when_it_moves_in():
    """A point far open is skipped while at rest; once it moves (v dt = its motion), the skip ends
    before it could touch, and it is pressed exactly as the twin presses it."""
    X0 = np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])
    args = (np.array([0]), np.zeros((1, 2)), np.array([0]), np.array([1e7]), np.array([1e6]),
            np.array([10.0]), np.array([1, 2]), np.zeros((2, 2)), np.array([0, 2]), 0.3, 0.3, 0.0)
    st_k = [np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8)]
    st_n = [a.copy() for a in st_k]
    e_k, e_n = np.zeros(4), np.zeros(4)
    dt, speed = 1e-5, 1.0  # the point falls 10 um per call
    q, v = np.zeros(9), np.zeros(9)
    q[1] = 1e-3
    contact_forces(X0, q, v, dt, *args, *st_k, np.zeros(9), e_k)
    assert st_k[2][0] == 1e-3
    st_k[3][0] = 0.25  # marker: untouched while the point is skipped (it sits at xi = 0.5)
    contact_forces(X0, q, v, dt, *args, *st_k, np.zeros(9), e_k)
    assert st_k[3][0] == 0.25 and st_k[2][0] == 1e-3  # skipped (nothing moved)
    pressed = 0
    for k in range(150):
        q[1] -= speed * dt
        q[0] += 0.1 * speed * dt
        v[1], v[0] = -speed, 0.1 * speed
        f_k, f_n = np.zeros(9), np.zeros(9)
        contact_forces(X0, q, v, dt, *args, *st_k, f_k, e_k)
        naive_contact_forces(X0, q, v, dt, *args, *st_n, f_n, e_n)
        np.testing.assert_array_equal(st_k[4], st_n[4])
        np.testing.assert_allclose(f_k, f_n, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(f_n).max()))
        np.testing.assert_allclose(e_k, e_n, rtol=1e-12, atol=1e-20)
        assert 0.0 <= st_k[2][0] <= st_n[2][0] or st_k[2][0] == pytest.approx(st_n[2][0], rel=1e-12)
        pressed += int(st_n[4][0] != OPEN)
    assert pressed > 40


@pytest.mark.parametrize("end", ["first", "last"])
def test_point_at_a_chain_end_stays_on_the_chain_under_round_off(end):
    """A slave point pressed at the first or last point of a chain has xi = 0 or 1 only up to
    round-off (here from rotating the whole setup): it is on the chain, pressed, every time, as in
    the twin; a point 1e-6 beyond the end (in xi) is off."""
    rng = np.random.default_rng(0)
    raw_outside = 0
    for psi in np.linspace(0.0, 2 * np.pi, 73):
        for beyond, on in ((0.0, True), (1e-6, False)):
            Q = rot(psi)
            chain = np.array([[-0.3, 0.0], [-0.1, 1e-3], [0.1, 1e-3], [0.3, 0.0]])  # master points
            mp_off = np.array([[0.0, 0.004]] * 4)
            surf = chain + mp_off
            a, b = (surf[1], surf[0]) if end == "first" else (surf[2], surf[3])
            t = (b - a) / np.linalg.norm(b - a)
            point = b + beyond * (b - a) - 1e-4 * np.array([-t[1], t[0]]) * (1 if end == "last" else -1)
            sp_off = np.array([[0.002, -0.005]])
            X = np.vstack([point - sp_off[0], chain])
            X0 = X + rng.normal(0, 0.01, X.shape)  # displaced and rotated into place: round-off in xi
            q = np.zeros(15)
            XQ = X @ Q.T
            q[0::3], q[1::3], q[2::3] = XQ[:, 0] - X0[:, 0], XQ[:, 1] - X0[:, 1], psi
            args = (np.array([0]), sp_off, np.array([0]), np.array([1e7]), np.array([1e6]), np.array([0.0]),
                    np.array([1, 2, 3, 4]), mp_off, np.array([0, 4]), 0.3, 0.3, 0.0)
            st_k = [np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8)]
            st_n = [a.copy() for a in st_k]
            f_k, f_n = np.zeros(15), np.zeros(15)
            v = np.zeros(15)
            for _ in range(2):  # located from scratch, then walked from the segment found
                contact_forces(X0, q, v, 1e-5, *args, *st_k, f_k, np.zeros(4))
                naive_contact_forces(X0, q, v, 1e-5, *args, *st_n, f_n, np.zeros(4))
                assert (st_k[4][0] != OPEN) == on and (st_n[4][0] != OPEN) == on
                np.testing.assert_allclose(f_k, f_n, rtol=0, atol=1e-12 * max(1.0, np.abs(f_n).max()))
            if on:
                assert st_k[2][0] == pytest.approx(-1e-4, rel=1e-6)
                assert st_k[0][0] == (0 if end == "first" else 2)
                xi = st_k[3][0]
                raw_outside += int(xi < 0.0 if end == "first" else xi > 1.0)
    assert raw_outside > 0  # round-off did put the point beyond the end in some of the rotations


def test_nan_velocity_stops_the_skipping():
    """A NaN anywhere in the velocities makes the motion bound NaN: no open point is skipped."""
    X0 = np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])
    args = (np.array([0]), np.zeros((1, 2)), np.array([0]), np.array([1e7]), np.array([1e6]),
            np.array([10.0]), np.array([1, 2]), np.zeros((2, 2)), np.array([0, 2]), 0.3, 0.3, 0.0)
    st = [np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8)]
    q, v = np.zeros(9), np.zeros(9)
    q[1] = 1e-3
    contact_forces(X0, q, v, 1e-5, *args, *st, np.zeros(9), np.zeros(4))
    for dof in (0, 5, 8):  # slave node, master node, master rotation
        st[3][0] = 0.25  # marker: untouched while the point is skipped (it sits at xi = 0.5)
        w = v.copy()
        w[dof] = np.nan
        contact_forces(X0, q, w, 1e-5, *args, *st, np.zeros(9), np.zeros(4))
        assert st[3][0] == 0.5
        contact_forces(X0, q, v, 1e-5, *args, *st, np.zeros(9), np.zeros(4))  # exact again at rest
        assert st[2][0] == 1e-3


@pytest.mark.parametrize("factor", [1.0, 0.5, 0.0])
def test_per_slave_friction_factor_scales_the_slip_limit_as_the_twin_does(factor):
    """A pressed point dragged along a flat chain slips at factor x mu x F_N (sp_mu: a liner with its own
    friction), kernel and twin alike; factor 1 is exactly the kernel without sp_mu."""
    X0 = np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])
    kn, mu, g = 1e7, 0.3, -1e-4
    args = (np.array([0]), np.zeros((1, 2)), np.array([0]), np.array([kn]), np.array([1e6]),
            np.array([0.0]), np.array([1, 2]), np.zeros((2, 2)), np.array([0, 2]), mu, mu, 0.0)
    sp_mu = np.array([factor])
    st_k = [np.array([-1]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, np.int8)]
    st_n = [a.copy() for a in st_k]
    st_1 = [a.copy() for a in st_k]
    q, v = np.zeros(9), np.zeros(9)
    q[1] = g
    dt = 1e-5
    for _ in range(200):  # 2 mm of slip at 1 m/s
        v[0] = 1.0
        q[0] += v[0] * dt
        f_k, f_n, f_1 = np.zeros(9), np.zeros(9), np.zeros(9)
        contact_forces(X0, q, v, dt, *args, *st_k, f_k, np.zeros(4), sp_mu)
        naive_contact_forces(X0, q, v, dt, *args, *st_n, f_n, np.zeros(4), sp_mu)
        np.testing.assert_allclose(f_k, f_n, rtol=1e-12, atol=1e-12)
        if factor == 1.0:
            contact_forces(X0, q, v, dt, *args, *st_1, f_1, np.zeros(4))
            np.testing.assert_array_equal(f_k, f_1)
    assert abs(st_k[1][0]) == pytest.approx(factor * mu * kn * -g, rel=1e-12, abs=1e-12)
