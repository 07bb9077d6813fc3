"""Frequency-range structural damping (``leafspring.fem.rig.damping.band``): kernel against its NumPy twin, and the
damping ratio of free decays at two frequencies against the closed form xi(f) of the band."""
from __future__ import annotations

import math

import numpy as np
import pytest

from leafspring.fem.solver.beam import internal_forces_relative
from leafspring.fem.rig.damping import band, ratio_at
from leafspring.fem.solver.explicit import E_STRAIN, ExplicitSolver, State
from leafspring.fem.spring import SpringFileError, load_spring, loads_spring

from naive_beam import naive_internal_forces_relative
from test_fem_core import random_configuration, relax, seed_energy_balance, tip_load, uniform_cantilever


def test_band_holds_the_ratio_at_both_ends_and_dips_between():
    spec = load_spring()
    f1, f2 = spec.damping_frequency, spec.damping_upper_frequency
    xi = ratio_at(spec, [f1, f2])
    np.testing.assert_allclose(xi, spec.damping_ratio, rtol=1e-12)
    f = np.geomspace(f1, f2, 50)
    inside = ratio_at(spec, f)
    assert inside.min() > 0.75 * spec.damping_ratio  # a 1:5 band dips to ~0.8 x ratio
    assert inside.max() <= spec.damping_ratio * (1 + 1e-12)
    # the fast modes the step resolves are hardly damped, the slow ones more (mass term)
    assert ratio_at(spec, 1e5) < 0.02 * spec.damping_ratio
    assert ratio_at(spec, 2.0) > 10 * spec.damping_ratio


def test_band_without_upper_end_is_mass_proportional():
    alpha, beta, tau = band(0.005, 50.0, 0.0)
    assert beta == 0.0 and tau == 0.0
    assert alpha == pytest.approx(2 * 0.005 * 2 * math.pi * 50.0, rel=1e-15)
    assert band(0.0, 50.0, 250.0) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("beta_a", [1.0, 0.05])
def test_relative_filtered_kernel_equals_naive_twin(seed, beta_a):
    X0, q, v, conn, l0, c0, s0, EA, EI, GAs = random_configuration(seed)
    rng = np.random.default_rng(100 + seed)
    phi = rng.normal(size=q.size)
    beta, v_ref = 2.5e-5, 0.37
    d_k = rng.normal(size=(conn.shape[0], 6))
    d_n = d_k.copy()
    for step in range(3):  # the filter state carries over from call to call
        vs = v * (1.0 + 0.3 * step)
        f_k, out_k = np.full(q.size, np.nan), np.full(2, np.nan)
        f_n, out_n = np.zeros(q.size), np.zeros(2)
        internal_forces_relative(X0, q, vs, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, phi, v_ref, d_k, f_k, out_k)
        naive_internal_forces_relative(X0, q, vs, conn, l0, c0, s0, EA, EI, GAs, beta, beta_a, phi, v_ref, d_n,
                                       f_n, out_n)
        np.testing.assert_allclose(f_k, f_n, rtol=1e-10, atol=1e-10 * np.max(np.abs(f_n)))
        np.testing.assert_allclose(out_k, out_n, rtol=1e-10)
        if beta_a < 1.0:
            np.testing.assert_allclose(d_k, d_n, rtol=1e-10, atol=1e-12)


def _decay_ratio(length, alpha, beta, tau, periods=40):
    """Free decay of a steel cantilever (20 x 20 mm, 10 elements) released from a tip-load shape:
    (first natural frequency [Hz], damping ratio from the log decrement of the tip displacement's peaks)."""
    b = h = 0.02
    n = 10
    tip_uy = np.array([3 * n + 1])
    model = uniform_cantilever(length, b, h, n, group=tip_uy)
    plain = uniform_cantilever(length, b, h, n)
    st = State.zero(plain)
    relax(ExplicitSolver(plain), st, f_ext=tip_load(plain, 100.0), load_value=1.0, tol=1e-6 * 100.0)
    st = State(0.0, st.q.copy(), np.zeros(model.n_dof), st.energy.copy())
    seed_energy_balance(st, st.energy[E_STRAIN])
    solver = ExplicitSolver(model, alpha=alpha, beta=beta, beta_tau=tau)
    f_est = 0.5596 * h * math.sqrt(206e9 / (12 * 7850.0)) / length ** 2  # Euler-Bernoulli cantilever
    n_steps = int(periods / f_est / solver.dt)
    rec, _ = solver.run(st, n_steps, mode=1, drive=lambda t: np.zeros(len(t)), sample_every=5)
    y = rec.group_u
    i = np.nonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]))[0] + 1  # maxima
    i = i[y[i] > 0]
    t_pk, y_pk = rec.time[i], y[i]
    fn = (len(t_pk) - 1) / (t_pk[-1] - t_pk[0])
    slope = np.polyfit(t_pk, np.log(y_pk), 1)[0]  # -xi omega_n
    return fn, -slope / (2 * math.pi * fn), rec


@pytest.mark.parametrize("length", [0.544, 0.274])  # first modes near 56 Hz and 220 Hz
def test_free_decay_has_the_band_ratio(length):
    """Closed form: a mode at f_n decays with xi(f_n) = alpha/(2 w) + beta w / (2 (1 + (w tau)^2)).

    The band's two terms (mass-proportional, low-passed stiffness-proportional) are set so that the ratio is
    the default 0.0048 at 50 Hz and 250 Hz: both decays must give ratio_at(f_n) within 3 %."""
    spec = load_spring()
    alpha, beta, tau = spec.damping_coefficients
    fn, xi, rec = _decay_ratio(length, alpha, beta, tau)
    expected = float(ratio_at(spec, fn))
    assert xi == pytest.approx(expected, rel=0.03)
    assert rec.energy_balance_error < 1e-3
    # the beta term carries a real share at the upper mode: without it the decay is much slower there
    if fn > 150:
        _, xi_mass_only, _ = _decay_ratio(length, alpha, 0.0, 0.0)
        assert xi_mass_only < 0.5 * xi


def test_filtered_beta_keeps_the_step():
    """The low-passed beta term takes at most sqrt(1 + beta/tau) off the step; unfiltered, the same beta cuts it
    by the Rayleigh bound."""
    spec = load_spring()
    alpha, beta, tau = spec.damping_coefficients
    model = uniform_cantilever(0.5, 0.02, 0.02, 40)
    dt0 = ExplicitSolver(model).dt
    dt_f = ExplicitSolver(model, alpha=alpha, beta=beta, beta_tau=tau).dt
    dt_u = ExplicitSolver(model, alpha=alpha, beta=beta).dt
    assert dt_f >= dt0 / math.sqrt(1 + beta / tau) * (1 - 1e-3)
    assert dt_f > 0.97 * dt0
    assert dt_u < 0.8 * dt0


def test_spring_file_upper_frequency_is_checked():
    base = load_spring().to_toml()
    assert "upper_frequency = 250.0" in base
    bad = base.replace("upper_frequency = 250.0", "upper_frequency = 40.0")
    with pytest.raises(SpringFileError, match="damping.upper_frequency"):
        loads_spring(bad, "bad.toml")
    off = loads_spring(base.replace("upper_frequency = 250.0", "upper_frequency = 0.0"), "off.toml")
    assert off.damping_coefficients[1] == 0.0
    assert loads_spring(base, "same.toml") == load_spring()
