"""Loop metrics on synthetic loops with known answers (analytic pairs fun_* / sol_*)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from leafspring.fem.metrics.loops import (D_FLOOR, LoopMetrics, cycle_metrics, is_steady, loop_energy, loop_metrics,
                                  split_cycles, stuck_stiffness)

SUMMARY_KEYS = ["amplitude_m", "force_amplitude_N", "loop_energy_J", "stiffness_N_per_m", "damping_D",
                "loss_factor", "equivalent_viscous_N_s_per_m", "damping_ratio"]


def fun_viscous(t, x0, f, k, c, x_pre=0.0, F_pre=0.0):
    """Spring k in parallel with dashpot c, driven by x = x_pre + x0 sin(omega t)."""
    w = 2 * math.pi * f
    x = x_pre + x0 * np.sin(w * t)
    F = F_pre + k * (x - x_pre) + c * x0 * w * np.cos(w * t)
    return x, F


def sol_viscous(x0, f, k, c):
    w = 2 * math.pi * f
    F0 = x0 * math.hypot(k, c * w)
    sin_phi = c * w / math.hypot(k, c * w)
    return dict(F0=F0, E=math.pi * c * w * x0**2, S=F0 / x0, D=math.pi * sin_phi, c_eq=c)


def fun_coulomb(x, k, k_f, F_f):
    """Spring k in parallel with an elastic-perfectly-plastic friction element (stiffness k_f, slip force F_f).

    Return mapping on the given displacement path, starting unloaded at x[0].
    """
    F = np.empty_like(x)
    q = 0.0  # friction element force
    for i in range(x.size):
        if i:
            q += k_f * (x[i] - x[i - 1])
            q = min(max(q, -F_f), F_f)
        F[i] = k * x[i] + q
    return F


def sol_coulomb_energy(x0, k_f, F_f):
    """Parallelogram area: 4 F_f (x0 - F_f/k_f); 4 F_f x0 for a rigid-plastic (k_f -> inf) element."""
    return 4 * F_f * (x0 - F_f / k_f)


# ---------------------------------------------------------------------------------------------

def test_elliptic_viscous_loop_D_is_pi_sin_phi():
    x0, f, k, c = 0.01, 5.0, 2.5e6, 2.0e4
    n = 4000
    t = (np.arange(n) + 0.37) / (n * f)  # one period, samples off the peaks
    x, F = fun_viscous(t, x0, f, k, c, x_pre=0.022, F_pre=6.5e4)
    m = loop_metrics(x, F, f)
    sol = sol_viscous(x0, f, k, c)
    assert m.damping == pytest.approx(sol["D"], rel=1e-6)
    assert m.equivalent_viscous == pytest.approx(c, rel=1e-6)
    assert m.stiffness == pytest.approx(sol["S"], rel=1e-6)
    assert m.loop_energy == pytest.approx(sol["E"], rel=1e-6)  # inscribed polygon: error ~ (2 pi/n)^2 / 6
    assert m.loss_factor == pytest.approx(sol["D"] / math.pi, rel=1e-6)
    assert math.isnan(m.damping_ratio)


@pytest.mark.parametrize("phi_deg", [1.0, 30.0, 60.0, 89.0])
def test_D_over_range_of_phase(phi_deg):
    x0, f, k = 0.005, 3.0, 1.0e6
    c = k * math.tan(math.radians(phi_deg)) / (2 * math.pi * f)
    t = (np.arange(20000) + 0.5) / (20000 * f)
    m = loop_metrics(*fun_viscous(t, x0, f, k, c), f)
    assert m.damping == pytest.approx(math.pi * math.sin(math.radians(phi_deg)), rel=1e-6)
    assert m.equivalent_viscous == pytest.approx(c, rel=1e-6)


def test_damping_ratio_eq9():
    x0, f, k, c = 0.01, 5.0, 2.5e6, 2.0e4
    mass = 6500.0
    t = np.arange(4000) / (4000 * f)
    m = loop_metrics(*fun_viscous(t, x0, f, k, c), f, mass=mass)
    assert m.damping_ratio == pytest.approx(m.equivalent_viscous / (2 * math.sqrt(m.stiffness * mass)), rel=1e-14)
    assert m.damping_ratio == pytest.approx(c / (2 * math.sqrt(math.hypot(k, c * 2 * math.pi * f) * mass)),
                                            rel=1e-6)


def test_coulomb_parallelogram_vertices_exact():
    # Rigid-plastic Coulomb element (slip force F_f) in parallel with spring k: parallelogram loop.
    k, F_f, x0 = 2.5e6, 4.0e3, 0.01
    x = np.array([-x0, -x0, x0, x0])
    F = np.array([-k * x0 - F_f, -k * x0 + F_f, k * x0 + F_f, k * x0 - F_f])
    # traversal: lower-left, up the left edge (reversal), along the top going right, down the right edge:
    # that is clockwise in (x, F) -> E > 0
    m = loop_metrics(x, F, 2.0)
    assert m.loop_energy == pytest.approx(4 * F_f * x0, rel=1e-14)
    assert m.force_amplitude == pytest.approx(k * x0 + F_f, rel=1e-14)
    assert m.damping == pytest.approx(4 * F_f / (k * x0 + F_f), rel=1e-14)


@pytest.mark.parametrize("k_f", [1.0e12, 5.0e6])
def test_coulomb_parallelogram_from_return_mapping(k_f):
    k, F_f, x0, f = 2.5e6, 4.0e3, 0.01, 5.0
    n = 20000
    t = np.arange(2 * n + 1) / (n * f)  # two periods; the second one is the steady loop
    x = x0 * np.sin(2 * math.pi * f * t)
    F = fun_coulomb(x, k, k_f, F_f)
    (s,) = split_cycles(t, x, F, f, t_start=1 / f)
    m = loop_metrics(x[s], F[s], f)
    assert m.loop_energy == pytest.approx(sol_coulomb_energy(x0, k_f, F_f), rel=1e-4)
    if k_f > 1e11:
        assert m.loop_energy == pytest.approx(4 * F_f * x0, rel=1e-4)
    assert 0 < m.damping <= 4.0  # Coulomb bound


def test_uneven_sampling():
    x0, f, k, c = 0.01, 5.0, 2.5e6, 2.0e4
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0, 1 / f, 6000))
    m = loop_metrics(*fun_viscous(t, x0, f, k, c), f)
    sol = sol_viscous(x0, f, k, c)
    assert m.loop_energy == pytest.approx(sol["E"], rel=1e-5)
    assert m.damping == pytest.approx(sol["D"], rel=1e-4)
    assert m.equivalent_viscous == pytest.approx(c, rel=1e-4)


def test_reversed_loop_same_area_opposite_sign():
    x0, f, k, c = 0.01, 5.0, 2.5e6, 2.0e4
    t = np.arange(3000) / (3000 * f)
    x, F = fun_viscous(t, x0, f, k, c)
    fwd = loop_metrics(x, F, f)
    bwd = loop_metrics(x[::-1], F[::-1], f)
    assert fwd.loop_energy > 0  # dissipation, forward in time
    assert bwd.loop_energy == pytest.approx(-fwd.loop_energy, rel=1e-12)
    assert abs(bwd.loop_energy) == pytest.approx(abs(fwd.loop_energy), rel=1e-12)
    assert bwd.stiffness == pytest.approx(fwd.stiffness, rel=1e-14)
    assert bwd.damping == pytest.approx(-fwd.damping, rel=1e-12)


def test_loop_energy_naive_twin():
    rng = np.random.default_rng(2)
    x, F = rng.normal(size=50), rng.normal(size=50)
    naive = 0.0
    for i in range(50):
        j = (i + 1) % 50
        naive += 0.5 * (F[i] + F[j]) * (x[j] - x[i])
    assert loop_energy(x, F) == pytest.approx(naive, rel=1e-12, abs=1e-14)
    # shoelace: area = 0.5 * sum(x_i F_{i+1} - x_{i+1} F_i) with the sign of F dx -> -area(ccw)
    shoelace = 0.5 * np.sum(x * np.roll(F, -1) - np.roll(x, -1) * F)
    assert loop_energy(x, F) == pytest.approx(-shoelace, rel=1e-12, abs=1e-14)


def test_as_dict_keys_exactly_summary_names():
    t = np.arange(100) / 100.0
    d = loop_metrics(*fun_viscous(t, 0.01, 1.0, 1e6, 1e3), 1.0, mass=1000.0).as_dict()
    assert list(d) == SUMMARY_KEYS
    assert all(isinstance(v, float) for v in d.values())


def test_metrics_frozen():
    m = loop_metrics([0.0, 1.0, 0.0, -1.0], [0.0, 1.0, 0.5, -1.0], 1.0)
    assert isinstance(m, LoopMetrics)
    with pytest.raises(AttributeError):
        m.stiffness = 1.0


def test_split_cycles_and_cycle_metrics():
    x0, f, k, c = 0.01, 4.0, 2.5e6, 2.0e4
    dt = 1 / (f * 1000)
    t = np.arange(0, 3.6 / f, dt)  # 3.6 periods
    x, F = fun_viscous(t, x0, f, k, c)
    sl = split_cycles(t, x, F, f, t_start=0.5 / f)
    assert len(sl) == 3
    assert sl[0].start == 500 and sl[0].stop == 1501  # boundary samples shared -> loop closes exactly
    ms = cycle_metrics(t, x, F, f, t_start=0.5 / f)
    sol = sol_viscous(x0, f, k, c)
    for m in ms:
        assert m.damping == pytest.approx(sol["D"], rel=1e-5)
    assert is_steady(ms)


def test_split_cycles_uneven():
    f = 2.0
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2.2 / f, 8000))
    x, F = fun_viscous(t, 0.01, f, 1e6, 1e4)
    sl = split_cycles(t, x, F, f, t_start=0.0)
    assert len(sl) == 2
    assert t[sl[0]][0] >= 0 and t[sl[0]][-1] <= 1 / f and t[sl[1]][-1] <= 2 / f


def test_is_steady():
    def m(S, D):
        return LoopMetrics(0.01, S * 0.01, D * S * 1e-4, S, D, D / math.pi, 0.0, math.nan, 1.0)

    assert not is_steady([m(1e6, 1.0)])
    assert not is_steady([m(1e6, 1.0), m(1.02e6, 1.0)])
    assert not is_steady([m(1e6, 1.0), m(1e6, 1.02)])
    assert is_steady([m(1.2e6, 2.0), m(1e6, 1.0), m(1.005e6, 1.005)])
    # near-lossless loop: D changes are judged against D_FLOOR
    assert is_steady([m(1e6, 0.001), m(1e6, 0.001 + 0.5 * 0.01 * D_FLOOR)])
    assert is_steady([m(1e6, 1.0), m(1.02e6, 1.0)], tol=0.05)


def test_cycle_scatter_is_what_is_steady_compares():
    from leafspring.fem.metrics.loops import STEADY_TOL, cycle_scatter

    def m(S, D):
        return LoopMetrics(0.01, S * 0.01, D * S * 1e-4, S, D, D / math.pi, 0.0, math.nan, 1.0)

    assert math.isnan(cycle_scatter([m(1e6, 1.0)]))
    assert cycle_scatter([m(1e6, 1.0), m(1.04e6, 1.01)]) == pytest.approx(0.04 / 1.04)
    assert cycle_scatter([m(1e6, 1.0), m(1e6, 1.05)]) == pytest.approx(0.05 / 1.05)
    for pair in ([m(1e6, 1.0), m(1.009e6, 1.0)], [m(1e6, 1.0), m(1.011e6, 1.0)], [m(1e6, 0.001), m(1e6, 0.0012)]):
        assert is_steady(pair) == (cycle_scatter(pair) < STEADY_TOL)


@pytest.mark.parametrize("x, F, f, mass, msg", [
    ([0, 1], [0, 1], 1.0, None, "at least 3"),
    ([0, 1, 2], [0, 1], 1.0, None, "equal length"),
    ([0, 0, 0], [0, 1, 2], 1.0, None, "x0 is zero"),
    ([0, 1, 2], [1, 1, 1], 1.0, None, "F0 is zero"),
    ([0, 1, 2], [0, 1, 2], 0.0, None, "frequency"),
    ([0, 1, 2], [0, 1, 2], 1.0, -1.0, "mass"),
    ([0, np.nan, 2], [0, 1, 2], 1.0, None, "non-finite"),
])
def test_errors(x, F, f, mass, msg):
    with pytest.raises(ValueError, match=msg):
        loop_metrics(x, F, f, mass)


@pytest.mark.parametrize("phase_shift", [0, 137, 5001])
def test_stuck_stiffness_of_a_jenkins_loop(phase_shift):
    """Spring k || elastic-plastic friction (k_f, F_f): after the top reversal the element sticks over a stroke
    2 F_f / k_f, so the secant over a shorter window is k + k_f exactly; over a longer window w it is
    k + 2 F_f / w (stick over 2 F_f/k_f, then slip). Whatever the loop's starting phase."""
    k, k_f, F_f, x0, f = 2.5e6, 4.0e6, 4.0e3, 0.005, 2.0
    n = 20000
    t = np.arange(2 * n) / (n * f)
    x = x0 * np.sin(2 * math.pi * f * t)
    F = fun_coulomb(x, k, k_f, F_f)
    xs, Fs = np.roll(x[n:], phase_shift), np.roll(F[n:], phase_shift)
    assert 2 * F_f / k_f == pytest.approx(2e-3)
    assert stuck_stiffness(xs, Fs, 5e-4) == pytest.approx(k + k_f, rel=1e-6)
    assert stuck_stiffness(xs, Fs, 4e-3) == pytest.approx(k + 2 * F_f / 4e-3, rel=1e-4)
    with pytest.raises(ValueError, match="shorter than the window"):
        stuck_stiffness(xs, Fs, 0.011)
