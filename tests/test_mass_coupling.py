"""The transverse mass coupling (a selective mass scaling of the elements' relative transverse motion,
``fem.solver.model.Model.mass_coupling``) and the FE spring's fast settings built on it (``vehicle.fe.loop.FE_FAST``).

Checked against closed forms and conservation laws, not against the code's own output: the mass matrix keeps
rigid translations and the vertical momentum (its rows sum to the lumped masses); the explicit kernel's velocity
increment solves that mass matrix (M dv = dt f, the dense matrix solved by NumPy); the step bound is the coupled
mesh's largest frequency (scipy's generalised eigh) and is sharp (a run just below it is bounded, just above it
grows); free vibration keeps the energy; a cantilever's bending frequencies stay within 0.5 % (first) of
Euler-Bernoulli's; and the inertia the fast settings add to the reference spring, as an effective mass on the
quasi-static clamp-displacement shape, changes its stuck stiffness by < 0.1 % at 30 Hz.
"""
import math

import numpy as np
import pytest
import scipy.linalg

from leafspring.fem.rig.cyclic import selectively_scaled
from leafspring.fem.solver.explicit import ExplicitSolver, State
from leafspring.fem.solver.model import (Model, assembled_max_frequency, assembled_stiffness, assembled_time_step,
                                         critical_time_step, mass_matrix, transverse_coupling)
from leafspring.fem.fast_inertia import HORIZONTAL_MASS_SCALE, ROTARY_MASS_SCALE, TRANSVERSE_MASS_SCALE

from naive_beam import assembled_linear_stiffness
from test_fem_core import E, RHO, energy_grew, seed_energy_balance, sol_clamped_free_omega, uniform_cantilever

FAST = {"horizontal": HORIZONTAL_MASS_SCALE, "rotary": ROTARY_MASS_SCALE, "transverse": TRANSVERSE_MASS_SCALE}


def coupled_cantilever(n=40, h=0.01, **kw):
    """A cantilever L = 0.5 m, b = 50 mm (L/h = 50 at the default h) with the fast settings' scalings."""
    return selectively_scaled(uniform_cantilever(0.5, 0.05, h, n), **(kw or FAST))[0]


def free_dofs(model):
    return np.setdiff1d(np.arange(model.n_dof), model.fixed)


def test_the_coupling_keeps_rigid_translation_and_momentum():
    """Each row of the coupled mass matrix sums to the lumped mass of its DOF (a common vertical velocity carries
    the lumped inertia, so the vertical momentum is sum(m v) as without coupling); the coupling is symmetric,
    positive semidefinite and absent at the clamped element; relative motion of two nodes carries 1 + scale."""
    base = uniform_cantilever(0.5, 0.05, 0.01, 40)
    model = coupled_cantilever()
    M = mass_matrix(model)
    np.testing.assert_allclose(M.sum(axis=1), model.mass, rtol=1e-13, atol=0.0)
    np.testing.assert_array_equal(M, M.T)
    C = M - np.diag(model.mass)
    assert np.linalg.eigvalsh(C).min() > -1e-12 * np.abs(C).max()
    assert model.mass_coupling[0] == 0.0 and np.all(model.mass_coupling[1:] > 0.0)  # node 0 is clamped
    np.testing.assert_array_equal(model.mass[1::3], base.mass[1::3])  # the vertical masses stay physical
    # the coupling's energy is sum_e w_e (u_i - u_j)^2 over the elements, for any motion
    u = np.random.default_rng(0).normal(size=model.n_dof)
    c = model.conn
    assert u @ C @ u == pytest.approx(np.sum(model.mass_coupling * (u[3 * c[:, 0] + 1] - u[3 * c[:, 1] + 1]) ** 2),
                                      rel=1e-12)
    # and w_e = scale m_e / 4 with m_e = rho A l0, so two nodes moving against each other (u_i - u_j = 2) carry
    # scale m_e on top of their lumped masses
    l0 = 0.5 / 40
    np.testing.assert_allclose(model.mass_coupling[1:], FAST["transverse"] * RHO * 0.05 * 0.01 * l0 / 4.0, rtol=1e-12)


def test_bad_couplings_are_refused():
    base = uniform_cantilever(0.5, 0.05, 0.01, 8)
    w = transverse_coupling(base, 4.0)
    import dataclasses

    with pytest.raises(ValueError, match="one finite weight"):
        dataclasses.replace(base, mass_coupling=w[:-1])
    with pytest.raises(ValueError, match="one finite weight"):
        dataclasses.replace(base, mass_coupling=-w)
    w0 = w.copy()
    w0[0] = 1.0  # element 0 touches the clamped node 0
    with pytest.raises(ValueError, match="fixed or clamp"):
        dataclasses.replace(base, mass_coupling=w0)
    swapped = Model(base.X0, base.conn[:, ::-1].copy(), base.EA, base.EI, base.GAs, base.mass, base.fixed, base.group)
    with pytest.raises(ValueError, match="consecutive nodes"):
        dataclasses.replace(swapped, mass_coupling=w)
    assert np.all(transverse_coupling(swapped, 4.0) == 0.0)  # the builder leaves such elements uncoupled
    with pytest.raises(ValueError, match="transverse mass scale"):
        transverse_coupling(base, -1.0)
    with pytest.raises(ValueError, match="rotary_mass_scale"):
        selectively_scaled(base, rotary=0.5)


def test_the_kernel_solves_the_coupled_mass_matrix():
    """One explicit step from random velocities and a deflected state: the velocity increment at the free DOFs
    solves M_ff dv = dt f_net (M the dense coupled mass matrix, solved by NumPy), to round-off."""
    model = coupled_cantilever()
    rng = np.random.default_rng(3)
    st = State.zero(model)
    free = free_dofs(model)
    st.q[free] = rng.normal(0.0, 1e-4, free.size)
    st.v[free] = rng.normal(0.0, 1e-2, free.size)
    solver = ExplicitSolver(model, step_bound="assembled")
    v0 = st.v.copy()
    solver.run(st, 1, check_energy=False)
    f = solver.last_net_force
    M = mass_matrix(model)[np.ix_(free, free)]
    dv_ref = np.linalg.solve(M, solver.dt * f[free])
    dv = st.v[free] - v0[free]
    assert np.max(np.abs(dv - dv_ref)) < 1e-12 * np.max(np.abs(dv_ref))
    # and it is not the lumped update: the coupling changes the uy increments
    assert np.max(np.abs(dv - solver.dt * f[free] / model.mass[free])) > 1e-3 * np.max(np.abs(dv_ref))


def test_the_step_bound_is_the_coupled_mesh_s_largest_frequency():
    """The assembled bound with the coupling is the largest frequency of (K, M) by another route (scipy's generalised
    eigh of the dense matrices); the element bound stays below it (the element eigenvalue theorem holds for the
    element-wise partition of the coupled mass matrix); the coupling raises the step over the same scalings without
    it by more than 1.5x."""
    model = coupled_cantilever()
    free = free_dofs(model)
    K = assembled_linear_stiffness(model.X0, model.conn, model.EA, model.EI, model.GAs)[np.ix_(free, free)]
    w2 = scipy.linalg.eigh(K, mass_matrix(model)[np.ix_(free, free)], eigvals_only=True)
    assert assembled_max_frequency(model) == pytest.approx(math.sqrt(w2[-1]), rel=1e-9)
    assert critical_time_step(model) <= assembled_time_step(model)
    uncoupled = coupled_cantilever(horizontal=8.0, rotary=4.0)
    assert assembled_time_step(model) > 1.5 * assembled_time_step(uncoupled)


@pytest.mark.parametrize("factor,stable", [(0.98, True), (1.03, False)])
def test_the_coupled_step_bound_is_sharp(factor, stable):
    """Every mode excited: just below 2 / omega_max of the coupled mesh the run stays bounded, just above it the
    fastest mode grows: the kernel integrates the mass matrix the bound was computed for."""
    model = coupled_cantilever()
    dt = factor * assembled_time_step(model)
    solver = ExplicitSolver(model, dt=dt, allow_unstable=True, step_bound="assembled")
    st = State.zero(model)
    free = free_dofs(model)
    st.v[free] = np.random.default_rng(0).normal(0.0, 1e-3, free.size)
    e0 = 0.5 * st.v @ mass_matrix(model) @ st.v
    seed_energy_balance(st, e0)
    assert energy_grew(solver, st, e0) is not stable


def test_coupled_free_vibration_keeps_the_energy():
    """Released from random velocities (every mode excited), no damping, 20 000 steps: the energy balance, with the
    coupled kinetic energy 1/2 v.M.v, stays closed to < 1e-5 at every check (measured 2.6e-6; 2e-7 uncoupled), and
    kinetic plus strain energy stay the energy given to 1e-4. The lumped formula 1/2 sum(m v^2) would miss the
    coupling's share, about 7 % of this state's kinetic energy."""
    model = coupled_cantilever()
    solver = ExplicitSolver(model, step_bound="assembled")
    st = State.zero(model)
    free = free_dofs(model)
    st.v[free] = np.random.default_rng(1).normal(0.0, 1e-3, free.size)
    e0 = 0.5 * st.v @ mass_matrix(model) @ st.v
    seed_energy_balance(st, e0)
    for _ in range(10):
        solver.run(st, 2000, sample_every=2000)
        assert st.energy_balance_error() < 1e-5
    e = st.energies()
    assert e["external_work_J"] == e0
    assert (e["kinetic_J"] + e["strain_J"]) / e0 == pytest.approx(1.0, abs=1e-4)
    lumped_share = 0.5 * np.sum(model.mass * st.v**2) / (0.5 * st.v @ mass_matrix(model) @ st.v)
    assert lumped_share < 0.95


def test_the_coupled_cantilever_s_bending_frequencies():
    """The fast settings' scalings on a cantilever (L/h = 50, 40 elements) keep its first bending frequency within
    0.5 % and the second within 3 % of Euler-Bernoulli's (Blevins 1979); measured -0.33 %, -2.1 %; without the
    scalings -0.08 %, -0.43 %."""
    model = coupled_cantilever()
    free = free_dofs(model)
    K = assembled_linear_stiffness(model.X0, model.conn, model.EA, model.EI, model.GAs)[np.ix_(free, free)]
    M = mass_matrix(model)[np.ix_(free, free)]
    w2, V = scipy.linalg.eigh(K, M)
    md = np.diag(M)
    is_y = free % 3 == 1
    frac_y = np.sum(md[is_y, None] * V[is_y] ** 2, axis=0) / np.sum(md[:, None] * V**2, axis=0)
    w = np.sqrt(w2[frac_y > 0.5][:2])
    exact = sol_clamped_free_omega(E * 0.05 * 0.01**3 / 12, RHO * 0.05 * 0.01, 0.5)[:2]
    assert abs(w[0] / exact[0] - 1.0) < 0.005
    assert abs(w[1] / exact[1] - 1.0) < 0.03


def test_the_fast_settings_inertia_on_the_reference_spring_is_negligible_at_ride_frequencies():
    """The inertia FE_FAST adds to the reference spring (default mesh), as an effective mass on its quasi-static
    clamp-displacement shape phi (every contact closed and stuck, the ride's regime): phi.(M_fast - M).phi
    (2 pi 30 Hz)^2 is < 0.1 % of the stuck stiffness phi.K.phi (measured 0.077 %, the transverse coupling's share
    0.009 %): what the fast settings neglect, bounded without a time run. Also: the fast settings use the physical
    vertical masses, and their stable step is > 1.8x the default's (the element bound, physical masses)."""
    from leafspring.fem.assembly.assemble import SolverSettings, assemble
    from leafspring.fem.spring import load_spring
    from leafspring.vehicle.fe.loop import FE_FAST

    model = assemble(load_spring(), SolverSettings()).model
    kw = {"horizontal": FE_FAST["horizontal_mass_scale"], "rotary": FE_FAST["rotary_mass_scale"],
          "transverse": FE_FAST["transverse_mass_scale"]}
    fast, damping_mass = selectively_scaled(model, **kw)
    np.testing.assert_array_equal(fast.mass[1::3], model.mass[1::3])
    np.testing.assert_array_equal(damping_mass, model.mass)
    K = assembled_stiffness(model)
    n = model.n_dof
    held = np.zeros(n, dtype=bool)
    held[model.fixed] = True
    held[model.group] = True
    f = np.nonzero(~held)[0]
    phi = np.zeros(n)
    phi[model.group] = 1.0
    phi[f] = np.linalg.solve(K[np.ix_(f, f)], -K[np.ix_(f, model.group)].sum(axis=1))
    k_stuck = phi @ K @ phi
    added = phi @ (mass_matrix(fast) - mass_matrix(model)) @ phi
    assert added > 0.0
    assert added * (2 * math.pi * 30.0) ** 2 / k_stuck < 1e-3
    assert assembled_time_step(fast) > 1.8 * critical_time_step(model)


def test_bad_scales_are_refused_before_any_work(tmp_path, capsys):
    """``cyclic_test`` refuses a rotary scale below 1 or a negative transverse scale before the preload's work, and
    ``leafspring sweep`` the same flags, naming them, with no output written."""
    from leafspring.cli import main
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring

    spec = load_spring()
    with pytest.raises(ValueError, match="rotary_mass_scale = 0.5"):
        cyclic_test(spec, 0.004, 5.0, rotary_mass_scale=0.5)
    with pytest.raises(ValueError, match="transverse_mass_scale = -1"):
        cyclic_test(spec, 0.004, 5.0, transverse_mass_scale=-1.0)
    for flag, value in (("--rotary-mass-scale", "0.5"), ("--transverse-mass-scale", "-1")):
        out = tmp_path / flag.strip("-")
        assert main(["sweep", "--amplitudes", "0.004", "--frequencies", "5", flag, value, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert flag in err and len(err.strip().splitlines()) == 1
        assert not out.exists()


def test_a_scaled_point_records_its_scales_and_their_bound():
    """A rig point with the fast scales (default mesh, 5 Hz, 4 mm) records them and the stiffness share their inertia
    can add on the preload's deflection shape, phi.(M_scaled - M).phi (2 pi f)^2 / S: positive and < 1e-4 (measured
    6.6e-5; on 40 mm elements 1.5e-4, as the coupling's share grows with the element length), above the horizontal
    scaling's share alone; above the scaling frequency no scale is used and none is recorded."""
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring

    kw = {"horizontal_mass_scale": HORIZONTAL_MASS_SCALE, "rotary_mass_scale": ROTARY_MASS_SCALE,
          "transverse_mass_scale": TRANSVERSE_MASS_SCALE, "horizontal_scaling_frequency": 5.0,
          "step_bound": "assembled", "min_cycles": 1, "max_cycles": 1}
    s = cyclic_test(load_spring(), 0.004, 5.0, **kw).summary
    assert s["rotary_mass_scale"] == ROTARY_MASS_SCALE and s["transverse_mass_scale"] == TRANSVERSE_MASS_SCALE
    assert 0.0 < s["selective_inertia_bound_fraction"] < 1e-4
    assert s["selective_inertia_bound_fraction"] > s["horizontal_inertia_bound_fraction"]  # all three, not ux alone
    above = cyclic_test(load_spring(), 0.004, 6.0, **kw).summary
    assert above["horizontal_mass_scale"] == 1.0 and "rotary_mass_scale" not in above
