"""Surrogate kernels against a plain-Python twin, and analytic limits of the 1-D spring model."""
from dataclasses import replace

import numpy as np
import pytest

from leafspring.fem.spring import load_spring
from leafspring.gap import _kernels as K
from leafspring.gap.features import cyclic_features, impact_features
from leafspring.gap.surrogate import Surrogate, kelvin_deflection


def naive_hysteretic_force(x, v, p, z, x_start):
    """Obviously right Iwan update: elastic backbone + Jenkins elements clipped to mu(v) g A_i F_el+."""
    out, xo = [], x_start
    for xn, vn in zip(x, v):
        fel = p[0] * xn + p[1] * xn ** 2 + p[2] * xn ** 3
        mu = p[6] + (p[5] - p[6]) * np.exp(-abs(vn) / p[7]) if p[7] > 0 else p[5]
        lim = mu * p[4] * max(fel, 0.0) * K.SHARES
        z = np.clip(z + p[3] / K.N_ELEM * (xn - xo), -lim, lim)
        out.append(fel + z.sum())
        xo = xn
    return np.array(out), z


@pytest.mark.parametrize("v_s", [0.0, 0.05])
def test_kernel_equals_naive_twin(v_s):
    s = replace(Surrogate.from_spring(load_spring()), k2=2e7, k3=-1e8, mu_kinetic=0.2, v_stribeck=v_s)
    p = s.vector()
    t = np.linspace(0, 2, 900)
    x = 0.02 + 0.01 * np.sin(2 * np.pi * 1.3 * t) + 0.003 * np.sin(2 * np.pi * 7 * t)
    v = np.gradient(x, t)
    z0 = np.zeros(K.N_ELEM)
    out = np.empty_like(x)
    zk = z0.copy()
    K.hysteretic_force(x, v, p, K.SHARES, zk, out, 0.0)
    ref, zr = naive_hysteretic_force(x, v, p, z0.copy(), 0.0)
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(zk, zr, rtol=1e-12, atol=1e-9)


def test_frictionless_is_the_backbone():
    s = replace(Surrogate.from_spring(load_spring()), friction_gain=0.0, mass=0.0, k2=1e6)
    x = np.linspace(0, 0.03, 50)
    f = s.force(x, np.linspace(0, 1, 50))
    np.testing.assert_allclose(f, s.k1 * x + 1e6 * x ** 2, rtol=1e-12)


def test_static_protocol_reaches_its_targets():
    spring = load_spring()
    r = Surrogate.from_spring(spring).static_test(spring.preload)
    P = spring.preload
    assert r.force.max() == pytest.approx(1.5 * P, rel=0.01)
    i = int(np.argmax(r.force))
    assert r.force[i:].min() == pytest.approx(0.3 * P, rel=0.02)
    assert r.force[-1] == pytest.approx(P, rel=0.01)
    assert list(dict.fromkeys(r.branch)) == ["load", "unload", "reload"]


def test_impact_frequency_of_a_linear_oscillator():
    """mu = 0: clamp mass on the backbone; f_n = sqrt(k/m) / 2 pi (sol), series spring: k k_b/(k + k_b)."""
    s = replace(Surrogate.from_spring(load_spring()), friction_gain=0.0, mass=25.0)
    for kb in (0.0, 2e7):
        r = replace(s, series_stiffness=kb).impact_test(3e4, duration=0.5)
        k = s.k1 if kb == 0 else s.k1 * kb / (s.k1 + kb)
        fn = impact_features(r.time, r.acceleration, r.hammer_force)["natural_frequency_Hz"]
        assert fn == pytest.approx(np.sqrt(k / 25.0) / (2 * np.pi), rel=0.01)


def test_impact_viscous_decay():
    """Linear oscillator with damper c: damping ratio c / (2 sqrt(k m)) (sol)."""
    s = replace(Surrogate.from_spring(load_spring()), friction_gain=0.0, mass=25.0)
    c = 0.02 * 2 * np.sqrt(s.k1 * 25.0)
    r = replace(s, damping=c).impact_test(3e4, duration=0.5)
    assert impact_features(r.time, r.acceleration, r.hammer_force)["damping_ratio"] == pytest.approx(0.02, rel=0.05)


def test_kelvin_deflection_ramp():
    """k x + c x' = F with F = r t, x(0) = 0: x = r/k (t - tau (1 - exp(-t/tau))) (sol)."""
    k, c, r = 1e7, 2e4, 1e5
    tau = c / k
    t = np.linspace(0, 0.02, 300)
    x = kelvin_deflection(r * t, t, k, c)
    np.testing.assert_allclose(x, r / k * (t - tau * (1 - np.exp(-t / tau))), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(kelvin_deflection(r * t, t, k, 0.0), r * t / k)


def test_cyclic_features_of_spring_and_damper():
    """x = A sin wt, F = k x + c x': S = sqrt(k^2 + (c w)^2), E = pi c w A^2, phase = atan(c w / k)."""
    k, c, A, f = 3e6, 2e4, 0.01, 5.0
    w = 2 * np.pi * f
    t = np.linspace(0, 6 / f, 6 * 200 + 1)
    x = A * np.sin(w * t)
    F = k * x + c * A * w * np.cos(w * t)
    ft = cyclic_features(t, x, F, f)
    assert ft["S"] == pytest.approx(np.hypot(k, c * w), rel=1e-3)
    assert ft["E"] == pytest.approx(np.pi * c * w * A ** 2, rel=1e-3)
    assert ft["phase"] == pytest.approx(np.arctan(c * w / k), rel=1e-3)
    assert ft["width_mid"] == pytest.approx(2 * c * w * A, rel=1e-3)
    assert abs(ft["x_drift"]) < 1e-9
