"""Rig protocols on the real FE (coarse meshes): cyclic loop physics, quasi-static limit, sweeps with the FE,
and the CLI's outputs and errors."""
import json

import numpy as np
import pytest

from leafspring.cli import main
from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.rig import cyclic_test, impact_test, quasi_static_loop
from leafspring.fem.spring import load_spring
from leafspring.fem.surfaces.sweep import run_sweep
from sweep_kill import kill_sweep_after, run_sweep_script

COARSE = SolverSettings(element_size=0.04)
SPEC = load_spring()
FREQS = [2.0, 8.0, 15.0]


@pytest.fixture(scope="module")
def cyclic_runs():
    """mu = 0 and mu = 0.3 at A = 10 mm over the frequency range (coarse mesh)."""
    return {(mu, f): cyclic_test(SPEC.with_friction(mu), 0.010, f, max_cycles=4, settings=COARSE)
            for mu in (0.0, 0.3) for f in FREQS}


@pytest.mark.parametrize("f", FREQS)
def test_frictionless_spring_hardly_damps(cyclic_runs, f):
    # issue 4: mu = 0 gives D < 0.02 at every frequency (only contact damping and inertia remain)
    s = cyclic_runs[(0.0, f)].summary
    assert abs(s["damping_D"]) < 0.02, s
    assert s["energy_balance_error"] < 0.01


@pytest.mark.parametrize("f", FREQS)
def test_friction_damping_within_coulomb_bound(cyclic_runs, f):
    # a rigid-plastic Coulomb element gives the largest D: E = 4 F_f x0 <= 4 F0 x0, so D <= 4
    s = cyclic_runs[(0.3, f)].summary
    assert 0.05 < s["damping_D"] <= 4.0, s
    assert s["energy_balance_error"] < 0.01
    # the dissipated energy is friction: the last loop's area is below the friction loss of the run
    assert s["loop_energy_J"] < s["friction_dissipation_J"]


def test_two_hertz_is_quasi_static(cyclic_runs):
    # issue 4: at 2 Hz, S and E within 3 % of the static load/unload loop of the same amplitude
    _, _, m = quasi_static_loop(SPEC, 0.010, settings=COARSE, steps_per_cycle=60)
    s = cyclic_runs[(0.3, 2.0)].summary
    assert s["stiffness_N_per_m"] == pytest.approx(m.stiffness, rel=0.03)
    assert s["loop_energy_J"] == pytest.approx(m.loop_energy, rel=0.03)


def test_cyclic_summary_agrees_with_its_own_record(cyclic_runs):
    # recompute the last loop's metrics from the raw record, independently of fem.metrics.loops
    r = cyclic_runs[(0.3, 8.0)]
    s = r.summary
    last = r.time >= r.cycle_start[-1] - 1e-12
    x, F = r.displacement[last], r.force[last]
    x0 = 0.5 * (x.max() - x.min())
    # the rig's force channel filter (fem.metrics.loops docstring: -3 dB at FORCE_CUTOFF, a 2-pole Butterworth run
    # forwards and backwards), here with scipy on three copies of the periodic cycle, keeping the middle one
    from scipy.signal import butter, sosfiltfilt

    from leafspring.fem.metrics.loops import FORCE_CUTOFF

    fs = 1.0 / np.median(np.diff(r.time[last]))
    sos = butter(2, FORCE_CUTOFF / (np.sqrt(2.0) - 1.0) ** 0.25, fs=fs, output="sos")
    F_raw = F
    F = sosfiltfilt(sos, np.tile(F, 3))[F.size:2 * F.size]
    F0 = 0.5 * (F.max() - F.min())
    assert s["force_cutoff_Hz"] == FORCE_CUTOFF
    assert s["stiffness_unfiltered_N_per_m"] == pytest.approx(0.5 * np.ptp(F_raw) / x0, rel=1e-9)
    xc, Fc = np.append(x, x[0]), np.append(F, F[0])  # closed from the last sample back to the first
    E = abs(np.sum(0.5 * (Fc[1:] + Fc[:-1]) * np.diff(xc)))  # trapezoid around the last cycle
    assert s["amplitude_m"] == pytest.approx(0.010, rel=0.01)  # measured x0 follows the command
    assert x0 == pytest.approx(s["amplitude_m"], rel=0.01)
    assert F0 == pytest.approx(s["force_amplitude_N"], rel=0.01)
    assert s["stiffness_N_per_m"] == pytest.approx(F0 / x0, rel=0.02)
    assert s["loop_energy_J"] == pytest.approx(E, rel=0.03)
    w = 2 * np.pi * 8.0
    assert s["equivalent_viscous_N_s_per_m"] == pytest.approx(E / (np.pi * w * x0**2), rel=0.04)
    # the steady flag is true to its definition: the last two cycles' S and D within 1 %
    per = r.cycles
    assert len(per) == s["cycles"] >= 3  # at least the minimum number of cycles is run
    if s["steady"]:
        assert abs(per[-1]["stiffness_N_per_m"] / per[-2]["stiffness_N_per_m"] - 1) < 0.01
        assert abs(per[-1]["damping_D"] / per[-2]["damping_D"] - 1) < 0.01
    for key in ("loss_factor", "equivalent_viscous_N_s_per_m", "damping_ratio", "energy_balance_error"):
        assert np.isfinite(s[key]), key


def test_amplitude_beyond_preload_deflection_is_refused():
    with pytest.raises(ValueError, match="lift off"):
        cyclic_test(SPEC, 0.05, 5.0, settings=COARSE)


def _rayleigh_frequency(spec, P, settings, delta):
    """Independent estimate of the clamp-on-spring frequency at preload P: Rayleigh's quotient
    sqrt(k / m_eff) with k the quasi-static stiffness of a small step ``delta`` from the preload and
    m_eff the model's masses weighted by that step's deflection shape (clamp mass included)."""
    from leafspring.fem.assembly.assemble import assemble
    from leafspring.fem.rig.quasistatic import QuasiStatic, preload_to as _preload

    asm = assemble(spec, settings)
    qs = QuasiStatic(asm)
    d, _, _ = _preload(qs, P)
    q1, F1 = qs.state.q.copy(), qs.force()
    F2 = qs.move_to(d + delta)
    phi = (qs.state.q - q1) / delta
    k = (F2 - F1) / delta  # full spring
    m_half = float(np.sum(asm.model.mass * phi**2)) + asm.model.group_mass
    return np.sqrt(k / (2.0 * m_half)) / (2.0 * np.pi)


@pytest.mark.parametrize("P", [29419.95, 49033.0])
def test_impact_frequency_matches_an_independent_rayleigh_estimate(P):
    r = impact_test(SPEC, P, settings=COARSE)
    fn = r.summary["natural_frequency_Hz"]
    # a hammer blow is small: the leaves stick, so the stiffness is that of a small *unloading* step
    f_stick = _rayleigh_frequency(SPEC, P, COARSE, -2e-4)
    f_slide = _rayleigh_frequency(SPEC, P, COARSE, +2e-4)
    # measured: fn is 0.9 % (29.4 kN) and 1.4 % (49 kN) below the Rayleigh estimate (an upper bound
    # of the fundamental); tolerance about 3x that
    assert f_stick * (1 - 0.04) < fn <= f_stick * 1.002, (fn, f_stick)
    assert fn > 1.25 * f_slide, (fn, f_slide)  # far above the sliding spring: the leaves did stick
    assert r.summary["energy_balance_error"] < 0.01
    assert r.hammer_force.max() == pytest.approx(5000.0, rel=0.01)


FE_POINT = "leafspring.fem.rig:cyclic_point"
KW = {"element_size": 0.04, "max_cycles": 3}
AMPS, FQ = [0.005, 0.010], [12.0, 15.0]

_KILLED = """
import sys
from leafspring.fem import sweep
sweep.run_sweep(None, {amps!r}, {freqs!r}, sys.argv[1], point_fn={fn!r}, point_kwargs={kw!r}, workers=1)
"""


def test_fe_sweep_killed_and_rerun_equals_uninterrupted(tmp_path):
    """Every run is a process of its own that loads the solver kernel from numba's on-disk cache: the code
    numba JIT-compiles in the process that compiles a kernel and the object code it caches for every later
    process can differ in fused multiply-adds (the beam kernel's ``contract`` fast-math flag), hence in the
    last digits. A one-point warm-up run compiles first; the runs compared all load."""
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    script = _KILLED.format(amps=AMPS, freqs=FQ, fn=FE_POINT, kw=KW)
    run_sweep_script(_KILLED.format(amps=AMPS[:1], freqs=FQ[:1], fn=FE_POINT, kw=KW), tmp_path / "warm-up")
    before = kill_sweep_after(script, killed, 1)
    assert 1 <= len(before) < 4
    run_sweep_script(script, killed)  # the rerun resumes
    resumed = json.loads((killed / "surfaces.json").read_text())
    assert resumed["run"]["computed"] == 4 - len(before)
    run_sweep_script(script, clean)
    assert (killed / "surfaces.csv").read_bytes() == (clean / "surfaces.csv").read_bytes()


def test_fe_sweep_dask_equals_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    local, dask_out = tmp_path / "local", tmp_path / "dask"
    # as above: the local run, too, in a process that loads the kernel from the cache a warm-up run wrote
    run_sweep_script(_KILLED.format(amps=AMPS[:1], freqs=FQ[:1], fn=FE_POINT, kw=KW), tmp_path / "warm-up")
    run_sweep_script(_KILLED.format(amps=AMPS[:1], freqs=FQ, fn=FE_POINT, kw=KW), local)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        run_sweep(None, AMPS[:1], FQ, dask_out, point_fn=FE_POINT, point_kwargs=KW, scheduler=cl.scheduler_address)
    assert (dask_out / "surfaces.csv").read_bytes() == (local / "surfaces.csv").read_bytes()


def test_cli_static_and_cyclic_outputs(tmp_path):
    out = tmp_path / "static"
    assert main(["static", "--element-size", "0.04", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    for key in ("secant_stiffness_N_per_m", "tangent_stiffness_load_N_per_m", "tangent_stiffness_unload_N_per_m",
                "deflection_at_preload_m", "hysteresis_width_N", "energy_balance_error"):
        assert key in s
    assert (out / "static.png").stat().st_size > 10_000
    header = (out / "static.csv").read_text().splitlines()[0]
    assert header == "displacement_m,force_N,branch"
    out = tmp_path / "cyclic"
    assert main(["cyclic", "--element-size", "0.04", "--amplitude", "0.005", "--frequency", "15", "--cycles", "3",
                 "--export-vtk", "--out", str(out)]) == 0
    assert (out / "cyclic.csv").read_text().splitlines()[0] == "time_s,displacement_m,force_N"
    assert (out / "loop.png").exists() and (out / "cyclic.xdmf").exists() and (out / "cyclic.h5").exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["stiffness_N_per_m"] > 0 and "steady" in s


def test_cli_bad_spring_names_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(load_spring().to_toml().replace("width = 0.12", "width = -0.12"))
    assert main(["static", "--spring", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "geometry.width" in err
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_identify_decay_on_a_known_decay():
    # sol: a(t) = e^{-xi w t} sin(w_d t) at 48 Hz, xi = 0.02, plus a strong undamped 800 Hz leaf mode
    from leafspring.fem.rig import identify_decay

    fn, xi = 48.0, 0.02
    t = np.arange(0, 0.25, 2e-5)
    w = 2 * np.pi * fn
    a = np.exp(-xi * w * t) * np.sin(w * np.sqrt(1 - xi**2) * t) + 3.0 * np.sin(2 * np.pi * 800 * t)
    f_id, xi_id = identify_decay(t, a)
    assert f_id == pytest.approx(fn, rel=0.01)
    assert xi_id == pytest.approx(xi, rel=0.05)


def test_vtk_export_does_not_change_the_results(tmp_path):
    # the run with frames (cyclic --export-vtk) is bit for bit the run without
    frames = []
    a = cyclic_test(SPEC, 0.005, 15.0, max_cycles=3, settings=COARSE)
    b = cyclic_test(SPEC, 0.005, 15.0, max_cycles=3, settings=COARSE, frames=lambda t, q: frames.append(t))
    assert frames and a.summary == b.summary and np.array_equal(a.force, b.force)
    for d, extra in (("plain", []), ("vtk", ["--export-vtk"])):
        assert main(["cyclic", "--element-size", "0.04", "--amplitude", "0.005", "--frequency", "15", "--cycles",
                     "3", "--out", str(tmp_path / d)] + extra) == 0
    assert (tmp_path / "plain" / "summary.json").read_text() == (tmp_path / "vtk" / "summary.json").read_text()
    assert (tmp_path / "plain" / "cyclic.csv").read_bytes() == (tmp_path / "vtk" / "cyclic.csv").read_bytes()


def test_impact_on_a_record_too_short_reports_no_frequency():
    # 50 ms hold ~2.5 periods of the ~49 Hz mode: the identification says NaN instead of its 10 Hz search edge
    r = impact_test(SPEC, 29419.95, settings=COARSE, duration=0.05)
    assert np.isnan(r.summary["natural_frequency_Hz"]) and np.isnan(r.summary["damping_ratio"])


def test_identify_cli_recovers_the_fe_damping_of_a_synthetic_record(tmp_path):
    # an FE impact record with a known structural damping: ratio 0.02 over the band 60-250 Hz, so the
    # spring-on-clamp mode at f_n has the closed-form xi = fem.rig.damping.ratio_at(f_n) (the liners stay stuck:
    # friction adds ~0.0006); `impact --identify` reads the record and writes a spring file with the
    # identified damping
    spring = tmp_path / "damped.toml"
    spring.write_text(SPEC.with_damping(0.02, 60.0).to_toml())
    out = tmp_path / "fe"
    assert main(["impact", "--spring", str(spring), "--element-size", "0.04", "--preload", "63743.2",
                 "--out", str(out)]) == 0
    fn = json.loads((out / "summary.json").read_text())["tests"][0]["natural_frequency_Hz"]
    written = tmp_path / "identified.toml"
    assert main(["impact", "--identify", str(out / "impact_63743N.csv"), "--write-spring", str(written),
                 "--out", str(tmp_path / "id")]) == 0
    ident = json.loads((tmp_path / "id" / "identify.json").read_text())
    s = load_spring(written)
    assert s.damping_frequency == pytest.approx(fn, rel=1e-4) and s.damping_frequency == ident["natural_frequency_Hz"]
    from leafspring.fem.rig.damping import ratio_at

    assert s.damping_ratio == pytest.approx(float(ratio_at(SPEC.with_damping(0.02, 60.0), fn)), rel=0.05)  # the brief: 10 %
    assert s.leaves == SPEC.leaves and s.preload == SPEC.preload  # the rest of the spring is kept


def test_identify_cli_refuses_write_spring_without_record_and_bad_records(tmp_path, capsys):
    assert main(["impact", "--write-spring", str(tmp_path / "x.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "--identify" in capsys.readouterr().err
    bad = tmp_path / "rec.csv"
    bad.write_text("time_s,acceleration_m_per_s2\n0.0,1.0\n0.001,oops\n")
    assert main(["impact", "--identify", str(bad), "--out", str(tmp_path / "o")]) == 2  # bad input data: exit 2
    err = capsys.readouterr().err
    assert "rec.csv" in err and "row 3" in err and not (tmp_path / "x.toml").exists()


def test_static_test_does_not_see_the_structural_damping():
    # the quasi-static path (dynamic relaxation) is undamped by construction: identical results
    from leafspring.fem.rig import static_test

    a = static_test(SPEC.with_damping(0.0), COARSE, steps=10)
    b = static_test(SPEC.with_damping(0.05, 50.0), COARSE, steps=10)
    assert np.array_equal(a.force, b.force) and a.summary == b.summary


def test_structural_damping_leaves_the_quasi_static_loop_alone(monkeypatch):
    # the damping acts on the velocity relative to the rig's imposed motion (the preload's deflection shape
    # times the clamp velocity): at 2 Hz even a 5 % ratio at 50 Hz moves the loop energy by < 0.3 % (0.07 %
    # measured); referenced to the ground instead, the same damping would add ~7 % (viscous work on the
    # imposed motion), which is what the reference field is for
    from leafspring.fem.rig import damping

    def E(spec):
        return cyclic_test(spec, 0.010, 2.0, max_cycles=3, min_cycles=3, settings=COARSE).summary["loop_energy_J"]

    e_off = E(SPEC.with_damping(0.0))
    strong = SPEC.with_damping(0.05, 50.0)
    assert E(strong) == pytest.approx(e_off, rel=0.003)
    monkeypatch.setattr(damping, "rig_reference", lambda q, group, driven: np.zeros_like(q))
    assert E(strong) > 1.03 * e_off
