"""vehicle/: track PSD and realisation, bond graph == Newton-Euler, linear-model checks, tracker, ride, CLI.

Kinds (design card): analytic pairs (sine FRF, static deflection, Sperling of one sine),
naive twins of the kernels (rail sum, window estimator, RK4), convergence in dt.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from leafspring.vehicle import track as T
from leafspring.vehicle.bondgraph import BondGraph, CausalityError
from leafspring.vehicle.comfort import sperling_weighting, sperling_wz, sperling_wz_rms
from leafspring.vehicle.examples import example_surfaces, write_surfaces_csv
from leafspring.vehicle.model import GRAVITY, WagonModel, WagonParams, build_bond_graph
from leafspring.vehicle.ride import RideConfig, simulate
from leafspring.vehicle.tracker import SurfaceTable, TrackerSettings, stft_estimates


# ------------------------------------------------------------------------------------------
# naive twins
# ------------------------------------------------------------------------------------------

def naive_rail(tr, x):
    """sum_k a_k cos(2 pi Omega_k x + phi_k) and d/dx, straight from eq. 5."""
    arg = 2 * np.pi * np.outer(x, tr.frequencies) + tr.phases
    return np.cos(arg) @ tr.amplitudes, -np.sin(arg) @ (tr.amplitudes * 2 * np.pi * tr.frequencies)


def naive_window(y, nwin, fs, fmin, fmax):
    """Hann-windowed FFT of the mean-removed window; peak +-2 bins -> (A, f)."""
    from scipy.signal.windows import hann

    w = hann(nwin, sym=False)
    X = np.fft.rfft((y - y.mean()) * w)
    P = np.abs(X) ** 2
    df = fs / nwin
    k = np.arange(P.size)
    sel = (k >= max(1, np.ceil(fmin / df - 1e-9))) & (k <= min(nwin // 2 - 1, np.floor(fmax / df + 1e-9)))
    kmin, kmax = k[sel][0], k[sel][-1]
    kp = kmin + np.argmax(P[sel])
    lo, hi = max(kmin, kp - 2), min(kmax, kp + 2)
    e = P[lo:hi + 1].sum()
    return np.sqrt(4 * e / (nwin * np.sum(w**2))), (np.arange(lo, hi + 1) @ P[lo:hi + 1] / e) * df


def naive_rk4(A, B, x0, u_half, dt):
    x = x0.copy()
    out = [x.copy()]
    f = lambda x, u: A @ x + B @ u  # noqa: E731
    for n in range((u_half.shape[0] - 1) // 2):
        k1 = f(x, u_half[2 * n])
        k2 = f(x + dt / 2 * k1, u_half[2 * n + 1])
        k3 = f(x + dt / 2 * k2, u_half[2 * n + 1])
        k4 = f(x + dt * k3, u_half[2 * n + 2])
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x.copy())
    return np.array(out)


# ------------------------------------------------------------------------------------------
# track
# ------------------------------------------------------------------------------------------

def test_psd_uses_frybas_assignment():
    om = 0.05
    av = T.CLASS_AV[4]
    expect = av * 0.131**2 * (om**2 + 0.0233**2) / (om**4 * (om**2 + 0.131**2))
    assert T.psd(om, av) == pytest.approx(expect, rel=1e-14)
    assert (T.OMEGA1, T.OMEGA2) == (0.0233, 0.131)
    # low-frequency asymptote A_v Omega1^2 / Omega^4
    assert T.psd(1e-4, av) == pytest.approx(av * 0.0233**2 / 1e-16, rel=1e-3)


@pytest.mark.parametrize("convention", ["paper", "one-sided"])
def test_realisation_variance_equals_integral_of_G(convention):
    """Mean over seeds of the sample variance of r(x) = the integral of G (x2 for the paper's eq. 6)."""
    av = T.CLASS_AV[2]
    x = np.arange(0.0, 3000.0, 0.25)
    var = []
    for seed in range(6):
        tr = T.random_track(2, 3000.0, seed, convention=convention)
        r, _, _ = tr.evaluate_grid(0.0, 0.25, x.size)
        var.append(np.var(r))
    assert np.mean(var) == pytest.approx(T.variance_integral(av, convention=convention), rel=0.02)
    # the line set itself sums to the integral to < 0.5 %
    assert tr.variance == pytest.approx(T.variance_integral(av, convention=convention), rel=0.005)


def test_realisation_welch_psd_follows_G():
    """Welch PSD (one-sided, per cycles/m) of realisations = 2 G (paper convention), within 10 % across the band."""
    from scipy.signal import welch

    dx, L = 0.2, 6000.0
    n = int(L / dx)
    psds = []
    for seed in range(6):
        tr = T.random_track(3, L, seed)
        r, _, _ = tr.evaluate_grid(0.0, dx, n)
        f, p = welch(r, fs=1 / dx, window="hann", nperseg=8192)
        psds.append(p)
    p = np.mean(psds, axis=0)
    edges = np.geomspace(0.01, 0.6, 13)       # inside the band 1/304.8 .. 1/1.524 cycles/m
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f >= lo) & (f < hi)
        ratio = p[sel].mean() / (2 * T.psd(f[sel], T.CLASS_AV[3])).mean()
        assert ratio == pytest.approx(1.0, abs=0.10), (lo, hi, ratio)


def test_rail_kernel_matches_naive_sum_and_interpolation():
    tr = T.random_track(1, 300.0, 7, n_lines=300)
    x0, dx, n = 3.3, 0.013, 3000
    r, d1, d2 = tr.evaluate_grid(x0, dx, n)
    x = x0 + dx * np.arange(n)
    rn, d1n = naive_rail(tr, x)
    assert np.max(np.abs(r - rn)) < 1e-12 * np.max(np.abs(rn)) * 1e3
    assert np.max(np.abs(d1 - d1n)) < 1e-9 * np.max(np.abs(d1n))
    assert np.allclose(d2[1:-1], np.gradient(d1, dx)[1:-1], rtol=0, atol=1e-3 * np.max(np.abs(d2)))
    xq = np.random.default_rng(0).uniform(0, 290, 500)
    from scipy.interpolate import CubicHermiteSpline

    g = tr.samples()
    xg = g["x0"] + T.GRID_SPACING * np.arange(g["r"].size)
    assert np.allclose(tr.slope(xq), CubicHermiteSpline(xg, g["d1"], g["d2"])(xq), rtol=1e-12, atol=1e-15)
    assert np.allclose(tr.profile(xq), CubicHermiteSpline(xg, g["r"], g["d1"])(xq), rtol=1e-12, atol=1e-15)
    rq, sq = naive_rail(tr, xq)
    assert np.max(np.abs(tr.profile(xq) - rq)) < 1e-5 * np.max(np.abs(rq))
    assert np.max(np.abs(tr.slope(xq) - sq)) < 1e-5 * np.max(np.abs(sq))


def test_bump_shape():
    b = T.BumpTrack()
    x = np.linspace(0, 40, 40001)
    r = b.profile(x)
    assert r.max() == pytest.approx(0.020, rel=1e-9)
    assert x[np.argmax(r)] == pytest.approx(20.5, abs=1e-3)
    assert np.all(r[(x < 20) | (x > 21)] == 0)
    assert np.allclose(np.gradient(r, x), b.slope(x), atol=2e-4)   # r'' jumps at the bump ends


# ------------------------------------------------------------------------------------------
# bond graph
# ------------------------------------------------------------------------------------------

def test_bondgraph_mass_spring_damper_and_causality():
    g = BondGraph()
    g.add("I", "m", 2.0)
    g.add("C", "k", 50.0)
    g.add("R", "c", 3.0)
    g.add("Sf", "v0", input="v0")
    g.add("0", "base")
    g.add("1", "rel")
    g.add("1", "mass")
    # base motion v0 drives a mass through spring + damper
    g.bond("mass", "m")
    g.bond("mass", "base")
    g.bond("base", "v0")
    g.bond("base", "rel")
    g.bond("rel", "k")
    g.bond("rel", "c")
    se = g.state_equations()
    assert se.states == ("p:m", "q:k")
    # hand: q = z - z0, p = m zdot: pdot = -k q - c (p/m - v0); qdot = p/m - v0
    assert np.allclose(se.A, [[-3.0 / 2, -50.0], [0.5, 0.0]])
    assert np.allclose(se.B, [[3.0], [-1.0]])
    # two inertias on one 1-junction: one is in derivative causality
    h = BondGraph()
    h.add("I", "a", 1.0)
    h.add("I", "b", 2.0)
    h.add("Se", "F", input="F")
    h.add("1", "v")
    for e in ("a", "b"):
        h.bond("v", e)
    h.bond("F", "v")
    with pytest.raises(CausalityError, match="derivative causality"):
        h.state_equations()


def newton_euler(p: WagonParams, k1, c1):
    """Hand-derived M, C, K and rail input matrices of the 6-DOF model (independent of the bond graph).

    q = [z_w, th_w, z_b1, th_b1, z_b2, th_b2]; a point at s moves z + s th.
    M qdd + C qd + K q = K_r r + C_r rd - M_g g.
    """
    lw, lb = p.body_half_pivot_distance, p.bogie_half_length
    M = np.diag([p.body_mass, p.body_inertia, p.bogie_mass, p.bogie_inertia, p.bogie_mass, p.bogie_inertia])
    K = np.zeros((6, 6))
    C = np.zeros((6, 6))
    Kr = np.zeros((6, 4))
    Cr = np.zeros((6, 4))

    def add(g, k, c):
        K[:] += k * np.outer(g, g)
        C[:] += c * np.outer(g, g)

    add(np.array([1, lw, -1, 0, 0, 0.0]), p.pivot_stiffness, p.pivot_damping)       # front link
    add(np.array([1, -lw, 0, 0, -1, 0.0]), p.pivot_stiffness, p.pivot_damping)      # rear link
    add(np.array([0, 1, 0, -1, 0, 0.0]), p.torsional_stiffness, p.torsional_damping)
    add(np.array([0, 1, 0, 0, 0, -1.0]), p.torsional_stiffness, p.torsional_damping)
    arms = [(2, lb), (2, -lb), (4, lb), (4, -lb)]
    G = []
    for j, (ib, s) in enumerate(arms):
        g = np.zeros(6)
        g[ib], g[ib + 1] = 1.0, s
        add(g, 2 * k1[j], 2 * c1[j])
        Kr[:, j] = 2 * k1[j] * g
        Cr[:, j] = 2 * c1[j] * g
        G.append(g)
    Mg = np.array([p.body_mass, 0, p.bogie_mass, 0, p.bogie_mass, 0])
    return M, C, K, Kr, Cr, Mg, np.array(G)


def test_bond_graph_equations_equal_newton_euler():
    """x_bg = T xi + R r links the 14 bond-graph states to xi = [q, qdot] (12) and the rail r:
    A_bg T = T A_ne, A_bg R = T B_r, B_bg = T B_rd + R must hold to round-off."""
    p = WagonParams()
    rng = np.random.default_rng(3)
    k1 = 2.3e6 * rng.uniform(0.7, 1.3, 4)
    c1 = 1.5e4 * rng.uniform(0.5, 1.5, 4)
    m = WagonModel(p)
    A = m.A(k1, c1)
    Bbg = m.B_of(c1)
    # generated directly (not through the affine split) agrees too
    direct = build_bond_graph(p, k1, c1).state_equations()
    assert np.allclose(direct.A, A, rtol=1e-13, atol=1e-9)
    assert np.allclose(direct.B[:, 1:], Bbg, rtol=1e-13, atol=1e-9)
    M, C, K, Kr, Cr, Mg, G = newton_euler(p, k1, c1)
    Mi = np.linalg.inv(M)
    Ane = np.block([[np.zeros((6, 6)), np.eye(6)], [-Mi @ K, -Mi @ C]])
    Br = np.vstack([np.zeros((6, 4)), Mi @ Kr])
    Brd = np.vstack([np.zeros((6, 4)), Mi @ Cr])
    lw = p.body_half_pivot_distance
    Tm = np.zeros((14, 12))
    Tm[:6, 6:] = M                                        # momenta
    Tm[6, :6] = [1, lw, -1, 0, 0, 0]
    Tm[7, :6] = [1, -lw, 0, 0, -1, 0]
    Tm[8, :6] = [0, 1, 0, -1, 0, 0]
    Tm[9, :6] = [0, 1, 0, 0, 0, -1]
    Tm[10:, :6] = G
    R = np.zeros((14, 4))
    R[10:, :] = -np.eye(4)                                # axle spring extension = z_point - r
    scale = np.abs(A @ Tm).max()
    assert np.abs(A @ Tm - Tm @ Ane).max() < 1e-12 * scale
    assert np.abs(A @ R - Tm @ Br).max() < 1e-12 * np.abs(Tm @ Br).max()
    assert np.abs(Bbg - (Tm @ Brd + R)).max() < 1e-12 * np.abs(Bbg).max()
    # gravity column: pdot = -m g
    assert np.allclose(m.B_gravity[:6], -Mg)


def test_modes_equal_eigenvalues_of_hand_matrices():
    p = WagonParams()
    m = WagonModel(p)
    M, C, K, *_ = newton_euler(p, [p.k1] * 4, [p.c1] * 4)
    Mi = np.linalg.inv(M)
    Ane = np.block([[np.zeros((6, 6)), np.eye(6)], [-Mi @ K, -Mi @ C]])
    lam_ne = np.sort_complex(np.linalg.eigvals(Ane))
    lam_bg = np.linalg.eigvals(m.A())
    lam_bg = np.sort_complex(lam_bg[np.argsort(np.abs(lam_bg))][2:])
    assert np.allclose(lam_bg, lam_ne, rtol=1e-9, atol=1e-9)
    # undamped natural frequencies: generalized eigenproblem K phi = w^2 M phi
    from scipy.linalg import eigh

    w2 = eigh(K, M, eigvals_only=True)
    undamped = WagonModel(WagonParams(torsional_damping=0, pivot_damping=0, c1=0))
    f_bg, zeta = undamped.modes()
    assert np.allclose(f_bg, np.sqrt(w2) / (2 * np.pi), rtol=1e-9)
    assert np.allclose(zeta, 0, atol=1e-9)


def test_static_deflection_is_mg_over_k():
    p = WagonParams()
    m = WagonModel(p)
    x = m.static_equilibrium()
    assert np.abs(m.A() @ x + m.B_gravity * GRAVITY).max() < 1e-9
    axle = (p.body_mass / 2 + p.bogie_mass) * GRAVITY / (2 * 2 * p.k1)     # per bogie: 2 axles x 2 springs
    link = p.body_mass / 2 * GRAVITY / p.pivot_stiffness
    assert np.allclose(x[10:], -axle, rtol=1e-10, atol=0)
    assert np.allclose(x[6:8], -link, rtol=1e-10, atol=0)
    assert np.allclose(x[8:10], 0, atol=1e-14)
    assert np.all(x[:6] == 0)                                   # at rest
    # body centre sinks by the springs' plus the link's m g / k
    z_bogie = x[10]
    assert z_bogie + x[6] == pytest.approx(-(axle + link), rel=1e-10)


# ------------------------------------------------------------------------------------------
# integration: FRF, convergence, RK4 twin
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("wavelength", [3.7, 0.45])          # 2.7 Hz (body bounce) and 22 Hz (bogies) at 10 m/s
def test_sine_steady_state_equals_frf(wavelength):
    V, a = 10.0, 1e-3
    tr = T.SineTrack(amplitude=a, wavelength=wavelength, length=250.0)
    res = simulate(tr, RideConfig(speed=V), duration=20.0)
    f = V / wavelength
    names, H = WagonModel().frf(f, V)
    sel = res.t > 14.0
    w = 2 * np.pi * f
    basis = np.column_stack([np.cos(w * res.t[sel]), -np.sin(w * res.t[sel])])
    for name in ("body_centre", "body_pivot1", "bogie2", "deflection_axle3"):
        coef, *_ = np.linalg.lstsq(basis, res.outputs[name][sel], rcond=None)
        sim = coef[0] + 1j * coef[1]
        ref = a * H[names.index(name)]
        assert abs(sim - ref) < 0.01 * abs(ref), (name, sim, ref)


def test_rk4_kernel_matches_naive_twin_and_converges():
    tr = T.random_track(1, 200.0, 4)
    V = 40.0
    cfg = RideConfig(speed=V)
    ref = simulate(tr, RideConfig(speed=V, dt=2.5e-4), duration=2.0)
    errs = []
    for dt in (4e-3, 2e-3, 1e-3):
        r = simulate(tr, RideConfig(speed=V, dt=dt), duration=2.0)
        stride = int(round(dt / 2.5e-4))
        errs.append(np.max(np.abs(r.outputs["bogie1"] - ref.outputs["bogie1"][::stride])))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(order > 3.0), (errs, order)
    assert errs[-1] < 1e-4 * np.max(np.abs(ref.outputs["bogie1"]))
    # naive twin of the kernel on the same input
    m = WagonModel()
    r = simulate(tr, cfg, duration=0.5)
    th = 0.5 * cfg.dt * np.arange(2 * (r.t.size - 1) + 1)
    u = tr.slope(V * th[:, None] + cfg.params.axle_delays) * V
    xn = naive_rk4(m.A(), m.B_of(), np.zeros(14), u, cfg.dt)
    assert np.allclose(r.x, xn, rtol=1e-10, atol=1e-15)


def test_bump_response_decays():
    res = simulate(T.BumpTrack(), RideConfig(speed=10.0))
    a = res.outputs["body_centre"]
    b = res.outputs["bogie1"]
    peak = np.max(np.abs(a))
    assert 0.5 < peak < 5.0 and np.max(np.abs(b)) > peak
    late = res.t > res.t[-1] - 2.0
    assert np.max(np.abs(a[late])) < 0.01 * peak
    assert np.max(np.abs(res.outputs["deflection_axle4"][late])) < 0.01 * np.max(np.abs(res.outputs["deflection_axle4"]))


# ------------------------------------------------------------------------------------------
# tracker and the nonlinear mode
# ------------------------------------------------------------------------------------------

def test_window_estimator_on_sines():
    from leafspring.vehicle._kernels import window_amplitude_frequency

    s = TrackerSettings()
    dt = 1e-3
    dec, hop, nwin, kmin, kmax, df = s.discrete(dt)
    fs = 1 / (dec * dt)
    wc, ws = s.window_tables(dt)
    t = np.arange(400) / fs
    for f0, A0 in ((3.0, 2e-3), (7.25, 5e-3), (4.1, 1e-3)):     # on-bin, and off-bin
        y = 0.01 + A0 * np.cos(2 * np.pi * f0 * t + 0.3)
        amp, fr = window_amplitude_frequency(y[:, None].copy(), 0, 399, nwin, wc, ws, kmin, kmax, df, 2,
                                             np.empty(kmax + 1))
        na, nf = naive_window(y[400 - nwin:], nwin, fs, s.f_min, s.f_max)
        assert amp == pytest.approx(na, rel=1e-12) and fr == pytest.approx(nf, rel=1e-12)
        assert amp == pytest.approx(A0, rel=0.01)
        assert fr == pytest.approx(f0, abs=0.5 * df)
        if f0 == 3.0:
            assert amp == pytest.approx(A0, rel=1e-9) and fr == pytest.approx(f0, rel=1e-9)


@pytest.fixture
def linear_surface(tmp_path):
    """k1, c1 linear in A and f: bilinear interpolation reproduces them exactly."""
    path = tmp_path / "lin" / "surfaces.csv"
    write_surfaces_csv(path, [0.2e-3, 2e-3, 8e-3, 30e-3], [0.5, 2.0, 6.0, 20.0],
                       lambda A, f: 2.0e6 + 4e7 * (8e-3 - A) + 1e4 * f,
                       lambda A, f: 1.0e4 + 1e3 * f - 2e5 * A)
    return path


def test_online_tracker_equals_shorttimefft_and_is_its_own_fixed_point(linear_surface):
    from leafspring.fem.surfaces import load

    surf = load(linear_surface)
    tab = SurfaceTable.from_surfaces(surf)
    cfg = RideConfig(speed=25.0, mode="nonlinear")
    res = simulate(T.random_track(2, 200.0, 1), cfg, surf)
    amp, fr = stft_estimates(res.tracker_samples, cfg.tracker, cfg.dt, alignment="trailing")
    good = np.isfinite(res.update_amp)
    assert good.sum() > 20
    assert np.array_equal(good, np.isfinite(amp))
    assert np.allclose(res.update_amp[good], amp[good], rtol=1e-9)
    assert np.allclose(res.update_freq[good], fr[good], rtol=1e-9)
    # k1, c1 in force = the Surfaces API at the estimates (clamped where outside the grid)
    k_api = surf.k1(amp[good], fr[good], extrapolate=True)
    c_api = surf.c1(amp[good], fr[good], extrapolate=True)
    upd_step = np.round(res.update_t / cfg.dt).astype(int)
    assert np.allclose(res.k1[upd_step][good], k_api, rtol=1e-12)
    assert np.allclose(res.c1[upd_step][good], c_api, rtol=1e-12)
    assert np.allclose(tab.lookup(amp[good], fr[good])[0], k_api, rtol=1e-12)
    assert res.k1.std() > 0


def test_nonlinear_on_constant_surface_reproduces_linear_exactly(tmp_path):
    path = tmp_path / "const" / "surfaces.csv"
    write_surfaces_csv(path, [1e-3, 5e-3, 20e-3], [1.0, 5.0, 20.0], lambda A, f: 2.1e6 + 0 * A, lambda A, f: 1.7e4 + 0 * A)
    from leafspring.fem.surfaces import load

    surf = load(path)
    tr = T.random_track(1, 200.0, 2)
    lin = simulate(tr, RideConfig(speed=30.0, mode="linear"), surf)
    non = simulate(tr, RideConfig(speed=30.0, mode="nonlinear"), surf)
    fp = simulate(tr, RideConfig(speed=30.0, mode="nonlinear", fixed_point=True), surf)
    for r in (non, fp):
        assert np.array_equal(r.x, lin.x)
        for k in lin.outputs:
            assert np.array_equal(r.outputs[k], lin.outputs[k])
    assert lin.summary["k1_linear_N_per_m"] == 2.1e6
    assert fp.summary["fixed_point_iterations"] == 1


def test_fixed_point_iteration_settles(tmp_path):
    example_surfaces(tmp_path / "surfaces.csv")
    from leafspring.fem.surfaces import load

    res = simulate(T.random_track(3, 150.0, 0), RideConfig(speed=20.0, mode="nonlinear", fixed_point=True),
                   load(tmp_path))
    assert res.summary["fixed_point_rms_change"] < 1e-2


# ------------------------------------------------------------------------------------------
# Sperling
# ------------------------------------------------------------------------------------------

def test_sperling_single_sine_by_hand():
    dt, f0, a = 1e-3, 2.0, 0.5                   # m/s^2 amplitude, integer number of cycles
    t = np.arange(0, 10.0, dt)
    acc = a * np.sin(2 * np.pi * f0 * t)
    B = 0.588 * np.sqrt((1.911 * 4 + (0.25 * 4) ** 2) / ((1 - 0.277 * 4) ** 2 + (1.563 * 2 - 0.0368 * 8) ** 2))
    hand = (100 * a * B) ** 0.3                  # Wz = (a^3 B^3)^(1/10), a in cm/s^2
    assert sperling_weighting(2.0) == pytest.approx(B, rel=1e-14)
    assert sperling_wz(acc, dt) == pytest.approx(hand, rel=1e-9)
    assert sperling_wz_rms(acc, dt) == pytest.approx(hand, rel=1e-9)
    # the smooth B agrees with the piecewise F(f) of Wz = 0.896 (a^3 F / f)^0.1: B = (0.896^10 F / f)^(1/3)
    for f, F, tol in ((1.0, 0.325, 0.03), (2.0, 1.3, 0.03), (3.0, 2.925, 0.03), (5.0, 8.125, 0.03),
                      (8.0, 400 / 64, 0.03), (15.0, 400 / 225, 0.15), (20.0, 1.0, 0.20)):
        assert sperling_weighting(f) == pytest.approx((0.896**10 * F / f) ** (1 / 3), rel=tol)


# ------------------------------------------------------------------------------------------
# CLI
# ------------------------------------------------------------------------------------------

def test_cli_track_ride_study(tmp_path):
    from leafspring.cli import main

    assert main(["track", "--track-class", "2", "--length", "300", "--seed", "3", "--out", str(tmp_path / "t")]) == 0
    head = (tmp_path / "t" / "track.csv").read_text().splitlines()[0]
    assert head == "x_m,irregularity_m"
    assert (tmp_path / "t" / "track.png").is_file() and (tmp_path / "t" / "track_classes.png").is_file()

    assert main(["ride", "--bump", "--speed", "10", "--length", "60", "--out", str(tmp_path / "b")]) == 0
    s = json.loads((tmp_path / "b" / "summary.json").read_text())
    for k in ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz"):
        assert s[k] > 0
    assert s["mode"] == "linear" and s["k1_linear_N_per_m"] == 2.3e6
    for f in ("ride.csv", "k1c1.csv", "track.csv", "ride_body.png", "ride_bogies.png", "ride_input.png"):
        assert (tmp_path / "b" / f).is_file()

    example_surfaces(tmp_path / "s" / "surfaces.csv")
    assert main(["ride", "--surfaces", str(tmp_path / "s"), "--speed", "20", "--track-class", "1", "--length", "150",
                 "--out", str(tmp_path / "n")]) == 0
    s = json.loads((tmp_path / "n" / "summary.json").read_text())
    assert s["mode"] == "nonlinear" and "linear_companion" in s
    assert main(["ride", "--surfaces", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x")]) == 2

    assert main(["ride-study", "--surfaces", str(tmp_path / "s"), "--classes", "1", "6", "--speeds", "10", "30",
                 "--length", "120", "--workers", "1", "--out", str(tmp_path / "st")]) == 0
    rows = (tmp_path / "st" / "study.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2 * 2
    assert (tmp_path / "st" / "study_rms.png").is_file()


def test_grid_coverage_fraction_and_advice():
    from leafspring.vehicle.tracker import grid_coverage

    A = [5e-4, 1e-3, 2e-2]
    f = [2.0, 15.0]
    rng = np.random.default_rng(1)
    amp = rng.uniform(1e-3, 1e-2, 1000)
    freq = rng.uniform(3.0, 10.0, 1000)
    inside = grid_coverage(A, f, amp, freq)
    assert inside["outside_fraction"] == 0.0 and inside["advice"] is None
    amp[:100] = 1e-4           # 10 % below the grid
    freq[100:130] = 1.0        # 3 % below it in frequency
    amp[500] = np.nan          # an update without an estimate does not count
    cov = grid_coverage(A, f, amp, freq)
    assert cov["outside_fraction"] == pytest.approx(130 / 999)
    assert cov["amplitude_range_m"][0] == pytest.approx(1e-4)
    assert "amplitudes down to 0.0001 m" in cov["advice"] and "frequencies down to 1 Hz" in cov["advice"]
    assert "13 %" in cov["advice"]
    freq[100:130] = 5.0
    amp[:40] = 1e-4           # 4 %: below the warning threshold
    amp[40:100] = 5e-3
    assert grid_coverage(A, f, amp, freq)["advice"] is None
