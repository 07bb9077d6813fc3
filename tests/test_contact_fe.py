"""Contact at the FE level (issue 3): block on a plane, stacked strips, the reference spring.

Kinds of test (design.md): analytic pairs (block on a plane: stick below mu N, slip at mu N,
dissipation mu N x slip; two strips: 2x and 8x a single strip), energy-balance checks (closed
load/unload/reload cycle), a mesh-convergence check, and the independent CalculiX anchor
(``tests/data/calculix_*.csv``, copied from ``shared/anchors/calculix``; see its RESULTS.md).

Runtime: the reference-spring runs use 0.04/0.02/0.01 m elements, 20 increments per branch,
and are shared between tests (cached per (mu, element size)).
"""
from __future__ import annotations

import csv
import math
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from leafspring.contact.kernels import SLIP, STICK, contact_forces
from leafspring.contact.model import ContactSet, FrictionLaw, penalty_stiffness
from leafspring.fem.assembly.assemble import CONTACT_DT_SHRINK, SolverSettings, assemble, contact_dr_stiffness
from leafspring.fem.solver.beam import internal_forces
from leafspring.fem.solver.explicit import E_FRICTION, ExplicitSolver, State
from leafspring.fem.solver.model import Model, element_max_frequency, lumped_mass
from leafspring.fem.solver.relaxation import dr_masses, relax
from leafspring.fem.rig.quasistatic import penetration_fraction as _penetration_fraction
from leafspring.fem.rig import QuasiStatic, static_summary, static_test
from leafspring.fem.spring import load_spring

DATA = Path(__file__).parent / "data"
STEPS = 20  # displacement increments per static branch: 0.1 % of the secant stiffness against 40 (checked by hand)
# dynamic-relaxation residual (fraction of the preload, per DOF) of the reference-spring runs: the rig's
# default 1e-4 leaves a clamp-force error of a few hundred N (it sums the residuals of ~230 DOFs), which
# alone moves the mu = 0 "hysteresis" by up to 0.4 % of the preload and the loop area by 2 %; 1e-5 costs
# about 25 % more iterations
DR_TOL = 1e-5
E_STEEL, NU_STEEL, RHO_STEEL = 206.0e9, 0.3, 7850.0


# ---------------------------------------------------------------------------------------------
# 1. block on a plane: one stiff beam element on a fixed flat master chain (explicit dynamics)
# ---------------------------------------------------------------------------------------------

BLOCK_B, BLOCK_H, BLOCK_L = 0.12, 0.02, 0.10  # [m] width, height, length of the block (one element)
BLOCK_N = 1000.0  # [N] normal load


def block_model(mu):
    """Block (nodes 0, 1, one element) on a fixed plane y = 0 (master chain of nodes 2, 3).

    The block's two vertical DOFs form the force-driven group (the normal load acts on it as a
    rigid body); the slave points are the block's bottom corners; penalty sized like the spring's.
    """
    b, h = BLOCK_B, BLOCK_H
    X0 = np.array([[0.0, h / 2], [BLOCK_L, h / 2], [-1.0, 0.0], [2.0, 0.0]])
    conn = np.array([[0, 1]])
    EA, EI = np.array([E_STEEL * b * h]), np.array([E_STEEL * b * h**3 / 12])
    GAs = np.array([5 / 6 * E_STEEL / (2 * (1 + NU_STEEL)) * b * h])
    mass = lumped_mass(X0, conn, np.array([RHO_STEEL * b * h]), np.array([RHO_STEEL * b * h**3 / 12]))
    mass[6:] = 1.0  # the plane's nodes are fixed; any positive mass
    fixed, group = np.arange(6, 12), np.array([1, 4])
    w_max = float(element_max_frequency(Model(X0, conn, EA, EI, GAs, mass, fixed, group)).max())
    m_s = mass[0]
    kn = 0.5 * penalty_stiffness(m_s, 1e30, w_max, CONTACT_DT_SHRINK)  # the plane is rigid
    cn = 0.1 * 2.0 * math.sqrt(kn * m_s)
    cs = ContactSet(sp_node=[0, 1], sp_off=[[0.0, -h / 2]] * 2, sp_chain=[0, 0], sp_kn=[kn, kn], sp_kt=[kn, kn],
                    sp_cn=[cn, cn], mp_node=[2, 3], mp_off=[[0.0, 0.0]] * 2, chain_ptr=[0, 2])
    model = Model(X0, conn, EA, EI, GAs, mass, fixed, group, contact=cs, friction=FrictionLaw.coulomb(mu))
    solver = ExplicitSolver(model, contact_omega2=np.array([2.0 * kn / m_s]))
    return model, solver, kn


def _push(solver, state, T_of_t, n_steps):
    """Run with the normal load on the block and a horizontal force T(t) [N] at its centre."""
    f_pat = np.zeros(solver.model.n_dof)
    f_pat[0] = f_pat[3] = 0.5
    solver.run(state, n_steps, mode=1, drive=lambda t: np.full(len(t), -BLOCK_N), f_ext=f_pat, load=T_of_t,
               sample_every=n_steps)


def _slave_displacement_x(model, state):
    """x displacement of each slave point [m] (node motion plus the rotated offset)."""
    cs = model.contact
    th = state.q[3 * cs.sp_node + 2]
    ox, oy = cs.sp_off[:, 0], cs.sp_off[:, 1]
    return state.q[3 * cs.sp_node] + (np.cos(th) * ox - np.sin(th) * oy) - ox


@lru_cache(maxsize=None)
def block_on_plane(mu, sign, fraction, n_hold=40000):
    """Settle under N, ramp T to sign*fraction*mu*N over 5000 steps, hold ``n_hold`` steps.

    Returns the states after settling, after the ramp, half-way through the hold and at its end.
    """
    model, solver, kn = block_model(mu)
    st = State.zero(model)
    _push(solver, st, lambda t: np.zeros(len(t)), 20000)  # normal contact settles (contact damping)
    settled = st.copy()
    T = sign * fraction * mu * BLOCK_N
    t0, n_ramp = st.t, 5000
    _push(solver, st, lambda t: T * np.clip((t - t0) / (n_ramp * solver.dt), 0.0, 1.0), n_ramp)
    ramped = st.copy()
    _push(solver, st, lambda t: np.full(len(t), T), n_hold // 2)
    half = st.copy()
    _push(solver, st, lambda t: np.full(len(t), T), n_hold // 2)
    return model, kn, settled, ramped, half, st


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_block_sticks_below_mu_N(sign):
    mu = 0.3
    model, kn, settled, ramped, half, end = block_on_plane(mu, sign, 0.99)
    assert np.all(end.contact.status == STICK)
    u_half, u_end = _slave_displacement_x(model, half), _slave_displacement_x(model, end)
    elastic = 0.99 * mu * BLOCK_N / (2 * kn)  # both stick springs share T
    assert np.all(sign * u_end > 0)
    assert np.all(np.abs(u_end) < 1.5 * elastic)  # elastic pre-slip only (plus the block's own compliance)
    assert np.all(np.abs(u_end - u_half) < 1e-3 * elastic)  # no creep during the hold
    assert end.energy[E_FRICTION] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_block_slips_at_mu_N_and_dissipates_mu_N_slip(sign):
    mu = 0.3
    model, kn, settled, ramped, half, end = block_on_plane(mu, sign, 1.01)
    cs = model.contact
    assert np.all(end.contact.status == SLIP)
    u = _slave_displacement_x(model, end)
    assert np.all(sign * u > 100 * mu * BLOCK_N / (2 * kn))  # gross slip, far beyond the elastic pre-slip
    # the transmitted friction force is mu times the normal force (the normal force from the penetration)
    FN = -cs.sp_kn * end.contact.gap
    assert abs(end.contact.T.sum()) == pytest.approx(mu * FN.sum(), rel=1e-6)
    assert FN.sum() == pytest.approx(BLOCK_N, rel=0.01)
    # dissipation = mu N x slip, slip = slave-point travel minus the stick springs' stretch -T/kt
    slip = u + end.contact.T / cs.sp_kt
    expected = float(np.sum(mu * FN * np.abs(slip)))
    assert end.energy[E_FRICTION] == pytest.approx(expected, rel=0.01)
    assert end.energy[E_FRICTION] == pytest.approx(mu * BLOCK_N * float(np.mean(np.abs(slip))), rel=0.01)


# ---------------------------------------------------------------------------------------------
# 2. two identical stacked strips as a cantilever (dynamic relaxation)
# ---------------------------------------------------------------------------------------------

STRIP_B, STRIP_H, STRIP_L, STRIP_LE = 0.12, 0.01, 0.5, 0.02  # [m]; L/h = 50: shear compliance 3e-4 of bending
STRIP_P = 10.0  # [N] tip load
CLAMP_PRESSURE = 100.0  # [N/m] self-equilibrated pressure pressing the strips together (bonded case)


def strips_model(n, mu=0.0, kt_factor=1.0):
    """``n`` identical strips stacked at y = 0, h, ..., all clamped at x = 0; contact between neighbours.

    Slave points: the upper strip's bottom at every node but the clamped one. Master chain: the lower
    strip's top, extended by a rigid tab of half an element beyond its tip, so that the upper strip's
    tip point (at xi = 1 of the last segment) is not on the chain's very end, where round-off would
    toggle it between "on" and "off the chain" and stall the dynamic relaxation.
    """
    ne = int(round(STRIP_L / STRIP_LE))
    xs = np.linspace(0.0, STRIP_L, ne + 1)
    X0 = np.vstack([np.c_[xs, np.full_like(xs, k * STRIP_H)] for k in range(n)])
    conn = np.vstack([np.c_[np.arange(ne), np.arange(1, ne + 1)] + k * (ne + 1) for k in range(n)])
    b, h, ne_all = STRIP_B, STRIP_H, len(conn)
    EA, EI = np.full(ne_all, E_STEEL * b * h), np.full(ne_all, E_STEEL * b * h**3 / 12)
    GAs = np.full(ne_all, 5 / 6 * E_STEEL / (2 * (1 + NU_STEEL)) * b * h)
    mass = lumped_mass(X0, conn, np.full(ne_all, RHO_STEEL * b * h), np.full(ne_all, RHO_STEEL * b * h**3 / 12))
    clamp = np.arange(n) * (ne + 1)
    fixed = np.sort(np.concatenate([3 * clamp, 3 * clamp + 1, 3 * clamp + 2]))
    no_group = np.zeros(0, np.int64)
    base = Model(X0, conn, EA, EI, GAs, mass, fixed, no_group)
    if n == 1:
        return base, ne
    w_max = float(element_max_frequency(base).max())
    sp_node, sp_chain, mp_node, mp_off, chain_ptr = [], [], [], [], [0]
    for k in range(n - 1):
        lower = list(range(k * (ne + 1), (k + 1) * (ne + 1)))
        mp_node += lower + [lower[-1]]
        mp_off += [[0.0, h / 2]] * (ne + 1) + [[STRIP_LE / 2, h / 2]]
        chain_ptr.append(len(mp_node))
        sp_node += list(range((k + 1) * (ne + 1) + 1, (k + 2) * (ne + 1)))
        sp_chain += [k] * ne
    m_t = mass[0::3]
    kn = 0.5 * penalty_stiffness(m_t[sp_node], m_t.min(), w_max, CONTACT_DT_SHRINK)  # as fem.assembly.assemble sizes it
    cs = ContactSet(sp_node=sp_node, sp_off=[[0.0, -h / 2]] * len(sp_node), sp_chain=sp_chain, sp_kn=kn,
                    sp_kt=kt_factor * kn, sp_cn=np.zeros(len(sp_node)), mp_node=mp_node, mp_off=mp_off,
                    chain_ptr=chain_ptr)
    return Model(X0, conn, EA, EI, GAs, mass, fixed, no_group, contact=cs, friction=FrictionLaw.coulomb(mu)), ne


@lru_cache(maxsize=None)
def strips_tip_stiffness(n, mu=0.0, pressure=0.0, kt_factor=1.0):
    """Tip stiffness [N/m] of the top strip under a tip load ``STRIP_P`` from the (pressed) rest state.

    ``pressure`` [N/m] pushes the top strip down and the bottom strip up (equal and opposite: no net
    load on the stack), so that the interface carries a normal pressure everywhere.
    Returns (stiffness, final contact status).
    """
    model, ne = strips_model(n, mu, kt_factor)
    solver = ExplicitSolver(model)
    extra = contact_dr_stiffness(SimpleNamespace(model=model)) if model.contact is not None else None
    mass = dr_masses(model, extra)
    st = State.zero(model)
    f = np.zeros(model.n_dof)
    if pressure and n > 1:
        w = np.full(ne + 1, STRIP_LE)
        w[[0, -1]] = STRIP_LE / 2
        f[3 * ((n - 1) * (ne + 1) + np.arange(ne + 1)) + 1] -= pressure * w
        f[3 * np.arange(ne + 1) + 1] += pressure * w
    tol = 1e-5 * STRIP_P
    relax(solver, st, f_ext=f, load_value=1.0, tol=tol, max_iter=500000, mass=mass)
    tip = 3 * (n * (ne + 1) - 1) + 1
    u0 = st.q[tip]
    f[tip] -= STRIP_P
    relax(solver, st, f_ext=f, load_value=1.0, tol=tol, max_iter=500000, mass=mass)
    status = st.contact.status.copy() if st.contact is not None else None
    return STRIP_P / (u0 - st.q[tip]), status


def _timoshenko_tip_compliance(EI, kGA):
    return STRIP_L**3 / (3 * EI) + STRIP_L / kGA


def test_single_strip_matches_timoshenko():
    EI = E_STEEL * STRIP_B * STRIP_H**3 / 12
    kGA = 5 / 6 * E_STEEL / (2 * (1 + NU_STEEL)) * STRIP_B * STRIP_H
    k1, _ = strips_tip_stiffness(1)
    assert k1 == pytest.approx(1 / _timoshenko_tip_compliance(EI, kGA), rel=2e-3)


def test_two_strips_frictionless_twice_a_single_strip():
    k1, _ = strips_tip_stiffness(1)
    k2, status = strips_tip_stiffness(2, mu=0.0)
    assert k2 / k1 == pytest.approx(2.0, rel=0.02)
    assert status[-1] != 0  # they touch at the tip


def test_two_strips_bonded_eight_times_a_single_strip():
    """mu = 100 with a clamping pressure: the whole interface sticks and the pair bends as one 2h strip.

    Coulomb friction needs normal pressure to carry the shear flow 0.75 P / h of the bonded pair; a tip
    load alone gives pressure only at the two ends of the interface (the pair is then about 4.4x, not 8x),
    so the strips are pressed together first by CLAMP_PRESSURE = 100 N/m >= 0.75 P / (mu h) = 7.5 N/m.
    """
    k1, _ = strips_tip_stiffness(1)
    kb, status = strips_tip_stiffness(2, mu=100.0, pressure=CLAMP_PRESSURE)
    assert np.all(status == STICK)
    assert kb / k1 == pytest.approx(8.0, rel=0.03)


def test_bond_stiffens_towards_the_composite_strip_with_the_tangential_penalty():
    """With k_t = k_n (the time-step-limited penalty) the bond has a slip compliance (about -1.2 %
    against the composite strip); a 16x stiffer k_t closes it to the Timoshenko composite within 0.5 %."""
    EI = E_STEEL * STRIP_B * STRIP_H**3 / 12
    kGA = 5 / 6 * E_STEEL / (2 * (1 + NU_STEEL)) * STRIP_B * STRIP_H
    composite = _timoshenko_tip_compliance(EI, kGA) / _timoshenko_tip_compliance(8 * EI, 2 * kGA)
    k1, _ = strips_tip_stiffness(1)
    soft, _ = strips_tip_stiffness(2, mu=100.0, pressure=CLAMP_PRESSURE)
    stiff, _ = strips_tip_stiffness(2, mu=100.0, pressure=CLAMP_PRESSURE, kt_factor=16.0)
    assert soft / k1 < stiff / k1 < composite * 1.001
    assert stiff / k1 == pytest.approx(composite, rel=0.005)


# ---------------------------------------------------------------------------------------------
# reference spring: shared runs
# ---------------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def reference_spec(mu):
    return replace(load_spring(), friction=float(mu))


def settings(element_size):
    return SolverSettings(element_size=element_size, dr_tol=DR_TOL)


@lru_cache(maxsize=None)
def static(mu, element_size):
    return static_test(reference_spec(mu), settings(element_size), steps=STEPS)


@lru_cache(maxsize=None)
def closed_cycle(mu, element_size):
    """Load 0 -> x_peak, unload -> x_min, reload -> x_peak with the static test's reversal points and step.

    The part from the first arrival at x_peak to the second is a closed cycle. Returns a namespace with
    the path (x, F, stored energy, friction dissipation), the index of the first peak and the largest
    penetration fraction met along the path.
    """
    ref = static(mu, element_size)
    x_peak = float(ref.displacement[ref.branch == "load"].max())
    x_min = float(ref.displacement[ref.branch == "unload"].min())
    asm = assemble(reference_spec(mu), settings(element_size))
    qs = QuasiStatic(asm)
    n_load = STEPS
    n_cycle = int(round(STEPS * (x_peak - x_min) / x_peak))
    path = np.concatenate([np.linspace(0.0, x_peak, n_load + 1)[1:], np.linspace(x_peak, x_min, n_cycle + 1)[1:],
                           np.linspace(x_min, x_peak, n_cycle + 1)[1:]])
    x, F, E, D, pen = [0.0], [0.0], [0.0], [0.0], 0.0
    for d in path:
        F.append(qs.move_to(d))
        x.append(d), E.append(qs.stored_energy()), D.append(qs.friction_dissipation())
        pen = max(pen, _penetration_fraction(asm, qs.state))
    return SimpleNamespace(x=np.array(x), F=np.array(F), E=np.array(E), D=np.array(D), i_peak=n_load,
                           max_penetration_fraction=pen, preload=asm.spec.preload)


# ---------------------------------------------------------------------------------------------
# 3. mu = 0: no hysteresis
# ---------------------------------------------------------------------------------------------

def test_reference_spring_frictionless_load_and_unload_coincide():
    r = static(0.0, 0.02)
    s, P = r.summary, r.summary["preload_N"]
    assert abs(s["hysteresis_width_N"]) < 0.005 * P
    # loop energy: below that of a 0.5 %-of-preload band over the unload range
    x_range = r.displacement[r.branch == "load"].max() - r.displacement[r.branch == "unload"].min()
    assert abs(s["loop_energy_J"]) < 0.005 * P * x_range
    assert s["friction_dissipation_J"] == 0.0


# ---------------------------------------------------------------------------------------------
# 4. mu = 0.3: energy balance and friction dissipation = area of a closed loop
# ---------------------------------------------------------------------------------------------

def test_reference_spring_energy_balance_closes():
    s = static(0.3, 0.02).summary
    assert s["energy_balance_error"] < 0.01


def test_reference_spring_friction_dissipation_equals_closed_loop_area():
    c = closed_cycle(0.3, 0.02)
    i = c.i_peak
    x, F = c.x[i:], c.F[i:]
    area = float(np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(x)))  # closed path integral of F dx
    dissipated = float(c.D[-1] - c.D[i])
    # the loop is closed: same displacement, force and stored energy at both ends
    assert x[-1] == pytest.approx(x[0], abs=1e-12)
    assert abs(F[-1] - F[0]) < 0.005 * c.preload
    assert abs(c.E[-1] - c.E[i]) < 0.01 * area
    assert area > 0.0
    assert dissipated == pytest.approx(area, rel=0.02)
    # and the whole path balances: external work = stored + dissipated
    W = np.concatenate([[0.0], np.cumsum(0.5 * (c.F[1:] + c.F[:-1]) * np.diff(c.x))])
    assert np.max(np.abs(W - c.E - c.D)) < 0.01 * np.max(W)


# ---------------------------------------------------------------------------------------------
# 5. mesh convergence of the secant stiffness
# ---------------------------------------------------------------------------------------------

def test_reference_spring_secant_stiffness_mesh_convergence():
    k = [static(0.3, h).summary["secant_stiffness_N_per_m"] for h in (0.04, 0.02, 0.01)]
    assert k[2] == pytest.approx(k[1], rel=0.01)
    assert k[1] == pytest.approx(k[0], rel=0.01)


# ---------------------------------------------------------------------------------------------
# 6. against CalculiX
# ---------------------------------------------------------------------------------------------

def read_calculix(mu):
    name = "calculix_reference_static.csv" if mu else "calculix_reference_static_mu0.csv"
    with open(DATA / name, newline="") as fh:
        rows = list(csv.DictReader(fh))
    x = np.array([float(r["displacement_m"]) for r in rows])
    F = np.array([float(r["force_N"]) for r in rows])
    return x, F, np.array([r["branch"] for r in rows])


def overlay_difference(mu, element_size, branch="load"):
    """Largest |F_leafspring - F_CalculiX| along a branch, over the common range, as a fraction of the preload."""
    r = static(mu, element_size)
    xc, Fc, bc = read_calculix(mu)
    xl, Fl = r.displacement[r.branch == branch], r.force[r.branch == branch]
    if branch == "unload":  # both branches start at the reversal point, the last of the load branch
        xl = np.append(xl, r.displacement[r.branch == "load"].max())
        Fl = np.append(Fl, r.force[r.branch == "load"].max())
    o = np.argsort(xl)
    xl, Fl = xl[o], Fl[o]
    sel = (bc == branch) & (xc >= xl[0]) & (xc <= xl[-1])
    return float(np.max(np.abs(np.interp(xc[sel], xl, Fl) - Fc[sel])) / r.summary["preload_N"])


@pytest.mark.parametrize("mu,k_doc", [(0.0, 2.2280e6), (0.3, 2.3094e6)])
def test_calculix_figures_reproduced_from_its_curves(mu, k_doc):
    xc, Fc, bc = read_calculix(mu)
    s = static_summary(xc, Fc, bc, reference_spec(mu).preload)
    assert s["secant_stiffness_N_per_m"] == pytest.approx(k_doc, rel=1e-4)
    if mu:
        assert s["hysteresis_width_N"] == pytest.approx(4346.0, rel=1e-3)


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_reference_spring_secant_stiffness_matches_calculix(mu):
    xc, Fc, bc = read_calculix(mu)
    ref = static_summary(xc, Fc, bc, reference_spec(mu).preload)
    s = static(mu, 0.02).summary
    assert s["secant_stiffness_N_per_m"] == pytest.approx(ref["secant_stiffness_N_per_m"], rel=0.03)


def test_reference_spring_hysteresis_width_matches_calculix():
    xc, Fc, bc = read_calculix(0.3)
    ref = static_summary(xc, Fc, bc, reference_spec(0.3).preload)
    s = static(0.3, 0.02).summary
    assert s["hysteresis_width_N"] == pytest.approx(ref["hysteresis_width_N"], rel=0.15)


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_reference_spring_load_curve_overlays_calculix(mu):
    """Along the whole load branch (0 .. 1.5 preload) the force stays within 3 % of the preload of CalculiX's."""
    assert overlay_difference(mu, 0.02, "load") < 0.03


# ---------------------------------------------------------------------------------------------
# 7. penetration and the time-step cost of contact
# ---------------------------------------------------------------------------------------------

def test_reference_spring_penetration_below_one_percent():
    assert static(0.3, 0.02).summary["max_penetration_fraction"] < 0.01
    assert static(0.0, 0.02).summary["max_penetration_fraction"] < 0.01
    assert closed_cycle(0.3, 0.02).max_penetration_fraction < 0.01  # the largest along the path (at 1.5 preload)


@lru_cache(maxsize=None)
def peak_penetration(mu, element_size):
    """Largest penetration fraction at the peak of the static test (1.5 preload), loaded in STEPS increments."""
    ref = static(mu, element_size)
    x_peak = float(ref.displacement[ref.branch == "load"].max())
    asm = assemble(reference_spec(mu), settings(element_size))
    qs = QuasiStatic(asm)
    for d in np.linspace(0.0, x_peak, STEPS + 1)[1:]:
        qs.move_to(d)
    return _penetration_fraction(asm, qs.state)


def test_reference_spring_penetration_below_one_percent_on_the_finest_mesh():
    assert peak_penetration(0.3, 0.01) < 0.01


@pytest.mark.parametrize("element_size", [0.04, 0.02, 0.01])
def test_contact_time_step_shrink_within_stated_factor(element_size):
    asm = assemble(reference_spec(0.3), settings(element_size))
    w_beam = 2.0 / asm.dt_beam
    dt_contact = 2.0 / math.sqrt(w_beam**2 + float(np.max(asm.contact_omega2)))
    assert dt_contact / asm.dt_beam >= CONTACT_DT_SHRINK * (1 - 1e-12)
    solver = ExplicitSolver(asm.model, contact_omega2=asm.contact_omega2)
    assert solver.dt_crit == pytest.approx(dt_contact, rel=1e-12)


def _linear_stiffness(model, state, with_contact):
    """Tangent stiffness at ``state`` by central differences of the kernels' forces, free DOFs only.

    Contact as the quasi-static friction mode evaluates it (stick springs from the state at entry),
    with friction large enough that every closed contact sticks (the stiffest case).
    """
    cs, n = model.contact, model.n_dof
    q0 = state.q.copy()
    free = np.ones(n, bool)
    free[model.fixed] = False
    free[model.group] = False
    idx = np.flatnonzero(free)

    def force(q):
        f, out = np.zeros(n), np.zeros(2)
        internal_forces(model.X0, q, np.zeros(n), model.conn, model.l0, model.c0, model.s0, model.EA, model.EI,
                        model.GAs, 0.0, f, out)
        if with_contact:
            c = state.contact
            fc, e = np.zeros(n), np.zeros(4)
            contact_forces(model.X0, q, q - q0, 1.0, cs.sp_node, cs.sp_off, cs.sp_chain, cs.sp_kn, cs.sp_kt,
                           np.zeros(cs.n_slaves), cs.mp_node, cs.mp_off, cs.chain_ptr, 1e6, 1e6, 0.0,
                           c.seg.copy(), c.T.copy(), c.gap.copy(), c.xi.copy(), c.status.copy(), fc, e)
            f -= fc
        return f

    eps = 1e-9
    K = np.empty((n, len(idx)))
    for col, j in enumerate(idx):
        dq = np.zeros(n)
        dq[j] = eps
        K[:, col] = (force(q0 + dq) - force(q0 - dq)) / (2 * eps)
    K = K[idx]
    return 0.5 * (K + K.T), idx


def test_contact_time_step_estimate_is_conservative_at_the_preload():
    """The stable step of the linearised model at the preload (beam + closed contacts, all sticking)
    is no shorter than the estimate the solver uses."""
    asm = assemble(reference_spec(0.3), settings(0.02))
    qs = QuasiStatic(asm)
    d_p = static(0.3, 0.02).summary["deflection_at_preload_m"]
    for d in np.linspace(0.0, d_p, 11)[1:]:
        qs.move_to(d)
    assert np.any(qs.state.contact.status > 0)
    K, idx = _linear_stiffness(asm.model, qs.state, with_contact=True)
    d = 1.0 / np.sqrt(asm.model.mass[idx])
    dt_true = 2.0 / math.sqrt(np.linalg.eigvalsh(K * d[:, None] * d[None, :])[-1])
    assert dt_true >= ExplicitSolver(asm.model, contact_omega2=asm.contact_omega2).dt_crit


def test_liner_pad_is_part_of_the_section_of_its_leaf():
    """Reference spring: under leaf 2's tip liner leaf 1 is clipped at its 12 mm tip thickness and leaf 2 at
    10 mm, so the pad fills 28 - (10 + 12)/2 = 17 mm all along, and the bonded section is 2.7^3 times stiffer
    in bending. Under leaf 3's liner leaf 2 thickens from its 10 mm tip clip (62.5 mm from its tip) on, so the
    pad is 18 mm at the tip and thinner inward. The contact point on the pad's bottom face at the tip (found
    on the lower leaf's discretised surface) sits h/2 + t below the node."""
    from leafspring.fem.assembly.mesh import build_mesh, liner_thickness

    spec = load_spring()
    bonded, bare = build_mesh(spec), build_mesh(spec, bonded_liners=False)
    cs = assemble(spec).model.contact
    for k, t_tip in ((1, 0.017), (2, 0.018)):
        lf = spec.leaves[k]
        half = 0.5 * lf.length
        t = liner_thickness(spec, k, half - np.linspace(0.0, lf.liner_length, 9))
        assert t[0] == pytest.approx(t_tip, abs=1e-12)
        if k == 1:
            assert np.allclose(t, t_tip, rtol=0, atol=1e-12)
        else:
            assert np.all(np.diff(t) <= 0) and t[-1] > 0.016
        e_leaf = bonded.leaf_of_elem == k
        under = e_leaf & (np.max(bonded.s_from_tip_node[bonded.conn], axis=1) <= lf.liner_length + 1e-9)
        assert under.sum() == 2  # 20 mm elements over the 40 mm liner
        ratio = bonded.EI[under] / bare.EI[under]
        if k == 1:
            assert np.allclose(ratio, ((lf.tip_thickness + t_tip) / lf.tip_thickness) ** 3, rtol=1e-12)
        else:
            assert np.all((ratio > 2.6**3) & (ratio < 2.8**3))
        assert np.array_equal(bonded.EI[e_leaf & ~under], bare.EI[e_leaf & ~under])
        (s,) = np.flatnonzero(cs.sp_node == bonded.leaf_nodes[k][-1])
        # the discretised surface lies inside the arc by at most the chord sag l^2 / (8 R) = 8 um (20 mm chords,
        # R ~ 6 m; 4 xi (1 - xi) of it at the chord coordinate xi)
        sag = bonded.element_size**2 / (8 * bonded.radii[k - 1])
        assert 0.5 * sag < np.hypot(*cs.sp_off[s]) - (0.5 * lf.tip_thickness + t_tip) <= 1.01 * sag


CCX_LOOPS = Path(__file__).resolve().parents[1] / "benchmarks" / "calculix" / "results"


def _ccx_loop(mu, A):
    from leafspring.gap.reference import read_loop_csv

    return read_loop_csv(CCX_LOOPS / f"loop_mu{mu:g}_A{A * 1e3:g}mm.csv")


@pytest.mark.slow
@pytest.mark.parametrize("A", [0.001, 0.010])
def test_cyclic_loop_matches_calculix_in_stick_micro_slip_and_sliding(A):
    """Issue 10: the rig's cyclic test at 2 Hz (inertia < 0.1 % of S and E there) against the stored CalculiX
    plane-stress continuum loop about the preload (benchmarks/calculix), mu = 0.3: S within 2 %, loop energy
    within 10 %, stuck stiffness after the top reversal within 5 %; energy balance closed to 1 %."""
    from leafspring.fem.metrics.loops import loop_metrics, stuck_stiffness
    from leafspring.fem.rig import cyclic_test

    x_c, F_c = _ccx_loop(0.3, A)
    ref = loop_metrics(x_c, F_c, 1.0)
    r = cyclic_test(load_spring(), A, 2.0)
    last = r.time >= r.cycle_start[-1] - 1e-12
    x, F = r.displacement[last], r.force[last]
    m = loop_metrics(x, F, 2.0)
    assert m.stiffness == pytest.approx(ref.stiffness, rel=0.02)
    assert m.loop_energy == pytest.approx(ref.loop_energy, rel=0.10)
    assert stuck_stiffness(x, F) == pytest.approx(stuck_stiffness(x_c, F_c), rel=0.05)
    assert r.summary["energy_balance_error"] < 0.01
