"""Force channels of the rig (actuator, supports, compensated): the supports' reaction against the momentum law
and the quasi-static balance, the compensated channel's mass, the channel options of cyclic and sweep, and the
default (actuator) outputs left as they were."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from leafspring.cli import main
from leafspring.fem.assembly.assemble import SolverSettings
from leafspring.fem.rig.cyclic import FORCE_CHANNELS, clamp_side_mass, cyclic_test
from leafspring.fem.rig.damping import rig_reference
from leafspring.fem.rig.dynamic_run import preloaded_start
from leafspring.fem.solver.explicit import ExplicitSolver
from leafspring.fem.spring import load_spring
from leafspring.fem.surfaces.sweep import run_sweep

COARSE = SolverSettings(element_size=0.04)
DATA = Path(__file__).resolve().parents[1] / "leafspring" / "data"
SPRINGS = {"rollers (half model)": None, "pin and shackle (whole spring)": DATA / "wagon-spring-nip-shackle.toml"}
FE_POINT = "leafspring.fem.rig:cyclic_point"


def _momentum(model, v):
    """Vertical momentum of the model [N s]: every vertical DOF's mass times its velocity, plus the clamp's rigid mass
    (which moves with the clamp DOFs)."""
    return float(np.sum(model.mass[1::3] * v[1::3]) + model.group_mass * v[model.group[0]])


@pytest.mark.parametrize("spring", list(SPRINGS))
def test_actuator_plus_supports_is_the_rate_of_momentum(spring):
    """Newton's second law for the whole spring: with no external and no damping forces (undamped solver; the
    beam's and the contact's internal forces cancel in pairs), actuator force + supports' reaction = dP/dt of the
    vertical momentum, step by step (central difference: P(n+1/2) - P(n-1/2) = dt (f_act(n) + R(n)))."""
    _, _, asm, qs, d_pre, _, st = preloaded_start(load_spring(SPRINGS[spring]), None, COARSE)
    model = asm.model
    solver = ExplicitSolver(model, contact_omega2=asm.contact_omega2)  # no damping terms
    w = 2.0 * math.pi * 40.0  # a fast drive: large inertia forces, leaves slipping
    drive = lambda t: qs.clamp_uy(d_pre + 0.002 * np.sin(w * t))  # noqa: E731
    p_old = _momentum(model, st.v)
    residual, total = [], []
    for _ in range(300):
        rec, _ = solver.run(st, 1, mode=0, drive=drive, sample_every=1)
        p_new = _momentum(model, st.v)
        total.append(rec.group_force[0] + rec.support_force[0])
        residual.append((p_new - p_old) / solver.dt - total[-1])
        p_old = p_new
    # measured 2e-15 of the largest force (round-off of sums of internal forces ~1e5 N); the inertia term itself is
    # of the order of the forces, so a missing or mis-signed reaction would fail by orders of magnitude
    assert np.max(np.abs(residual)) < 1e-10 * np.max(np.abs(total))
    assert np.max(np.abs(total)) > 1e3  # the check is not vacuous: the momentum does change


@pytest.mark.parametrize("spring", list(SPRINGS))
def test_supports_carry_the_actuator_force_in_a_relaxed_state(spring):
    """Static balance: in the relaxed preload state the supports' vertical reactions sum to the actuator force (no
    gravity in the model), within the relaxation's stated residual (each free DOF's out-of-balance force below
    qs.tol, so the sum over the free vertical DOFs is at most n_free x tol)."""
    _, P, asm, qs, _, F_pre, st = preloaded_start(load_spring(SPRINGS[spring]), None, COARSE)
    model = asm.model
    fixed_y = model.fixed[model.fixed % 3 == 1]
    F_sup = -qs.factor * float(np.sum(qs.solver.last_net_force[fixed_y]))
    n_free_y = model.n_dof // 3 - len(fixed_y) - len(model.group)
    assert abs(qs.force() - F_sup) <= qs.factor * n_free_y * qs.tol
    assert abs(qs.force() - F_sup) < 1e-3 * P  # measured 7e-5 (reference spring)


@pytest.fixture(scope="module")
def fast_cycles():
    """The reference spring at 5 mm, 15 Hz (coarse), chosen channel supports: every channel recorded."""
    return cyclic_test(load_spring(), 0.005, 15.0, max_cycles=3, settings=COARSE, force_channel="supports")


def test_supports_and_actuator_balance_over_a_period(fast_cycles):
    """Over a whole steady period the momentum returns to its value, so the mean of actuator - supports is ~0
    (up to the structural damping's mean force and the loop not being exactly periodic): bounded by 0.5 % of F0,
    while within the period the two differ by the inertia (several % of F0 at 15 Hz)."""
    r = fast_cycles
    last = r.time >= r.cycle_start[-1] - 1e-12
    d = r.channel_forces["actuator"][last] - r.channel_forces["supports"][last]
    F0 = r.summary["channels"]["actuator"]["force_amplitude_N"]
    assert abs(np.mean(d)) < 5e-3 * F0
    assert 0.5 * np.ptp(d) > 0.02 * F0


def test_actuator_minus_supports_is_the_momentum_mass_times_clamp_acceleration(fast_cycles):
    """The spring moving in its preload deflection shape phi has momentum (m_clamp + sum_y m phi_y) xdot, so
    actuator - supports ~ that mass times the clamp acceleration: a least-squares fit of the difference against
    the recorded acceleration gives it within 5 % (the leaves' shape under friction and the ringing of the
    spring's modes are not exactly phi)."""
    spec = load_spring()
    _, _, asm, qs, _, _, st = preloaded_start(spec, None, COARSE)
    phi = rig_reference(st.q, asm.model.group, driven=True)
    m_mom = qs.factor * (asm.model.group_mass + float(np.sum(asm.model.mass[1::3] * phi[1::3])))
    r = fast_cycles
    last = r.time >= r.cycle_start[-1] - 1e-12
    a = r.clamp_acceleration[last]
    d = r.channel_forces["actuator"][last] - r.channel_forces["supports"][last]
    d, a = d - d.mean(), a - a.mean()
    m_fit = float(np.dot(d, a) / np.dot(a, a))
    assert m_fit == pytest.approx(m_mom, rel=0.05)
    # and the compensated channel's mass is the kinetic-energy one, below the momentum mass (phi^2 <= phi)
    m_c = r.summary["clamp_side_mass_kg"]
    assert m_c == pytest.approx(qs.factor * clamp_side_mass(asm.model, phi))
    assert qs.factor * asm.model.group_mass < m_c < m_mom


def test_clamp_side_mass_of_a_rigid_shape_is_the_total_mass():
    """phi = 1 on every vertical DOF (the spring moving as a rigid body) gives its whole vertical mass."""
    _, _, asm, _, _, _, _ = preloaded_start(load_spring(), None, COARSE)
    m = asm.model
    phi = np.zeros(m.n_dof)
    phi[1::3] = 1.0
    assert clamp_side_mass(m, phi) == pytest.approx(m.group_mass + float(np.sum(m.mass[1::3])), rel=1e-12)


def test_chosen_channel_does_not_change_the_run_or_the_actuator_metrics(fast_cycles):
    """Two runs in this process, default channel and supports: the same FE run (same records), the default's
    top-level metrics are the supports run's actuator channel, and each run's top level is its chosen channel."""
    spec = load_spring()
    default = cyclic_test(spec, 0.005, 15.0, max_cycles=3, settings=COARSE)
    other = fast_cycles
    assert default.summary["force_channel"] == "actuator"
    assert np.array_equal(default.force, other.channel_forces["actuator"])
    assert np.array_equal(default.displacement, other.displacement)
    for c in FORCE_CHANNELS:
        assert np.array_equal(default.channel_forces[c], other.channel_forces[c])
        assert default.summary["channels"][c] == other.summary["channels"][c]
    for k in ("stiffness_N_per_m", "damping_D", "loop_energy_J", "force_amplitude_N", "amplitude_m"):
        assert default.summary[k] == default.summary["channels"]["actuator"][k]
        assert other.summary[k] == other.summary["channels"]["supports"][k]
    assert default.summary["cycles"] == other.summary["cycles"]
    assert default.cycles != other.cycles  # per-cycle metrics follow the channel
    with pytest.raises(ValueError, match="force channel 'bogie'"):
        cyclic_test(spec, 0.005, 15.0, max_cycles=1, settings=COARSE, force_channel="bogie")


def test_cli_cyclic_force_channel(tmp_path):
    out = tmp_path / "c"
    assert main(["cyclic", "--element-size", "0.04", "--amplitude", "0.005", "--frequency", "15", "--cycles", "2",
                 "--force-channel", "compensated", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["force_channel"] == "compensated" and set(s["channels"]) == set(FORCE_CHANNELS)
    assert s["stiffness_N_per_m"] == s["channels"]["compensated"]["stiffness_N_per_m"]
    header = (out / "cyclic.csv").read_text().splitlines()[0]
    assert header == ("time_s,displacement_m,force_N,actuator_force_N,support_force_N,"
                      "clamp_acceleration_m_per_s2")


def test_sweep_records_the_channel_and_one_fe_run_serves_all(tmp_path):
    """A default sweep, then the same sweep with the supports and compensated channels in the same folder: nothing
    recomputed (the point files hold every channel), surfaces.json names the channel, the rows are the cyclic
    test's channel metrics; a default sweep into a fresh folder gives the same surfaces.csv bytes as the first."""
    kw = {"element_size": 0.04, "max_cycles": 2}
    a = run_sweep(None, [0.005], [15.0], tmp_path / "s", point_fn=FE_POINT, point_kwargs=kw, workers=1, plots=False)
    first = (tmp_path / "s" / "surfaces.csv").read_bytes()
    assert a.metadata["force_channel"] == "actuator"
    point = json.loads(next((tmp_path / "s" / "points").glob("*.json")).read_text())
    for ch in ("supports", "compensated"):
        b = run_sweep(None, [0.005], [15.0], tmp_path / "s", point_fn=FE_POINT, point_kwargs=kw, workers=1,
                      plots=False, force_channel=ch)
        assert b.metadata["run"]["computed"] == 0
        meta = json.loads((tmp_path / "s" / "surfaces.json").read_text())
        assert meta["force_channel"] == ch
        S = float((tmp_path / "s" / "surfaces.csv").read_text().splitlines()[1].split(",")[5])
        assert S == point["channels"][ch]["stiffness_N_per_m"]
    S_act = point["row"]["stiffness_N_per_m"]
    assert S_act != point["channels"]["compensated"]["stiffness_N_per_m"]
    run_sweep(None, [0.005], [15.0], tmp_path / "again", point_fn=FE_POINT, point_kwargs=kw, workers=1, plots=False)
    assert (tmp_path / "again" / "surfaces.csv").read_bytes() == first


def test_sweep_channel_needs_a_point_function_that_reports_channels(tmp_path, capsys):
    code = main(["sweep", "--amplitudes", "0.005", "--frequencies", "2", "--workers", "1", "--no-plots",
                 "--point-function", "leafspring.fem.surfaces.synthetic:synthetic_point", "--force-channel", "supports",
                 "--out", str(tmp_path / "syn")])
    assert code == 2
    err = capsys.readouterr().err
    assert "--force-channel supports" in err and "Traceback" not in err
    assert not (tmp_path / "syn").exists()  # refused before any output


def test_ride_warns_once_when_the_surfaces_hold_another_force(tmp_path, capsys):
    """Surfaces without a recorded channel (older sweeps: the actuator force) or of the actuator channel: one
    warning line naming the fix; surfaces of the wagon's channel (supports): none."""
    from leafspring.vehicle.examples import example_surfaces
    from leafspring.vehicle.model import SPRING_FORCE_CHANNEL

    assert SPRING_FORCE_CHANNEL == "supports"
    example_surfaces(tmp_path / "s" / "surfaces.csv")
    ride = ["ride", "--surfaces", str(tmp_path / "s"), "--speed", "20", "--track-class", "1", "--length", "120"]
    capsys.readouterr()
    assert main([*ride, "--out", str(tmp_path / "r1")]) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "force" in ln and "warning" in ln]
    assert len(warned) == 1 and "--force-channel supports" in warned[0] and "actuator" in warned[0], warned
    for channel, n in (("compensated", 1), ("supports", 0)):
        (tmp_path / "s" / "surfaces.json").write_text(json.dumps({"force_channel": channel}))
        assert main([*ride, "--out", str(tmp_path / f"r-{channel}")]) == 0
        err = capsys.readouterr().err
        assert sum("--force-channel supports" in ln for ln in err.splitlines()) == n, err
