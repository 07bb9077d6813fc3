"""The FE spring in the loop (leafspring.vehicle.fe.loop): the support reaction against the roller's own
force, the zero-friction FE ride against the linear ride, exchange-step convergence, resume, bad input.

Small: coarse meshes (50 mm elements, 30 elements for the half spring) and rides of a fraction of a second
to a second; the benchmark (benchmarks/bench_ride_fe.py) rides the default mesh for 10-60 s."""
from pathlib import Path

import numpy as np
import pytest

from leafspring.cli import main
from leafspring.fem.spring import default_spring_path, load_spring
from leafspring.vehicle.fe.loop import CHECKPOINT_NAME, FERideConfig, FESpring, ride_fe
from leafspring.vehicle.ride import RideConfig, simulate
from leafspring.vehicle.track import random_track

COARSE = 0.05  # [m] element size of the tests' FE springs


@pytest.fixture(scope="module")
def mu0_spring(tmp_path_factory):
    """The reference spring with friction 0: linear elastic leaves in frictionless contact, structural damping."""
    text = default_spring_path().read_text()
    lines = [("friction = 0.0" if ln.startswith("friction =") else ln) for ln in text.splitlines()]
    p = tmp_path_factory.mktemp("fe_loop") / "mu0.toml"
    p.write_text("\n".join(lines) + "\n")
    assert load_spring(p).friction == 0.0
    return p


def test_support_reaction_from_the_momentum_balance_is_the_roller_force(mu0_spring):
    """Per FE step (one sub-step per exchange), the support force computed from the spring's momentum balance
    equals minus the net force the kernel computed at the roller DOF (the reaction that holds it)."""
    s = FESpring(load_spring(), COARSE)
    s.set_exchange_step(s.solver.dt)
    assert s.n_sub == 1
    m = s.solver.model
    fixed_y = np.array([i for i in m.fixed if i % 3 == 1])
    assert fixed_y.size >= 1
    worst = 0.0
    d = 0.0
    for k in range(400):
        d1 = 0.5e-3 * (1.0 - np.cos(np.pi * (k + 1) / 400))   # a smooth 0.5 mm stroke
        sup, _ = s.advance(d, d1)
        d = d1
        R_direct = -float(np.sum(s.solver.last_net_force[fixed_y]))   # roller on spring, y, half model
        R_balance = (sup + s.F_pre) / s.factor
        worst = max(worst, abs(R_balance - R_direct))
    # round-off only: momentum differences of ~1e-2 N s over one step of ~6 us, against a 32 kN reaction
    assert worst < 1e-6 * s.preload, worst


def test_supports_equal_the_actuator_force_quasi_statically():
    """A slow stroke (0.5 s, 1 mm): the force into the bogie frame equals the actuator force up to the
    clamp-side inertia, which is < 1 % of the force change here."""
    s = FESpring(load_spring(), COARSE)
    s.set_exchange_step(1e-3)
    n = 500
    d = 0.0
    diffs, forces = [], []
    for k in range(n):
        d1 = 1e-3 * 0.5 * (1.0 - np.cos(np.pi * (k + 1) / n))
        sup, act = s.advance(d, d1)
        d = d1
        diffs.append(sup - act)
        forces.append(sup)
    dF = max(forces) - min(forces)
    assert dF > 1000.0   # ~2.3 kN for 1 mm
    assert np.max(np.abs(diffs[50:])) < 0.01 * dF, (np.max(np.abs(diffs[50:])), dF)


@pytest.fixture(scope="module")
def mu0_rides(mu0_spring):
    """A 1 s FE-in-the-loop ride (zero friction) and the linear ride with that spring's static stiffness."""
    from leafspring.fem.assembly.assemble import SolverSettings
    from leafspring.fem.rig.dynamic_run import preloaded_start

    spec = load_spring(mu0_spring)
    # the spring's stiffness about the preload from a static FE test (central difference, +-0.5 mm)
    _, _, _, qs, d_pre, _, _ = preloaded_start(spec, None, SolverSettings(element_size=COARSE))
    dd = 0.5e-3
    k_static = (qs.move_to(d_pre + dd) - qs.move_to(d_pre - dd)) / (2 * dd)
    track = random_track(4, 200.0, 0)
    fe = ride_fe(track, FERideConfig(speed=20.0, spring=str(mu0_spring), element_size=COARSE, workers=1,
                                     output_rate=None), duration=1.0)
    # the structural damping acts on the motion relative to the quasi-static deflection shape
    # (leafspring.fem.rig.damping), so at ride frequencies it adds no viscous force: c1 = 0
    lin = simulate(track, RideConfig(speed=20.0, k1=k_static, c1=0.0), duration=1.0)
    return fe, lin, k_static


def test_zero_friction_fe_ride_matches_the_linear_ride(mu0_rides):
    fe, lin, k_static = mu0_rides
    assert 2.0e6 < k_static < 2.6e6
    a, b = fe["summary"]["body_accel_rms_m_per_s2"], lin.summary["body_accel_rms_m_per_s2"]
    assert abs(a / b - 1) < 0.01, (a, b)
    # the whole history, not only its RMS: the two integrators see the same spring
    body_lin = np.asarray(lin.outputs["body_centre"])
    err = np.sqrt(np.mean((fe["body"] - body_lin) ** 2)) / np.sqrt(np.mean(body_lin**2))
    assert err < 0.02, err


def test_fe_energy_balance_holds_in_the_ride(mu0_rides):
    fe, _, _ = mu0_rides
    s = fe["summary"]
    assert len(s["energy_balance_error"]) == 4
    assert s["energy_balance_error_max"] < 0.01
    # the springs worked: the external work of the ride's clamp motion is in the books
    assert all(e["external_work_J"] > 0 for e in s["fe_energies_J"])


def test_halving_the_exchange_step_changes_little():
    """The reference spring (friction 0.3): body RMS of a 0.5 s ride at h = 2 ms and 1 ms within 0.5 %
    (the goal of halving; the benchmark halves from 1 ms to 0.5 ms on 10 s rides at the default mesh)."""
    track = random_track(4, 200.0, 0)
    rms = []
    for h in (2e-3, 1e-3):
        r = ride_fe(track, FERideConfig(speed=20.0, dt=h, element_size=COARSE, workers=1, output_rate=None),
                    duration=0.5)
        rms.append(r["summary"]["body_accel_rms_m_per_s2"])
    assert abs(rms[0] / rms[1] - 1) < 0.005, rms


def test_a_stopped_ride_resumes_to_the_same_result(mu0_spring, tmp_path):
    track = random_track(4, 200.0, 0)
    cfg = FERideConfig(speed=20.0, spring=str(mu0_spring), element_size=COARSE, workers=2, output_rate=100.0)
    whole = ride_fe(track, cfg, duration=0.2)
    assert ride_fe(track, cfg, duration=0.2, out_dir=tmp_path, stop_after=0.1, checkpoint_every=0.1) is None
    assert (tmp_path / CHECKPOINT_NAME).exists()
    import pickle

    with open(tmp_path / CHECKPOINT_NAME, "rb") as fh:
        cpu_first_half = pickle.load(fh)["cpu"]
    assert len(cpu_first_half) == 2 and min(cpu_first_half) > 0.0  # the ride's process and its worker (2 workers)
    resumed = ride_fe(track, cfg, duration=0.2, out_dir=tmp_path, checkpoint_every=0.1)
    assert resumed["summary"]["resumed"]
    # the CPU reported covers the ride before the stop too: every process at least its first half's CPU, and in
    # all about the uninterrupted ride's (the second half alone would be about half of it)
    assert all(c >= b for c, b in zip(resumed["summary"]["cpu_time_s"], cpu_first_half))
    assert sum(resumed["summary"]["cpu_time_s"]) > 0.75 * sum(whole["summary"]["cpu_time_s"])
    # same compiled kernels in the same processes' code paths, same states: the same numbers
    assert np.array_equal(whole["body"], resumed["body"])
    assert np.array_equal(whole["spring_force"], resumed["spring_force"])


def test_cli_missing_spring_file_exits_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["ride", "--fe-spring", str(tmp_path / "no-such-spring.toml"), "--out", str(out)])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2
    assert len(lines) == 1 and "--fe-spring" in lines[0] and "no-such-spring.toml" in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()


def test_cli_refuses_fe_spring_with_linear_constants(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["ride", "--fe-spring", "--k1", "2e6", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--k1" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_refuses_fe_spring_with_the_element(tmp_path, capsys):
    from leafspring.fem.spring import default_spring_path

    out = tmp_path / "never"
    element = default_spring_path().parent / "reference-element.toml"
    code = main(["ride", "--fe-spring", "--element", str(element), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--element" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def _raise_value_error():
    raise ValueError("from the worker")


def test_worker_process_runs_calls_in_another_process_and_reraises():
    import os

    from leafspring.parallel import WorkerProcess

    w = WorkerProcess()
    try:
        w.submit(os.getpid)
        assert w.result() == w.pid != os.getpid()
        w.submit(_raise_value_error)
        with pytest.raises(ValueError, match="from the worker"):
            w.result()
        w.submit(os.getpid)          # still alive after an exception
        assert w.result() == w.pid
    finally:
        w.close()


def test_cli_refuses_fe_options_without_fe_spring(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["ride", "--duration", "5", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--duration" in err and "--fe-spring" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_the_fast_settings_raise_the_step_and_keep_the_force():
    """``FE_FAST`` (``ride --fe-spring --fe-fast``): the assembled step with the scaled inertias (horizontal, rotary,
    relative transverse) is more than 1.5 times the default one, and a 1 mm stroke at 5 Hz gives the same force
    within 0.5 % of its range (the inertia it adds is what the fast settings neglect)."""
    from leafspring.vehicle.fe.loop import FE_FAST

    spec = load_spring()
    springs = [FESpring(spec, COARSE), FESpring(spec, COARSE, **FE_FAST)]
    for s in springs:
        s.set_exchange_step(1e-3)
    assert springs[1].dt > 1.5 * springs[0].dt, (springs[1].dt, springs[0].dt)
    forces = []
    for s in springs:
        d, f = 0.0, []
        for k in range(200):
            d1 = 1e-3 * 0.5 * (1.0 - np.cos(2 * np.pi * 5.0 * (k + 1) * 1e-3))
            f.append(s.advance(d, d1)[0])
            d = d1
        forces.append(np.array(f))
    rng = np.ptp(forces[0])
    assert rng > 1000.0
    assert np.max(np.abs(forces[1][20:] - forces[0][20:])) < 0.005 * rng, np.max(np.abs(forces[1] - forces[0]))


def test_the_ride_keys_of_the_default_settings_are_those_before_the_fast_option():
    """A ride without ``fast`` keys its checkpoint as before the option existed (no ``fast`` field), so a
    stopped ride of an earlier version resumes; with it, another key."""
    import hashlib
    import json
    from dataclasses import asdict

    from leafspring.vehicle.fe.loop import _key
    from leafspring.vehicle.outputs import describe_track

    track = random_track(4, 100.0, 0)
    d = asdict(FERideConfig())
    d.pop("workers")
    d.pop("fast")
    d.update(track=describe_track(track), duration=1.0, spring_hash=load_spring().content_hash())
    before = hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()
    assert _key(FERideConfig(), track, 1.0) == before
    assert _key(FERideConfig(fast=True), track, 1.0) != before


def test_cli_refuses_fe_fast_without_fe_spring(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["ride", "--fe-fast", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--fe-fast" in err and "--fe-spring" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_fast_fe_ride_runs_its_springs_with_the_fast_settings():
    """``FERideConfig(fast=True)`` reaches the springs: the ride's FE step is the fast one."""
    track = random_track(4, 100.0, 0)
    steps = []
    for fast in (False, True):
        res = ride_fe(track, FERideConfig(speed=20.0, element_size=COARSE, workers=1, output_rate=None, fast=fast),
                      duration=0.02)
        steps.append(res["summary"]["fe_time_step_s"])
    assert steps[1] > 1.5 * steps[0], steps
