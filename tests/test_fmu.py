"""The hysteretic spring element as an FMI 2.0 co-simulation FMU (leafspring.vehicle.element.fmu), driven by fmpy.

The FMU is built in tmp_path by `leafspring export-fmu` and driven through fmpy's FMU2Slave in a child process
(tests/fmu_drive.py, see there why); the force histories are compared with the numba kernels of
leafspring.vehicle.element._kernels and with the Masing closed forms of the element.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from leafspring.vehicle.element import SpringElement, read_element

REFERENCE = Path(__file__).resolve().parents[1] / "leafspring" / "data" / "reference-element.toml"
DRIVER = Path(__file__).resolve().parent / "fmu_drive.py"


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    from leafspring.cli import main

    out = tmp_path_factory.mktemp("fmu") / "spring.fmu"
    assert main(["export-fmu", "--element", str(REFERENCE), "--out", str(out)]) == 0
    return out


def drive(fmu, tmp_path, t, q, qd=None, **params):
    """(force, slider work, doStep status) of the FMU driven at communication points t with inputs q, qd."""
    qd = np.zeros_like(q) if qd is None else qd
    inp, out = tmp_path / "in.npz", tmp_path / "out.npz"
    np.savez(inp, t=t, q=q, qd=qd, params=json.dumps(params))
    r = subprocess.run([sys.executable, str(DRIVER), str(fmu), str(inp), str(out)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    d = np.load(out)
    return d["force"], d["work"], d["status"], r.stdout + r.stderr


def rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


def kernel_force(el, q, qd, direction):
    """The element force kernel (element_history) from the preloaded state of ``direction``."""
    from leafspring.vehicle.element._kernels import element_history

    s, offset = el.preloaded(direction)
    f, w = np.empty_like(q), np.empty_like(q)
    element_history(q, qd, float(el.elastic_stiffness), np.ascontiguousarray(el.stiffness),
                    np.ascontiguousarray(el.slip), float(el.damping), float(offset), el.slip_gain(direction), s, f, w)
    return f, w


def test_model_description_is_valid_fmi2_with_units_and_descriptions(fmu):
    """fmpy's validation (schema, names, ModelStructure, start values, units) finds nothing; every variable has
    a description, every Real a unit defined in UnitDefinitions; the parameters are the element file's values."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in units, v.name
    el = read_element(REFERENCE)
    start = {v.name: v.start for v in md.modelVariables}
    # the start values are decimal text of the element's doubles (repr: exact round trip, no arithmetic)
    assert float(start["elastic_stiffness"]) == el.elastic_stiffness
    assert float(start["damping"]) == el.damping
    assert [float(start[f"slip_displacement[{j + 1}]"]) for j in range(el.slip.size)] == list(el.slip)
    assert {v.name: v.causality for v in md.modelVariables}["force"] == "output"


@pytest.mark.parametrize("direction", [1, -1])
def test_fmu_reproduces_the_element_force_kernel(fmu, tmp_path, direction):
    """Same arithmetic as element_history on the same deflection history (with rates, reversals, large and
    small strokes): 1e-9 relative RMS leaves room for the last bits of FMA/vector differences, ~1e-16 seen."""
    el = read_element(REFERENCE)
    rng = np.random.default_rng(3)
    t = np.arange(4000) * 5e-4
    q = 0.008 * np.sin(2 * np.pi * 2 * t) + 0.0005 * np.sin(2 * np.pi * 23 * t) + 1e-4 * rng.standard_normal(t.size)
    qd = np.gradient(q, t)
    f_ref, w_ref = kernel_force(el, q, qd, float(direction))
    # one sub-step per sample (max_substep 1 m): the kernel's arithmetic sample by sample; the default sub-steps
    # leave the force of these monotone pieces as it is but integrate the slider work along the path
    f, w, status, _ = drive(fmu, tmp_path, t, q, qd, load_direction=direction, max_substep=1.0)
    assert not status.any()
    assert rel_rms(f, f_ref) < 1e-9
    assert w[-1] == pytest.approx(w_ref[-1], rel=1e-9) and w_ref[-1] > 0
    f_sub, _, _, _ = drive(fmu, tmp_path, t, q, qd, load_direction=direction)
    assert rel_rms(f_sub, f_ref) < 1e-9


def test_fmu_reproduces_the_ride_kernel_force(fmu, tmp_path):
    """A full-rate element ride (ride_element_rk4): its deflection history of axle 1 into the FMU (the ride's
    sense, load_direction -1) gives the ride's spring force within 1e-9 relative RMS. The ride keeps no rates,
    so c_s is set to 0 in both (an FMU parameter; c_s is checked with rates in the kernel test above)."""
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.track import random_track

    ref = read_element(REFERENCE)
    el = SpringElement(ref.elastic_stiffness, ref.stiffness, ref.slip, 0.0, ref.load_gain, ref.preload)
    cfg = ElementRideConfig(speed=30.0, dt=1e-3, output_rate=1000.0)
    r = simulate_element(random_track(4, 400.0, 1), cfg, el, duration=4.0)
    q = np.ascontiguousarray(r.outputs["deflection_axle1"])
    f_ride = r.spring_force[:, 0]
    f, _, status, _ = drive(fmu, tmp_path, r.t, q, load_direction=-1, damping=0.0)
    assert not status.any()
    assert np.ptp(f_ride) > 1e3          # the ride moves the spring
    assert rel_rms(f, f_ride) < 1e-9


def test_cyclic_drive_gives_the_element_s_and_e(fmu, tmp_path):
    """The element's own cyclic test (SpringElement.cyclic_loop's drive) through the FMU: its S and E equal the
    element's (loop_metrics of the kernel's loop) to 1e-9; with g = 0 (FMU parameter) E meets the Masing
    closed form sum 4 k_j d_j (A - d_j)_+ + pi c_s omega A^2 within 5e-3 (2000 samples per cycle, as in
    tests/test_element.py)."""
    from leafspring.fem.metrics.loops import loop_metrics

    el = read_element(REFERENCE)
    A, fr, n = 0.004, 2.0, 2000
    w = 2 * np.pi * fr
    t = np.arange(3 * n) / (n * fr)
    T = 1 / fr
    e = np.where(t < T, 0.5 * (1 - np.cos(np.pi * t / T)), 1.0)
    de = np.where(t < T, 0.5 * np.pi / T * np.sin(np.pi * t / T), 0.0)
    q = A * e * np.sin(w * t)
    qd = A * (e * w * np.cos(w * t) + de * np.sin(w * t))
    f, _, status, _ = drive(fmu, tmp_path, t, q, qd)
    assert not status.any()
    m = loop_metrics(q[-n:], f[-n:], fr)
    ref = el.loop_metrics(A, fr)
    assert m.stiffness == pytest.approx(ref.stiffness, rel=1e-9)
    assert m.loop_energy == pytest.approx(ref.loop_energy, rel=1e-9)
    el0 = SpringElement(el.elastic_stiffness, el.stiffness, el.slip, el.damping)
    f0, _, _, _ = drive(fmu, tmp_path, t, q, qd, slip_load_gain=0.0)
    m0 = loop_metrics(q[-n:], f0[-n:], fr)
    assert m0.loop_energy == pytest.approx(float(el0.loop_energy(A, fr)), rel=5e-3)


def test_communication_steps_give_the_same_force(fmu, tmp_path):
    """Steps of 0.1, 1 and 5 ms over the same drive (2 Hz, 10 mm, plus a 9 Hz 0.3 mm ripple): the force at the
    common points agrees within 0.1 % of its range (the return map is rate-independent; between points the FMU
    takes the straight path, so the only difference is the reversals a coarse step cuts)."""
    def qfun(t):
        return 0.01 * np.sin(2 * np.pi * 2 * t) + 3e-4 * np.sin(2 * np.pi * 9 * t)

    def qdfun(t):
        return 0.01 * 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t) + 3e-4 * 2 * np.pi * 9 * np.cos(2 * np.pi * 9 * t)

    out = {}
    for h in (1e-4, 1e-3, 5e-3):
        t = np.arange(int(round(1.0 / h)) + 1) * h
        f, _, status, _ = drive(fmu, tmp_path, t, qfun(t), qdfun(t))
        assert not status.any()
        every = int(round(5e-3 / h))
        out[h] = f[::every]
    scale = np.ptp(out[1e-4])
    for h in (1e-3, 5e-3):
        assert np.max(np.abs(out[h] - out[1e-4])) < 1e-3 * scale, h


def test_one_large_step_is_sub_stepped(fmu, tmp_path):
    """A 0 -> 20 mm ramp in one doStep: the slider work equals the kernel's on the finely sampled ramp (the load
    factor resolved along the path by sub-steps) within 1e-3; without sub-steps (max_substep 1 m) it does not."""
    el = read_element(REFERENCE)
    qf = np.linspace(0, 0.02, 20001)
    _, w_ref = kernel_force(el, qf, np.zeros_like(qf), 1.0)
    t = np.array([0.0, 5e-3, 1e-2])
    q = np.array([0.0, 0.02, 0.02])
    _, w, _, _ = drive(fmu, tmp_path, t, q)
    _, w1, _, _ = drive(fmu, tmp_path, t, q, max_substep=1.0)
    assert w[-1] == pytest.approx(w_ref[-1], rel=1e-3)
    assert abs(w1[-1] / w_ref[-1] - 1) > 1e-2


def test_nan_input_is_an_error_status_and_the_state_is_kept(fmu, tmp_path):
    """A NaN deflection: doStep returns fmi2Discard (2) with an error message, the force reads NaN; the FMU
    goes on from the state before it, so the rest of the history is that of a drive without the NaN sample."""
    t = np.arange(200) * 1e-3
    q = 0.005 * np.sin(2 * np.pi * 3 * t)
    bad = q.copy()
    bad[100] = math.nan
    f, _, status, log = drive(fmu, tmp_path, t, bad)
    keep = np.arange(t.size) != 100
    f_ok, _, _, _ = drive(fmu, tmp_path, t[keep], q[keep])
    assert status[100] == 2 and not status[keep].any()
    assert math.isnan(f[100])
    np.testing.assert_allclose(f[keep], f_ok, rtol=0, atol=1e-9 * np.abs(f_ok).max())


def test_cli_export_fmu_bad_input_is_one_line_exit_2(tmp_path, capsys):
    from leafspring.cli import main

    old = tmp_path / "old.toml"
    old.write_text(REFERENCE.read_text().replace("version = 1", "version = 0"))
    for argv, what in ((["--element", str(tmp_path / "none.toml")], "not found"),
                       (["--element", str(old)], "version"),
                       (["--element", str(REFERENCE), "--max-substep", "-1"], "--max-substep")):
        out = tmp_path / "x.fmu"
        assert main(["export-fmu"] + argv + ["--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
        assert not out.exists()
    assert main(["export-fmu", "--element", str(REFERENCE), "--out", str(tmp_path / "x.zip")]) == 2
    assert ".fmu" in capsys.readouterr().err
