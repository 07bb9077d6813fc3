"""vehicle.element: the Iwan spring element against closed forms (Jenkins loop, Masing's rules, slider work),
its NNLS identification, its file, and the element ride against the linear ride (an independent kernel)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from leafspring.vehicle.element import ElementFileError, SpringElement, fit_element, read_element


def triangle(points, per_segment=400):
    """A piecewise-linear deflection history through ``points`` (each segment sampled uniformly, ends included)."""
    segs = [np.linspace(a, b, per_segment + 1)[1:] for a, b in zip(points[:-1], points[1:])]
    return np.concatenate([[points[0]], *segs])


# Round-off only: the return map is exact, so every sample of the force is a closed form evaluated in floats;
# forces are ~1e4 N, so 1e-9 relative of the force scale is ~1e3 ulps of margin.
RTOL = 1e-9


def test_jenkins_loop_is_the_closed_form_parallelogram():
    """One slider (k, f) alone: the steady loop of amplitude A is the parallelogram F0 = f, E = 4 f (A - f/k)."""
    k, d = 3.0e6, 1.2e-3
    f = k * d
    A = 5e-3
    el = SpringElement(0.0, [k], [d])
    q = triangle([0.0, A, -A, A, -A])
    F, w = el.force_history(q)
    # closed form on the last descending branch (from +A) and the last ascending one (from -A)
    n = 400
    down = slice(3 * n, 4 * n + 1)
    np.testing.assert_allclose(F[down], np.maximum(f - k * (A - q[down]), -f), rtol=0, atol=RTOL * f)
    up = slice(2 * n, 3 * n + 1)
    np.testing.assert_allclose(F[up], np.minimum(-f + k * (q[up] + A), f), rtol=0, atol=RTOL * f)
    # the element's own cyclic test (sinusoid, loops.loop_metrics): F0 and E of the parallelogram; E's trapezoid
    # rule misses at most one sample interval at each of the 4 corners: 4 f * 2 pi A / 2000 / (4 f (A - d)) < 0.5 %
    m = el.loop_metrics(A, 2.0)
    assert m.force_amplitude == pytest.approx(f, rel=RTOL)
    assert m.loop_energy == pytest.approx(4 * f * (A - f / k), rel=5e-3)
    # slider work over one steady cycle (exact): 4 f (A - d)
    assert w[4 * n] - w[2 * n] == pytest.approx(4 * f * (A - d), rel=RTOL)


@pytest.fixture
def iwan():
    rng = np.random.default_rng(21)
    return SpringElement(2.3e6, rng.uniform(0.2e6, 1.5e6, 7), np.geomspace(5e-5, 8e-3, 7))


def test_virgin_loading_follows_the_backbone(iwan):
    q = triangle([0.0, 0.012])
    F, _ = iwan.force_history(q)
    scale = float(iwan.backbone(0.012))
    np.testing.assert_allclose(F, iwan.backbone(q), rtol=0, atol=RTOL * scale)
    # the backbone's closed form itself: tangent k_inf + sum of the sliders still stuck
    assert iwan.backbone(1e-6) == pytest.approx(iwan.stuck_stiffness * 1e-6, rel=1e-12)


def test_masing_branches_are_twice_the_backbone_at_half_the_stroke(iwan):
    """Unloading from (A, F_b(A)): F = F_b(A) - 2 F_b((A - q) / 2); reloading from (-A, -F_b(A)) likewise."""
    A = 9e-3
    q = triangle([0.0, A, -A, A])
    F, _ = iwan.force_history(q)
    n = 400
    scale = float(iwan.backbone(A))
    down, up = slice(n, 2 * n + 1), slice(2 * n, 3 * n + 1)
    np.testing.assert_allclose(F[down], iwan.backbone(A) - 2 * iwan.backbone((A - q[down]) / 2), atol=RTOL * scale)
    np.testing.assert_allclose(F[up], -iwan.backbone(A) + 2 * iwan.backbone((q[up] + A) / 2), atol=RTOL * scale)
    # the closed-form loop energy of a symmetric loop equals the slider work of one steady cycle
    q2 = triangle([0.0, A, -A, A, -A, A])
    _, w = iwan.force_history(q2)
    assert w[5 * n] - w[3 * n] == pytest.approx(float(iwan.loop_energy(A)), rel=RTOL)


def test_minor_loops_close_and_return_to_the_major_loop(iwan):
    """Masing's memory rules: a minor loop inside a major one closes at its start point, and the major branch
    then continues as if the minor loop had not happened; past the largest excursion the backbone resumes."""
    A, q1, q2 = 9e-3, -1e-3, 4e-3
    n = 400
    plain = triangle([0.0, A, q1, -A])                # major loop: down from A to -A
    with_minor = triangle([0.0, A, q1, q2, q1, -A])   # the same with a minor loop q1 -> q2 -> q1 on the way down
    Fp, _ = iwan.force_history(plain)
    Fm, wm = iwan.force_history(with_minor)
    scale = float(iwan.backbone(A))
    # the minor loop's branches are Masing branches from its reversal points (q1, F1) and (q2, F2)
    F1 = Fm[2 * n]
    up = slice(2 * n, 3 * n + 1)
    np.testing.assert_allclose(Fm[up], F1 + 2 * iwan.backbone((with_minor[up] - q1) / 2), atol=RTOL * scale)
    F2 = Fm[3 * n]
    down = slice(3 * n, 4 * n + 1)
    np.testing.assert_allclose(Fm[down], F2 - 2 * iwan.backbone((q2 - with_minor[down]) / 2), atol=RTOL * scale)
    # it closes at (q1, F1) ...
    assert Fm[4 * n] == pytest.approx(F1, abs=RTOL * scale)
    # ... and from there on follows the major branch sample for sample, as if the minor loop had not happened
    np.testing.assert_allclose(Fm[4 * n:], Fp[2 * n:], atol=RTOL * scale)
    np.testing.assert_allclose(Fp[n:], iwan.backbone(A) - 2 * iwan.backbone((A - plain[n:]) / 2), atol=RTOL * scale)
    # the minor loop dissipated the closed-form energy of the symmetric loop of half its stroke
    assert wm[4 * n] - wm[2 * n] == pytest.approx(float(iwan.loop_energy((q2 - q1) / 2)), rel=RTOL)
    # past the largest excursion (reload beyond +A after a full cycle) the virgin backbone resumes
    q3 = triangle([0.0, A, -A, 1.5 * A])
    F3, _ = iwan.force_history(q3)
    beyond = q3 > A * (1 + 1e-9)
    beyond[: 2 * n] = False
    np.testing.assert_allclose(F3[beyond], iwan.backbone(q3[beyond]), atol=RTOL * scale)


def test_energy_balance_work_in_equals_stored_plus_slider_work(iwan):
    """Along any history: integral F dq (trapezoid; exact where F is linear between samples) = stored energy +
    slider work. A random walk (reversals every few of its 2e-5 m steps, sliders down to 5e-5 m), each step
    sampled 100 times: the trapezoid misses only the slip onsets inside sample intervals, each O(k dq^2); on
    the raw walk that sums to 1.5 % of the total, at 100 samples a step to ~1e4 times less, hence 1e-5."""
    rng = np.random.default_rng(3)
    walk = np.concatenate([[0.0], np.cumsum(rng.normal(0, 2e-5, 20000))])
    q = np.interp(np.arange(100 * 20000 + 1) / 100, np.arange(walk.size), walk)
    s = np.zeros(iwan.stiffness.size)
    F, w = iwan.force_history(q, sliders=s)
    work_in = np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(q)) + 0.5 * F[0] * q[0]   # from q = 0 at rest
    stored = 0.5 * iwan.elastic_stiffness * q[-1] ** 2 + np.sum(0.5 * iwan.stiffness * (q[-1] - s) ** 2)
    assert work_in == pytest.approx(stored + w[-1], rel=1e-5)


def test_fit_recovers_a_known_element_from_its_closed_form_loops():
    """F0(A), E(A) of a known Iwan element (closed forms) -> NNLS -> the same F0 and E (the slip grid holds the
    element's own d_j)."""
    true = SpringElement(2.3e6, [1.0e6, 1.5e6, 2.0e6], [1e-4, 1e-3, 5e-3], 150.0)
    A = np.geomspace(5e-5, 0.02, 12)
    grid = np.union1d(np.geomspace(1e-5, 0.02, 25), true.slip)
    fit = fit_element(A, true.backbone(A), true.loop_energy(A, 2.0), 2.0, slip=grid)
    np.testing.assert_allclose(fit.backbone(A), true.backbone(A), rtol=1e-6)
    np.testing.assert_allclose(fit.loop_energy(A, 2.0), true.loop_energy(A, 2.0), rtol=1e-5)


def test_element_file_round_trip_and_errors(tmp_path):
    el = SpringElement(2.3e6, [1e6, 2e6], [1e-4, 2e-3], 10.0, info={"spring_digest": "abc", "frequency_Hz": 2.0})
    p = tmp_path / "element.toml"
    el.write(p)
    back = read_element(p)
    assert back.elastic_stiffness == el.elastic_stiffness and back.damping == el.damping
    np.testing.assert_array_equal(back.stiffness, el.stiffness)     # repr round-trips floats exactly
    np.testing.assert_array_equal(back.slip, el.slip)
    assert back.info["spring_digest"] == "abc"
    text = p.read_text()
    for bad, what in ((text.replace("version = 1", "version = 7"), "version"),
                      (text.replace("slip_displacement_m = [", "slip_displacement_m = [1.0, "), "slip_displacement_m"),
                      (text.replace("damping_N_s_per_m = 10.0", "damping_N_s_per_m = -1.0"), "damping"),
                      ("version = 1\n", "elastic_stiffness_N_per_m")):
        p.write_text(bad)
        with pytest.raises(ElementFileError, match=what):
            read_element(p)
    with pytest.raises(ElementFileError, match="not found"):
        read_element(tmp_path / "missing.toml")


def test_element_ride_without_slip_is_the_linear_ride():
    """Sliders that never slip (d huge) and k_inf + sum k_j = k1, c_s = c1: the element ride integrates the
    linear ride's system through another kernel (force columns instead of an assembled A). Both are RK4 of the
    same linear ODE, so they agree to round-off: 1e-9 relative on body RMS and Wz is ~1e6 ulps."""
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.ride import RideConfig, simulate
    from leafspring.vehicle.track import random_track

    tr = random_track(4, 400.0, 1)
    k1, c1 = 2.3e6, 1.5e4
    el = SpringElement(0.5e6, [0.8e6, 1.0e6], [10.0, 20.0], c1)
    lin = simulate(tr, RideConfig(speed=20.0, k1=k1, c1=c1))
    ele = simulate_element(tr, ElementRideConfig(speed=20.0, initial="virgin"), el)   # preloaded: at the slip limit
    for key in ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz"):
        assert ele.summary[key] == pytest.approx(lin.summary[key], rel=1e-9)
    np.testing.assert_allclose(ele.outputs["deflection_axle1"], lin.outputs["deflection_axle1"], rtol=0,
                               atol=1e-9 * np.abs(lin.outputs["deflection_axle1"]).max())
    assert ele.summary["mode"] == "element" and ele.summary["slider_work_J"] == [0.0] * 4


def test_element_ride_dissipates_in_its_sliders():
    """With slip, the sliders' work is positive and the force RMS is that of a spring softer than stuck."""
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.track import random_track

    tr = random_track(4, 400.0, 1)
    el = SpringElement(2.0e6, [1.5e6, 1.5e6, 1.5e6], [5e-5, 2e-4, 1e-3], 0.0)
    r = simulate_element(tr, ElementRideConfig(speed=20.0), el)
    assert min(r.summary["slider_work_J"]) > 0
    assert math.isfinite(r.summary["sperling_wz"])


def test_shipped_reference_element_belongs_to_the_reference_spring():
    """leafspring/data/reference-element.toml was identified on the shipped reference spring (its digest), and
    its stuck stiffness is the FE's stuck stiffness after a reversal (6.5 kN/mm, accuracy_loops.md: 6.49-6.63
    at 0.5-2.5 mm) within 2 %."""
    from pathlib import Path

    import leafspring
    from leafspring.fem.spring import load_spring

    el = read_element(Path(leafspring.__file__).parent / "data" / "reference-element.toml")
    assert el.info["spring_digest"] == load_spring().content_hash()
    assert el.stuck_stiffness == pytest.approx(6.5e6, rel=0.02)


def test_preloaded_state_is_a_point_of_the_virgin_loading_curve(iwan):
    """The preload state (:meth:`SpringElement.preloaded`) behaves as the virgin element loaded to any q* past
    its largest slip displacement, the force taken about F_b(q*): the same forces along any history after it."""
    rng = np.random.default_rng(5)
    q = np.concatenate([[0.0], np.cumsum(rng.normal(0, 2e-4, 3000))])
    F_pre, _ = iwan.force_history(q, preloaded=True)
    q_star = 2.0 * iwan.slip.max()
    ramp = triangle([0.0, q_star])
    F_virgin, _ = iwan.force_history(np.concatenate([ramp, q_star + q]))
    np.testing.assert_allclose(F_pre, F_virgin[ramp.size:] - iwan.backbone(q_star), rtol=0,
                               atol=RTOL * float(iwan.backbone(0.012)))
    # and in the ride's sense (loaded towards negative q) the mirror image
    s, off = iwan.preloaded(-1.0)
    F_neg, _ = iwan.force_history(-q, sliders=s, offset=off)
    np.testing.assert_allclose(F_neg, -F_pre, rtol=0, atol=RTOL * float(iwan.backbone(0.012)))


def test_cli_element_from_a_sweep_then_ride(tmp_path, capsys):
    """`leafspring element --surfaces DIR` fits the sweep's lowest-frequency loops (no FE run) and writes
    element.toml, which `leafspring ride --element` rides on (mode "element" in summary.json)."""
    import json

    from leafspring.cli import main
    from leafspring.vehicle.examples import example_surfaces

    example_surfaces(tmp_path / "sweep" / "surfaces.csv")
    assert main(["element", "--surfaces", str(tmp_path / "sweep"), "--out", str(tmp_path / "el")]) == 0
    el = read_element(tmp_path / "el" / "element.toml")
    assert el.info["frequency_Hz"] == 0.5 and (tmp_path / "el" / "element_fit.csv").exists()
    assert main(["ride", "--element", str(tmp_path / "el" / "element.toml"), "--length", "300", "--speed", "20",
                 "--out", str(tmp_path / "ride")]) == 0
    s = json.loads((tmp_path / "ride" / "summary.json").read_text())
    assert s["mode"] == "element" and s["config"]["element"].endswith("element.toml")
    header = (tmp_path / "ride" / "ride.csv").read_text().splitlines()[0]
    assert "spring_force_axle1_N" in header


def test_cli_element_bad_input_is_one_line_exit_2(tmp_path, capsys):
    from leafspring.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text("version = 1\nelastic_stiffness_N_per_m = 'x'\n")
    for argv, what in ((["ride", "--element", str(bad)], "elastic_stiffness_N_per_m"),
                       (["ride", "--element", str(tmp_path / "none.toml")], "not found"),
                       (["ride", "--element", str(bad), "--surfaces", str(tmp_path)], "drop --surfaces"),
                       (["ride", "--element", str(bad), "--k1", "0"], "drop --k1"),  # a zero is still given
                       (["element", "--amplitudes", "-1", "0.01"], "--amplitudes")):
        out = tmp_path / "out"
        assert main(argv + ["--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
        assert not out.exists()


def test_element_ride_converges_in_the_step():
    """The slip kinks cost RK4 its order, not its convergence: halving dt moves body RMS, Wz and the spring-force
    RMS of a rough fast ride by < 1e-3 (measured ~5e-5 on 60 s at 40 m/s, benchmarks/results/element_rides.md)."""
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.track import random_track
    from pathlib import Path

    import leafspring

    el = read_element(Path(leafspring.__file__).parent / "data" / "reference-element.toml")
    tr = random_track(3, 420.0, 2)
    a, b = (simulate_element(tr, ElementRideConfig(speed=40.0, dt=dt), el, duration=10.0).summary
            for dt in (1e-3, 5e-4))
    assert a["slider_work_J"][0] > 0          # the sliders did slip
    for key in ("body_accel_rms_m_per_s2", "sperling_wz", "spring_force_rms_mean_N"):
        assert a[key] == pytest.approx(b[key], rel=1e-3)


def test_load_gain_is_recovered_from_a_large_loop():
    """The load gain fitted to one large loop's shape (fit_load_gain) is the gain that made the loop, when the
    S and E rows come from the same element (an inverse problem with a known answer; grid step 0.25, refined by
    a parabola: 0.1 is well inside one step)."""
    from leafspring.vehicle.element import _fit_with_load_gain, fit_load_gain

    P = 63743.2
    A = np.geomspace(5e-5, 0.02, 12)
    true = SpringElement(2.3e6, [0.8e6, 2.4e6, 1.0e6], [3.6e-4, 5e-4, 6.7e-4], 20.0, 1.5, P)
    metrics = [true.loop_metrics(a, 2.0) for a in A]
    F0 = np.array([m.force_amplitude for m in metrics])
    E = np.array([m.loop_energy for m in metrics])
    x, F = true.cyclic_loop(0.02, 2.0)
    g = fit_load_gain(A, F0, E, 2.0, P, x, F)
    assert g == pytest.approx(1.5, abs=0.1)
    el = _fit_with_load_gain(A, F0, E, 2.0, g, P)
    for a, f0, e in zip(A, F0, E):     # and the element fitted with it meets the S and E goals on those loops
        m = el.loop_metrics(a, 2.0)
        assert m.force_amplitude == pytest.approx(f0, rel=0.02) and m.loop_energy == pytest.approx(e, rel=0.1)


def test_fe_history_supports_channel_is_the_force_without_the_springs_inertia():
    """fe_history's supports record (the force into the frame) follows the actuator force but for the spring's
    inertia: the same sign and size (the sign or offset of F_supports wrong would fail the first two by orders of
    magnitude), differing by the momentum mass times the clamp acceleration, which at 15 Hz, 2 mm is a few %
    of the force range (test_force_channels checks the channel itself against the momentum law)."""
    from leafspring.fem.assembly.assemble import SolverSettings
    from leafspring.fem.spring import load_spring
    from leafspring.vehicle.fe.history import fe_history

    w = 2 * np.pi * 15.0
    rec = fe_history(load_spring(), lambda t: 0.002 * (1 - np.cos(w * t)) / 2, 0.2,
                     settings=SolverSettings(element_size=0.04))
    F, Fs, x = rec["F"], rec["F_supports"], rec["x"]
    rng = np.ptp(F)
    assert rng > 1e3
    assert abs(Fs[0]) < 1e-2 * rng      # about the relaxed preload (the actuator's F[0] holds m a(0) of the drive)
    assert np.sqrt(np.mean((F - Fs) ** 2)) < 0.2 * rng               # the same force up to inertia
    d = F - Fs
    a = np.gradient(np.gradient(x, rec["t"]), rec["t"])
    m_fit = float(np.dot(d - d.mean(), a - a.mean()) / np.dot(a - a.mean(), a - a.mean()))
    # the momentum mass m_clamp + sum m phi_y of the full spring, 54.6 kg (force_channels.md); measured 53.1 kg on this
    # coarse mesh (the leaves' shape under friction and the ringing of the spring's modes are not exactly phi)
    assert m_fit == pytest.approx(54.6, rel=0.1)
