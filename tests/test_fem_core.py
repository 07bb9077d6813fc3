"""FE core against closed forms (issue 2): naive twin of the beam kernel, static cantilevers (uniform,
parabolic, elastica), clamped-free frequencies, energy balance, time-step guard, single-leaf rig
stiffness, mesh and its export.

Kinds (design card): analytic pairs ``sol_*`` (closed forms, each citing its source), the naive twin
(``tests/naive_beam.py``) and energy-balance / convergence-rate checks. Meshes are as coarse as the
stated tolerance allows (the whole file runs in a few seconds on a shared 2-core machine).
"""
import dataclasses
import math
import re

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.solver.beam import element_frames, internal_forces, local_stiffness
from leafspring.fem.solver.explicit import E_EXTERNAL, E_MAX, E_STRAIN, ExplicitSolver, SimulationError, State
from leafspring.fem.solver.model import Model, critical_time_step, lumped_mass
from leafspring.fem.solver.relaxation import dr_masses, relax
from leafspring.fem.assembly.mesh import build_mesh, write_mesh
from leafspring.fem.rig import static_test
from leafspring.fem.spring import default_spring_path, load_spring

from naive_beam import assembled_linear_stiffness, naive_internal_forces, naive_internal_forces_loop

E = 206e9  # [Pa] spring steel
NU = 0.3
G = E / (2 * (1 + NU))
KS = 5.0 / 6.0  # Timoshenko shear coefficient of a rectangle
RHO = 7850.0  # [kg/m^3]
NO_GROUP = np.zeros(0, dtype=np.int64)
CLAMP = np.array([0, 1, 2])  # node 0 fully fixed


# ---------------------------------------------------------------------------------------------
# builders
# ---------------------------------------------------------------------------------------------

def chain(n):
    return np.column_stack([np.arange(n), np.arange(1, n + 1)]).astype(np.int64)


def cantilever(X0, EA, EI, GAs, rhoA, rhoI, rotary_scaling=True, group=NO_GROUP):
    """Model of a beam clamped at node 0 (all three DOFs fixed), free elsewhere."""
    conn = chain(len(X0) - 1)
    m = lumped_mass(X0, conn, rhoA, rhoI, rotary_scaling=rotary_scaling)
    return Model(X0, conn, EA, EI, GAs, m, fixed=CLAMP, group=group)


def uniform_cantilever(L, b, h, n, rotary_scaling=True, group=NO_GROUP):
    A, I = b * h, b * h**3 / 12
    X0 = np.column_stack([np.linspace(0.0, L, n + 1), np.zeros(n + 1)])
    f = lambda x: np.full(n, x)  # noqa: E731
    return cantilever(X0, f(E * A), f(E * I), f(KS * G * A), f(RHO * A), f(RHO * I), rotary_scaling, group)


def tip_load(model, P):
    """Downward tip force pattern P [N] on the last node."""
    f = np.zeros(model.n_dof)
    f[model.n_dof - 2] = -P
    return f


def isotropic_dr_masses(model):
    """Rotation-invariant relaxation masses: once a horizontal element turns, its axial stiffness projects
    onto uy, which the per-direction default bounds only near the geometry it was built in."""
    return dr_masses(model, isotropic=True)


def seed_energy_balance(st, stored):
    """Credit the energy a state already holds at t = 0 (strain after ``relax``, or initial kinetic) as external
    work done before the run, so the balance starts closed (as ``fem.rig`` does after its preload, rig.py:263).

    ``relax`` leaves W = 0 but U = U_static, i.e. a 100 % balance error before the first step (see report)."""
    st.energy[E_EXTERNAL] = stored
    st.energy[E_MAX] = max(st.energy[E_MAX], stored)


# ---------------------------------------------------------------------------------------------
# 1. naive twin of the kernel
# ---------------------------------------------------------------------------------------------

def rot(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def random_configuration(seed, n=40):
    """A random polyline (elements of random orientation and length) and a large-rotation state.

    The deformed state is a large rigid rotation psi (|psi| up to 0.9 pi) and translation of the whole
    beam, plus a bending into an arc (chord rotations of the elements up to ~1 rad relative to each other),
    plus random stretches and nodal rotations; velocities are random (translations and spins).
    """
    rng = np.random.default_rng(seed)
    seg = rng.uniform(0.005, 0.03, n)
    ang0 = np.cumsum(rng.normal(0.0, 0.3, n))
    X0 = np.vstack([[0.0, 0.0], np.cumsum(np.column_stack([seg * np.cos(ang0), seg * np.sin(ang0)]), axis=0)])
    psi = rng.uniform(-0.9 * np.pi, 0.9 * np.pi)
    bend = rng.uniform(-1.0, 1.0) / n  # extra chord rotation per element
    ang = ang0 + psi + bend * np.arange(n)
    seg1 = seg * (1.0 + rng.normal(0.0, 1e-3, n))
    X = np.vstack([[0.0, 0.0], np.cumsum(np.column_stack([seg1 * np.cos(ang), seg1 * np.sin(ang)]), axis=0)])
    X += rng.normal(0.0, 1.0, 2)
    th = np.concatenate([[ang[0] - ang0[0]], ang - ang0]) + rng.normal(0.0, 0.02, n + 1)
    q = np.zeros(3 * (n + 1))
    q[0::3], q[1::3], q[2::3] = (X - X0)[:, 0], (X - X0)[:, 1], th
    v = rng.normal(0.0, 1.0, 3 * (n + 1)) * np.tile([1.0, 1.0, 30.0], n + 1)
    h = rng.uniform(0.005, 0.03, n)
    b = 0.1
    EA, EI, GAs = E * b * h, E * b * h**3 / 12, KS * G * b * h
    conn = chain(n)
    l0, c0, s0 = element_frames(X0, conn)
    return X0, q, v, conn, l0, c0, s0, EA, EI, GAs


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("beta", [0.0, 2.5e-5])
@pytest.mark.parametrize("twin", [naive_internal_forces_loop, naive_internal_forces])
def test_kernel_equals_naive_twin(seed, beta, twin):
    X0, q, v, conn, l0, c0, s0, EA, EI, GAs = random_configuration(seed)
    nd = len(q)
    f_k, out_k = np.full(nd, np.nan), np.full(2, np.nan)  # the kernel must overwrite both
    f_n, out_n = np.full(nd, np.nan), np.zeros(2)
    internal_forces(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, f_k, out_k)
    twin(X0, q, v, conn, l0, c0, s0, EA, EI, GAs, beta, f_n, out_n)
    # components that cancel to ~0 cannot match relatively: absolute floor 1e-12 of the largest force
    np.testing.assert_allclose(f_k, f_n, rtol=1e-12, atol=1e-12 * np.max(np.abs(f_n)))
    np.testing.assert_allclose(out_k[0], out_n[0], rtol=1e-12)  # strain energy
    if beta > 0:
        assert out_n[1] > 0  # dissipation rate of the damping is positive
        np.testing.assert_allclose(out_k[1], out_n[1], rtol=1e-12)
    else:
        assert out_k[1] == 0.0
    assert np.max(np.abs(f_n)) > 1.0  # the configuration is genuinely strained


def test_kernel_rigid_motion_is_strain_free():
    """Corotational exactness: a rigid rotation of any size gives no force and no strain energy."""
    X0, _, _, conn, l0, c0, s0, EA, EI, GAs = random_configuration(7)
    for psi in (0.3, 1.7, -2.9):
        X = (X0 - X0[5]) @ rot(psi).T + X0[5] + np.array([0.3, -0.2])
        q = np.zeros(3 * len(X0))
        q[0::3], q[1::3], q[2::3] = (X - X0)[:, 0], (X - X0)[:, 1], psi
        f, out = np.zeros(len(q)), np.zeros(2)
        internal_forces(X0, q, np.zeros(len(q)), conn, l0, c0, s0, EA, EI, GAs, 0.0, f, out)
        # round-off only: below the force and energy of a strain of 1e-9 (a non-corotational element gives O(1))
        assert np.max(np.abs(f)) < 1e-9 * np.max(EA)
        assert out[0] < 0.5 * 1e-18 * np.sum(EA * l0)


def test_local_stiffness_is_the_kernel_tangent():
    """``local_stiffness`` (rotated to the global frame, assembled) = central-difference tangent of the kernel at q = 0;
    at q = 0 the damping force is exactly beta K v and its power beta v.K.v."""
    X0, _, _, conn, l0, c0, s0, EA, EI, GAs = random_configuration(3, n=8)
    nd = 3 * len(X0)
    Kloc = local_stiffness(l0, EA, EI, GAs)
    T = np.zeros((len(l0), 6, 6))
    for a in (0, 3):
        T[:, a, a], T[:, a, a + 1], T[:, a + 1, a], T[:, a + 1, a + 1], T[:, a + 2, a + 2] = c0, s0, -s0, c0, 1.0
    Kg = np.einsum("eki,ekl,elj->eij", T, Kloc, T)
    K = np.zeros((nd, nd))
    dofs = np.column_stack([3 * conn[:, 0] + k for k in range(3)] + [3 * conn[:, 1] + k for k in range(3)])
    for e in range(len(conn)):
        K[np.ix_(dofs[e], dofs[e])] += Kg[e]
    f_p, f_m, out = np.zeros(nd), np.zeros(nd), np.zeros(2)
    K_fd = np.zeros((nd, nd))
    eps = 1e-7  # [m] and [rad]: central differences, truncation ~ (eps / l0)^2, round-off ~ 1e-16 / eps
    zero = np.zeros(nd)
    for j in range(nd):
        dq = np.zeros(nd)
        dq[j] = eps
        internal_forces(X0, dq, zero, conn, l0, c0, s0, EA, EI, GAs, 0.0, f_p, out)
        internal_forces(X0, -dq, zero, conn, l0, c0, s0, EA, EI, GAs, 0.0, f_m, out)
        K_fd[:, j] = (f_p - f_m) / (2 * eps)
    np.testing.assert_allclose(K, K_fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(K)))
    np.testing.assert_allclose(K, assembled_linear_stiffness(X0, conn, EA, EI, GAs), rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(K)))
    beta = 1e-5
    v = np.random.default_rng(0).normal(size=nd)
    internal_forces(X0, zero, v, conn, l0, c0, s0, EA, EI, GAs, beta, f_p, out)
    np.testing.assert_allclose(f_p, beta * K @ v, rtol=1e-10, atol=1e-10 * np.max(np.abs(f_p)))
    np.testing.assert_allclose(out[1], beta * v @ K @ v, rtol=1e-10)


# ---------------------------------------------------------------------------------------------
# 2. uniform cantilever, small tip load
# ---------------------------------------------------------------------------------------------

def sol_timoshenko_cantilever_tip(P, L, EI, kGA):
    """Tip deflection of a cantilever under a tip load, bending + shear: PL^3/(3EI) + PL/(kGA).

    Timoshenko & Gere, *Mechanics of Materials*, 1997, sec. 9.3 (bending) and Timoshenko & Goodier,
    *Theory of Elasticity*, 1970, sec. 21 (shear term with the shear coefficient k = 5/6).
    """
    return P * L**3 / (3 * EI) + P * L / kGA


@pytest.mark.parametrize("L", [0.1, 0.5])
def test_uniform_cantilever_tip_deflection(L):
    """L/h = 5 (shear is 3.1 % of the deflection, so the shear term is checked) and L/h = 25 (0.12 %).
    Measured -0.06 % for both (20 elements; the one-point element's moment is the midpoint rule, -1/(4 n^2))."""
    b, h, n, P = 0.12, 0.02, 20, 100.0
    model = uniform_cantilever(L, b, h, n)
    st = State.zero(model)
    relax(ExplicitSolver(model), st, f_ext=tip_load(model, P), load_value=1.0, tol=1e-5 * P)
    exact = sol_timoshenko_cantilever_tip(P, L, E * b * h**3 / 12, KS * G * b * h)
    err = -st.q[3 * n + 1] / exact - 1.0
    assert abs(err) < 0.005, err


# ---------------------------------------------------------------------------------------------
# 3. parabolic cantilever h = h0 sqrt(s/l)
# ---------------------------------------------------------------------------------------------

def sol_parabolic_cantilever_tip(P, l, b, h0):
    """Tip deflection of a cantilever of thickness h0 sqrt(s/l) (s from the tip) under a tip load P:
    8 P l^3 / (E b h0^3) (bending; the uniform-strength beam, Timoshenko, *Strength of Materials* I, 1955,
    art. 42; Roark's *Formulas for Stress and Strain*, 7th ed., table 8.1 case 1 with I ~ s^(3/2)),
    plus 2 P l / (k G b h0) (shear, int_0^l P / (k G b h(s)) ds)."""
    return 8 * P * l**3 / (E * b * h0**3) + 2 * P * l / (KS * G * b * h0)


def parabolic_cantilever(n, l=0.54, b=0.12, h0=0.028, graded=True, gauss=5):
    """Root (s = l) at x = 0, tip (s = 0, h = 0) at x = l. Per element: compliance averages of EI, EA, kGA
    and mean mass over ``gauss`` Gauss points (as fem.assembly.mesh). ``graded``: nodes at s = l (i/n)^2."""
    s_nodes = l * (np.arange(n + 1) / n) ** (2 if graded else 1)
    x = l - s_nodes[::-1]
    X0 = np.column_stack([x, np.zeros(n + 1)])
    gx, gw = np.polynomial.legendre.leggauss(gauss)
    w = 0.5 * gw
    sa, sb = l - x[:-1], l - x[1:]
    sg = 0.5 * (sa + sb)[:, None] + 0.5 * (sb - sa)[:, None] * gx[None, :]
    hg = h0 * np.sqrt(sg / l)
    EI = E * b / 12 / np.sum(w / hg**3, axis=1)
    EA = E * b / np.sum(w / hg, axis=1)
    GAs = KS * G * b / np.sum(w / hg, axis=1)
    rhoA = RHO * b * np.sum(w * hg, axis=1)
    rhoI = RHO * b * np.sum(w * hg**3, axis=1) / 12
    return cantilever(X0, EA, EI, GAs, rhoA, rhoI)


def parabolic_tip_error(n, graded=True, P=100.0, l=0.54, b=0.12, h0=0.028):
    model = parabolic_cantilever(n, l, b, h0, graded)
    st = State.zero(model)
    relax(ExplicitSolver(model), st, f_ext=tip_load(model, P), load_value=1.0, tol=1e-6 * P)
    return -st.q[model.n_dof - 2] / sol_parabolic_cantilever_tip(P, l, b, h0) - 1.0


def test_parabolic_cantilever_tip_deflection():
    """The singular tip bites on a uniform mesh: 1/EI ~ s^(-3/2) is not integrable, so the compliance
    average of the tip element is a Gauss-point artefact and the tip element is far too soft
    (+15.8 %, +5.6 %, +2.0 % at 10, 20, 40 uniform elements, converging only like n^-1.5). Grading the
    mesh towards the tip (nodes at s = l (i/n)^2) restores the element's O(n^-2):
    measured +2.3 %, +0.54 %, +0.12 % at n = 10, 20, 40."""
    err = parabolic_tip_error(40)
    assert abs(err) < 0.01, err


def test_parabolic_cantilever_convergence_rate():
    """Graded mesh: the error falls like n^-2 (midpoint-rule moment of the one-point element)."""
    e1, e2 = parabolic_tip_error(10), parabolic_tip_error(20)
    rate = math.log2(abs(e1) / abs(e2))
    assert 1.7 < rate < 2.5, (e1, e2, rate)


# ---------------------------------------------------------------------------------------------
# 4. elastica: fixed-direction end load, large deflection
# ---------------------------------------------------------------------------------------------

# Mattiasson, K. (1981), Numerical results from large deflection beam and frame problems analysed by means
# of elliptic integrals, Int. J. Numer. Meth. Eng. 17, 145-153, table 1: (PL^2/EI, u/L, v/L) of the tip
MATTIASSON_1981 = {1.0: (0.05643, 0.30172), 2.0: (0.16064, 0.49346), 5.0: (0.38763, 0.71379)}


def sol_elastica_tip(alpha):
    """Tip (u/L shortening, v/L deflection) of the cantilever elastica under a fixed-direction end load,
    alpha = PL^2/EI: theta'' = -alpha cos(theta), theta(0) = 0, theta'(1) = 0 (s/L), x' = cos, y' = sin
    (Timoshenko & Gere, *Theory of Elastic Stability*, 1961, sec. 2.7), solved by shooting on theta'(0)."""
    def rhs(s, y):
        return [y[1], -alpha * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    def end(k):
        return solve_ivp(rhs, (0.0, 1.0), [0.0, k, 0.0, 0.0], rtol=1e-12, atol=1e-12).y[:, -1]

    # theta'(0) = alpha x_tip / L lies in (0, alpha]
    k = brentq(lambda k: end(k)[1], 0.0, alpha, xtol=1e-14)
    y = end(k)
    return 1.0 - y[2], y[3]


@pytest.mark.parametrize("alpha", sorted(MATTIASSON_1981))
def test_elastica_shooting_matches_mattiasson(alpha):
    u, v = sol_elastica_tip(alpha)
    assert u == pytest.approx(MATTIASSON_1981[alpha][0], abs=1e-5)
    assert v == pytest.approx(MATTIASSON_1981[alpha][1], abs=1e-5)


ELASTICA_STEPS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0)  # PL^2/EI increments of the relaxation


def test_elastica_tip_displacements():
    """h/L = 0.01 (shear and stretch ~1e-4 of bending), 16 elements; errors measured:
    alpha=1: u -0.20 %, v -0.07 %; alpha=2: -0.15 %, -0.04 %; alpha=5: -0.09 %, -0.02 %."""
    L, b, h, n = 1.0, 0.01, 0.01, 16
    EI = E * b * h**3 / 12
    model = uniform_cantilever(L, b, h, n)
    solver, st = ExplicitSolver(model), State.zero(model)
    f = tip_load(model, 1.0)
    mass = isotropic_dr_masses(model)
    errors = {}
    for alpha in ELASTICA_STEPS:
        P = alpha * EI / L**2
        relax(solver, st, f_ext=f, load_value=P, tol=1e-5 * P, mass=mass, max_iter=400000)
        if alpha in MATTIASSON_1981:
            u, v = sol_elastica_tip(alpha)
            errors[alpha] = (-st.q[3 * n] / L / u - 1.0, -st.q[3 * n + 1] / L / v - 1.0)
    for alpha, (eu, ev) in errors.items():
        assert abs(eu) < 0.01 and abs(ev) < 0.01, errors


@pytest.mark.xfail(strict=True, reason="dr_masses bounds |K| per direction in the geometry it is given; one "
                   "increment that turns elements by 0.24 rad from it outgrows the bound (load in smaller "
                   "increments: relax() refreshes the masses from the current geometry each call)")
def test_relax_default_masses_large_rotation():
    """The default relaxation masses should carry the elastica's first increment (PL^2/EI = 0.5, tip
    rotation 0.24 rad) as the isotropic ones do in 18 000 iterations."""
    L, b, h, n = 1.0, 0.01, 0.01, 10
    model = uniform_cantilever(L, b, h, n)
    P = 0.5 * E * b * h**3 / 12 / L**2
    relax(ExplicitSolver(model), State.zero(model), f_ext=tip_load(model, 1.0), load_value=P, tol=1e-5 * P,
          max_iter=200000)


# ---------------------------------------------------------------------------------------------
# 5. clamped-free beam: first three bending frequencies
# ---------------------------------------------------------------------------------------------

BETA_L = np.array([1.8751, 4.6941, 7.8548])  # roots of cos(bL) cosh(bL) = -1 (Blevins, *Formulas for
# Natural Frequency and Mode Shape*, 1979, table 8-1, clamped-free)


def sol_clamped_free_omega(EI, rhoA, L):
    """Euler-Bernoulli bending frequencies omega_i = (beta_i L)^2 sqrt(EI / (rho A L^4)) [rad/s] (Blevins 1979)."""
    return BETA_L**2 * np.sqrt(EI / (rhoA * L**4))


def bending_frequencies(model, k=3):
    """Lowest ``k`` transverse-dominated frequencies of the linearised model [rad/s] (fixed DOFs removed)."""
    free = np.setdiff1d(np.arange(model.n_dof), model.fixed)
    K = assembled_linear_stiffness(model.X0, model.conn, model.EA, model.EI, model.GAs)
    M = model.mass[free]
    w2, V = scipy.linalg.eigh(K[np.ix_(free, free)], np.diag(M))
    is_y = (free % 3) == 1
    frac_y = np.sum(M[is_y, None] * V[is_y] ** 2, axis=0) / np.sum(M[:, None] * V**2, axis=0)
    return np.sqrt(w2[frac_y > 0.5][:k]), np.sqrt(w2[-1])


@pytest.mark.parametrize("rotary_scaling", [True, False])
def test_clamped_free_frequencies(rotary_scaling):
    """h/L = 0.01, 40 elements. Rotary scaling raises the nodal rotary inertia ~19x here and lowers the
    frequencies: measured -0.06/-0.31/-0.66 % (scaled), -0.02/-0.07/-0.10 % (physical)."""
    L, b, h, n = 0.5, 0.02, 0.005, 40
    model = uniform_cantilever(L, b, h, n, rotary_scaling)
    w, _ = bending_frequencies(model)
    exact = sol_clamped_free_omega(E * b * h**3 / 12, RHO * b * h, L)
    np.testing.assert_allclose(w, exact, rtol=0.01)


def test_first_mode_by_free_vibration_fft():
    """Release the statically deflected cantilever and read its fundamental from the FFT of the tip motion.

    The tip uy is made the one 'group' DOF, force-driven by zero force (exactly a free DOF), only so that
    ``Record.group_u`` samples it. 20 elements, 30 periods."""
    L, b, h, n = 0.5, 0.02, 0.005, 20
    tip_uy = np.array([3 * n + 1])
    model = uniform_cantilever(L, b, h, n, group=tip_uy)
    w_fe, _ = bending_frequencies(model, 1)
    w_ex = sol_clamped_free_omega(E * b * h**3 / 12, RHO * b * h, L)[0]
    # the static deflection comes from the plain cantilever: ``relax`` does not check the force balance of
    # a force-driven group (mode 1), it would stop at iteration 0 (see the report on fem/solver/explicit.py)
    plain = uniform_cantilever(L, b, h, n)
    st = State.zero(plain)
    P = 1.0
    relax(ExplicitSolver(plain), st, f_ext=tip_load(plain, P), load_value=1.0, tol=1e-6 * P)
    st = State(0.0, st.q.copy(), np.zeros(model.n_dof), st.energy.copy())
    seed_energy_balance(st, st.energy[E_STRAIN])
    solver = ExplicitSolver(model)
    periods, sample = 30, 20
    n_steps = int(periods * 2 * np.pi / w_ex / solver.dt)
    rec, _ = solver.run(st, n_steps, mode=1, drive=lambda t: np.zeros(len(t)), sample_every=sample)
    y = rec.group_u - rec.group_u.mean()
    y = y * np.hanning(len(y))
    nfft = 64 * len(y)
    spec = np.abs(np.fft.rfft(y, nfft))
    freqs = np.fft.rfftfreq(nfft, d=sample * solver.dt)
    k = int(np.argmax(spec))
    # parabolic interpolation of the peak
    a, b_, c = np.log(spec[k - 1:k + 2])
    w_fft = 2 * np.pi * (freqs[k] + 0.5 * (a - c) / (a - 2 * b_ + c) * (freqs[1] - freqs[0]))
    assert w_fft == pytest.approx(w_fe[0], rel=1e-4)  # measured 3e-8: the explicit run is the eigenmodel
    assert w_fft == pytest.approx(w_ex, rel=0.01)


# ---------------------------------------------------------------------------------------------
# 6. undamped free vibration: energy balance over 1000 periods
# ---------------------------------------------------------------------------------------------

def test_energy_balance_1000_periods():
    """Released static deflection, no damping: |KE + U - W| / max energy < 0.1 % after >= 1000
    fundamental periods (Belytschko, Liu & Moran 2000, sec. 6.2.3). Coarse: L/h = 25, 8 elements."""
    L, b, h, n = 0.5, 0.05, 0.02, 8
    model = uniform_cantilever(L, b, h, n)
    w1, _ = bending_frequencies(model, 1)
    solver, st = ExplicitSolver(model), State.zero(model)
    P = 500.0
    relax(solver, st, f_ext=tip_load(model, P), load_value=1.0, tol=1e-7 * P)
    U0 = st.energy[E_STRAIN]
    assert U0 > 0
    seed_energy_balance(st, U0)
    n_steps = int(np.ceil(1000 * 2 * np.pi / w1[0] / solver.dt))
    rec, _ = solver.run(st, n_steps, sample_every=n_steps)
    assert st.t >= 1000 * 2 * np.pi / w1[0]
    err = st.energy_balance_error()
    assert err < 1e-3, err
    assert rec.energy_balance_error == err
    e = st.energies()
    assert e["external_work_J"] == U0 and e["viscous_dissipation_J"] == 0.0  # no load acts after the release
    assert e["kinetic_J"] + e["strain_J"] == pytest.approx(U0, rel=1e-3)  # nothing lost, nothing gained


def test_energy_balance_with_stiffness_damping():
    """With Rayleigh beta damping the viscous dissipation closes the balance (same bookkeeping)."""
    L, b, h, n = 0.5, 0.05, 0.02, 8
    model = uniform_cantilever(L, b, h, n)
    w1, _ = bending_frequencies(model, 1)
    beta = 2 * 0.02 / w1[0]  # 2 % of critical in the fundamental
    solver, st = ExplicitSolver(model, beta=beta), State.zero(model)
    P = 500.0
    relax(solver, st, f_ext=tip_load(model, P), load_value=1.0, tol=1e-7 * P)
    U0 = st.energy[E_STRAIN]
    seed_energy_balance(st, U0)
    solver.run(st, int(20 * 2 * np.pi / w1[0] / solver.dt), sample_every=1000)
    e = st.energies()
    assert e["viscous_dissipation_J"] > 0.9 * U0  # 20 periods at 2 %: exp(-2 pi 0.4)**2 ~ 0.6 % left
    assert st.energy_balance_error() < 1e-3


# ---------------------------------------------------------------------------------------------
# 7. time step: conservative estimate, guard, blow-up caught
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("rotary_scaling,h", [(True, 0.005), (False, 0.005), (False, 0.05)])
def test_time_step_estimate_bounds_the_mesh(rotary_scaling, h):
    """omega_max of the assembled model <= 2 / dt_crit (element eigenvalue theorem, Irons 1970)."""
    model = uniform_cantilever(0.5, 0.02, h, 20, rotary_scaling)
    _, w_max = bending_frequencies(model)
    dt_crit = critical_time_step(model)
    assert w_max * dt_crit <= 2.0
    assert w_max * dt_crit > 1.8  # and not wastefully small (measured 0.993-0.999 of the bound)


def test_rotary_scaling_gives_the_axial_time_step():
    """Selective mass scaling: only rotary inertia changes, and the step becomes the axial one l0/c
    (two lumped masses rhoA l0/2 on EA/l0: omega = 2c/l0). Slender elements (l0/h = 2.5)."""
    L, b, h, n = 0.5, 0.02, 0.005, 40
    scaled, plain = uniform_cantilever(L, b, h, n, True), uniform_cantilever(L, b, h, n, False)
    for d in (0, 1):
        np.testing.assert_array_equal(scaled.mass[d::3], plain.mass[d::3])
    assert np.sum(scaled.mass[0::3]) == pytest.approx(RHO * b * h * L, rel=1e-12)
    assert np.all(scaled.mass[2::3] > plain.mass[2::3])
    c = math.sqrt(E / RHO)
    assert critical_time_step(scaled) == pytest.approx(L / n / c, rel=1e-3)
    assert critical_time_step(plain) < 0.5 * L / n / c  # without scaling the rotational mode limits


@pytest.mark.parametrize("rotary_scaling,h", [(True, 0.005), (False, 0.005), (False, 0.05)])
def test_assembled_step_is_the_mesh_s_largest_frequency(rotary_scaling, h):
    """The assembled bound is the linearised mesh's largest frequency itself (an eigen solve of the same K and
    M by another route, scipy's generalised eigh), and never above the element bound."""
    from leafspring.fem.solver.model import assembled_max_frequency, assembled_time_step

    model = uniform_cantilever(0.5, 0.02, h, 20, rotary_scaling)
    _, w_max = bending_frequencies(model)
    assert assembled_max_frequency(model) == pytest.approx(w_max, rel=1e-9)
    assert assembled_time_step(model) >= critical_time_step(model)


@pytest.mark.parametrize("factor,stable", [(0.98, True), (1.03, False)])
def test_assembled_step_is_sharp(factor, stable):
    """Every mode excited: just below 2 / omega_max (assembled) the run stays bounded, just above it the fastest
    mode grows (central difference's limit is sharp: the bound is the step, not a margin below it)."""
    model = uniform_cantilever(0.5, 0.02, 0.005, 20, rotary_scaling=False)
    solver = ExplicitSolver(model, step_bound="assembled")
    solver = ExplicitSolver(model, dt=factor * solver.dt_crit, allow_unstable=True, step_bound="assembled")
    st = _random_velocity_state(model)
    assert energy_grew(solver, st, st.energy[E_EXTERNAL]) is not stable


def energy_grew(solver, st, e0, n_steps=20000):
    """Whether ``n_steps`` of ``solver`` from ``st`` leave kinetic plus strain energy outside 0.5-2 times ``e0``, or
    blow up: what an unstable mode does (a stable run's half-step energy stays within a few % of it)."""
    try:
        solver.run(st, n_steps, sample_every=5000)
    except SimulationError:
        return True
    e = st.energies()
    return not (0.5 < (e["kinetic_J"] + e["strain_J"]) / e0 < 2.0)


def test_assembled_stiffness_of_the_spring_with_contact():
    """The default spring's assembled stiffness (beams + every contact point closed and stuck): symmetric, no
    force for a rigid translation (the contact springs act on relative motion, weights 1, -(1 - xi), -xi), and
    its largest frequency between the beams' alone and the Weyl bound that adds the contact springs' own
    bound (what the element route does)."""
    import dataclasses

    from leafspring.fem.rig.dynamic_run import preloaded_start
    from leafspring.fem.solver.model import assembled_max_frequency, assembled_stiffness

    _, _, asm, _, _, _, _ = preloaded_start(load_spring(default_spring_path()), None, None)
    m = asm.model
    K = assembled_stiffness(m)
    scale = np.max(np.abs(K))
    assert np.max(np.abs(K - K.T)) <= 1e-12 * scale
    for d in (0, 1):
        t = np.zeros(m.n_dof)
        t[d::3] = 1.0
        assert np.max(np.abs(K @ t)) <= 1e-9 * scale
    w_beams = assembled_max_frequency(dataclasses.replace(m, contact=None))
    w = assembled_max_frequency(m)
    assert w_beams <= w <= np.sqrt(w_beams**2 + np.max(asm.contact_omega2))
    assert 2.0 / w > critical_time_step(m, asm.contact_omega2)  # the point of it: a longer stable step


def _random_velocity_state(model, seed=0):
    st = State.zero(model)
    st.v[:] = np.random.default_rng(seed).normal(0.0, 1e-3, model.n_dof)
    st.v[model.fixed] = 0.0
    seed_energy_balance(st, 0.5 * np.sum(model.mass * st.v**2))
    return st


@pytest.mark.parametrize("factor", [None, 1.0])
def test_run_at_the_time_step_estimate_is_bounded(factor):
    """Every mode excited (random velocities); 20 000 steps at the default dt (0.9 x estimate) and at the
    estimate itself stay bounded. The energy is that of half-step velocities, which for a mode at w dt
    oscillates by up to ~w dt / 2 about the conserved (shadow) energy, so only a bound is checked here:
    an unstable mode grows by a factor ~2 per step (measured energy ratios 0.99-1.05)."""
    model = uniform_cantilever(0.5, 0.02, 0.005, 20, rotary_scaling=False)
    solver = ExplicitSolver(model)
    assert solver.dt == pytest.approx(0.9 * solver.dt_crit)
    if factor is not None:
        solver = ExplicitSolver(model, dt=factor * solver.dt_crit)
    st = _random_velocity_state(model)
    e0 = st.energy[E_EXTERNAL]
    for _ in range(4):
        solver.run(st, 5000, sample_every=5000)
        assert np.all(np.isfinite(st.q))
        e = st.energies()
        assert 0.5 < (e["kinetic_J"] + e["strain_J"]) / e0 < 2.0


def test_time_step_above_limit_refused():
    model = uniform_cantilever(0.5, 0.02, 0.005, 20)
    sol = ExplicitSolver(model)
    with pytest.raises(SimulationError, match="stability limit") as ei:
        ExplicitSolver(model, dt=1.5 * sol.dt_crit)
    assert f"{sol.dt_crit:.3e}" in str(ei.value)


def test_forced_unstable_run_is_caught():
    """dt = 3 x the limit: the run stops with an error naming step and time, not a silent NaN."""
    model = uniform_cantilever(0.5, 0.02, 0.005, 20)
    dt_crit = ExplicitSolver(model).dt_crit
    solver = ExplicitSolver(model, dt=3 * dt_crit, allow_unstable=True)
    st = _random_velocity_state(model)
    with pytest.raises(SimulationError) as ei:
        solver.run(st, 20000, sample_every=100)
    msg = str(ei.value)
    step = int(re.search(r"step (\d+)", msg).group(1))
    t = float(re.search(r"t = ([-+0-9.eE]+) s", msg).group(1))
    assert 0 < step < 20000
    assert t == pytest.approx(step * solver.dt, rel=1e-5)
    assert "stability limit" in msg and ("NaN" in msg or "blow-up" in msg)


# ---------------------------------------------------------------------------------------------
# 8. flat single parabolic leaf on the rig
# ---------------------------------------------------------------------------------------------

def single_flat_leaf(preload=1000.0):
    spec = load_spring(default_spring_path())
    return dataclasses.replace(spec, leaves=spec.leaves[:1], camber=0.0, preload=preload)


def sol_leaf_stiffness(spec):
    """Rig stiffness of a flat single leaf: each half is a cantilever of length l from the clamp edge loaded by
    R = F/2 at its roller, so by the unit-load method (Castigliano; Timoshenko, *Strength of Materials* I,
    1955, art. 69) F/d = 2 / (int_0^l s^2/EI(s) ds + int_0^l 1/(kGA(s)) ds), h(s) = spec.thickness(0, s)."""
    Es, b = spec.youngs_modulus, spec.width
    Gs = Es / (2 * (1 + spec.poisson_ratio))
    l = spec.half_free_length(0)
    lf = spec.leaves[0]
    s_clip = l * (lf.tip_thickness / lf.center_thickness) ** 2  # kink of the clipped thickness law
    h = lambda s: float(spec.thickness(0, s))  # noqa: E731
    parts = ((0.0, s_clip), (s_clip, l))
    bend = sum(quad(lambda s: s**2 / (Es * b * h(s) ** 3 / 12), a, c, epsrel=1e-12)[0] for a, c in parts)
    shear = sum(quad(lambda s: 1 / (KS * Gs * b * h(s)), a, c, epsrel=1e-12)[0] for a, c in parts)
    return 2.0 / (bend + shear)


def test_single_flat_leaf_rig_stiffness():
    """Measured +0.06 % at 20 mm elements (-0.015 % at 10 mm)."""
    spec = single_flat_leaf()
    k_exact = sol_leaf_stiffness(spec)
    res = static_test(spec, SolverSettings(element_size=0.02))
    err = res.summary["secant_stiffness_N_per_m"] / k_exact - 1.0
    assert abs(err) < 0.01, err
    assert abs(res.summary["tangent_stiffness_load_N_per_m"] / k_exact - 1.0) < 0.01  # linear: tangent = secant
    # no friction, so no loop: what is left is the relaxation's residual, approached from below on loading and
    # from above on unloading (measured 1.96 N at dr_tol = 1e-4 x preload, 0.14 N at 1e-5, 0.007 N at 1e-6)
    assert abs(res.summary["hysteresis_width_N"]) < 5e-3 * spec.preload


# ---------------------------------------------------------------------------------------------
# 9. mesh and its export
# ---------------------------------------------------------------------------------------------

def test_mesh_nodes_at_clamp_edge_tip_and_liner_ends():
    spec = load_spring(default_spring_path())
    size = 0.02
    mesh = build_mesh(spec, size)
    assert np.all(mesh.l0 <= size * (1 + 1e-9))
    centre = np.array([0.0, mesh.arc_centre_y])
    for k, lf in enumerate(spec.leaves):
        nodes = mesh.leaf_nodes[k]
        s = mesh.s_from_tip_node[nodes]
        l = spec.half_free_length(k)
        assert nodes[0] == mesh.clamp_nodes[k]
        assert s[0] == pytest.approx(l, abs=1e-12)  # clamp edge
        assert s[-1] == pytest.approx(0.0, abs=1e-12)  # tip
        assert np.all(np.diff(s) < 0)
        if lf.liner_length > 0:
            assert np.min(np.abs(s - lf.liner_length)) < 1e-12  # liner end
        # no element much shorter than the requested size (the shortest sets the time step)
        assert np.min(-np.diff(s)) > 0.5 * mesh.element_size
        # on leaf k's arc, at the right arc length from the centre (x = 0)
        R = mesh.radii[k]
        d = mesh.X0[nodes] - centre
        np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), R, rtol=1e-12)
        np.testing.assert_allclose(R * np.arctan2(d[:, 0], d[:, 1]), 0.5 * lf.length - s, atol=1e-9)
        np.testing.assert_allclose(mesh.node_thickness[nodes], spec.thickness(k, s), rtol=1e-12)
    assert list(mesh.roller_nodes) == [mesh.leaf_nodes[0][-1]]
    # leaf 1's tips at y = 0 (the spring file's frame)
    assert mesh.X0[mesh.roller_nodes[0], 1] == pytest.approx(0.0, abs=1e-12)


def test_write_mesh_roundtrips_through_meshio(tmp_path):
    import meshio

    spec = load_spring(default_spring_path())
    mesh = build_mesh(spec, 0.02)
    path = write_mesh(mesh, tmp_path / "m.vtu")
    assert path.exists() and not list(tmp_path.glob(".*tmp*"))
    back = meshio.read(path)
    n, ne, nl = mesh.n_nodes, mesh.n_elem, spec.n_leaves
    assert back.points.shape == (2 * n, 3)
    np.testing.assert_allclose(back.points[:n, :2], mesh.X0)
    np.testing.assert_allclose(back.points[n:, :2], mesh.X0 * [-1.0, 1.0])  # mirrored half
    (cells,) = [c.data for c in back.cells if c.type == "line"]
    assert len(cells) == 2 * ne + nl
    np.testing.assert_array_equal(cells[:ne], mesh.conn)
    thick = np.asarray(back.cell_data["thickness"][0])
    leaf = np.asarray(back.cell_data["leaf"][0])
    np.testing.assert_allclose(thick[:ne], mesh.thickness)
    np.testing.assert_array_equal(leaf[:ne], mesh.leaf_of_elem + 1)
    assert set(np.unique(leaf)) == set(range(1, nl + 1))


@pytest.mark.parametrize("size", [0.0, -0.01, float("nan"), float("inf"), 1.0])
def test_bad_element_size_raises(size):
    with pytest.raises(ValueError, match="element_size"):
        build_mesh(load_spring(default_spring_path()), size)


def test_the_arc_root_finder_is_scipys_brentq_bit_for_bit():
    # fem.assembly.mesh carries scipy's Brent step for step (so that a rig command need not import
    # scipy.optimize); the arc of every cambered spring, and the CalculiX deck's half mesh built on it, rest on
    # the same root to the last bit (a last-bit change once moved the deck's element count from 406 to 410)
    import math
    import random

    from leafspring.fem.assembly.mesh import _brentq

    rng = random.Random(7)
    checked = 0
    for _ in range(400):
        half = rng.uniform(0.2, 1.0)
        c = rng.uniform(0.001, 0.3) * half

        def arc(a, half=half, c=c):
            return half * (1.0 - math.cos(a)) / a - c

        p, q = rng.uniform(-3, 3), rng.uniform(0.1, 5)

        def cubic(x, p=p, q=q):
            return x**3 - p * x - q

        for fn, lo, hi in ((arc, 1e-9, math.pi / 2), (cubic, -10.0, 10.0)):
            if fn(lo) * fn(hi) < 0:
                assert _brentq(fn, lo, hi) == brentq(fn, lo, hi)
                checked += 1
    assert checked > 500
    with pytest.raises(ValueError, match="same sign"):
        _brentq(lambda x: x * x + 1.0, -1.0, 1.0)
