"""Tests of leafspring.fem.surfaces: loading and interpolating surfaces; the resumable sweep engine."""
from __future__ import annotations

import argparse
import json
import pickle

import numpy as np
import pytest

from leafspring.fem import surfaces
from leafspring.fem.spring import load_spring
from leafspring.fem.surfaces import CSV_COLUMNS, SweepError
from leafspring.fem.surfaces.sweep import point_filename, point_key, run_sweep
from leafspring.fem.surfaces.synthetic import synthetic_point
from leafspring.fem.sweep_commands import parse_grid
from sweep_kill import kill_sweep_after


def _write_grid_csv(path, amps, freqs, fun_k, fun_c):
    """A surfaces.csv with k = fun_k(A, f), c = fun_c(A, f) and filler for the other columns."""
    lines = [",".join(CSV_COLUMNS)]
    for a in amps:
        for f in freqs:
            row = {c: 0.0 for c in CSV_COLUMNS}
            row.update(amplitude_m=a, frequency_Hz=f, measured_amplitude_m=a, stiffness_N_per_m=fun_k(a, f),
                       equivalent_viscous_N_s_per_m=fun_c(a, f), cycles=3, steady="true")
            lines.append(",".join(repr(v) if isinstance(v, float) else str(v) for v in row.values()))
    path.write_text("\n".join(lines) + "\n")


def fun_bilinear_k(a, f):
    return 2.5e6 + 1.0e7 * a - 3.0e3 * f + 4.0e5 * a * f


def fun_bilinear_c(a, f):
    return 1.0e4 - 2.0e5 * a + 50.0 * f - 1.0e4 * a * f


AMPS = [0.0025, 0.005, 0.01, 0.02]
FREQS = [2.0, 3.0, 5.0, 9.0, 15.0]


@pytest.fixture()
def grid_dir(tmp_path):
    _write_grid_csv(tmp_path / "surfaces.csv", AMPS, FREQS, fun_bilinear_k, fun_bilinear_c)
    return tmp_path


def test_load_reproduces_grid_values_exactly(grid_dir):
    s = surfaces.load(grid_dir)
    np.testing.assert_array_equal(s.amplitudes, AMPS)
    np.testing.assert_array_equal(s.frequencies, FREQS)
    A, F = np.meshgrid(AMPS, FREQS, indexing="ij")
    np.testing.assert_array_equal(s.k1(A, F), fun_bilinear_k(A, F))
    np.testing.assert_array_equal(s.c1(A, F), fun_bilinear_c(A, F))
    assert isinstance(s.k1(0.005, 3.0), float)
    assert s.mean_k1 == pytest.approx(np.mean(fun_bilinear_k(A, F)), rel=1e-14)
    assert s.mean_c1 == pytest.approx(np.mean(fun_bilinear_c(A, F)), rel=1e-14)


def test_load_accepts_csv_path_and_is_bilinear_between_nodes(grid_dir):
    s = surfaces.load(grid_dir / "surfaces.csv")
    rng = np.random.default_rng(0)
    a = rng.uniform(AMPS[0], AMPS[-1], 200)
    f = rng.uniform(FREQS[0], FREQS[-1], 200)
    np.testing.assert_allclose(s.k1(a, f), fun_bilinear_k(a, f), rtol=1e-12)
    np.testing.assert_allclose(s.c1(a, f), fun_bilinear_c(a, f), rtol=1e-12)
    # broadcasting: a column of amplitudes against a row of frequencies
    assert s.k1(a[:, None], f[None, :5]).shape == (200, 5)


def test_out_of_grid_raises_clear_message(grid_dir):
    s = surfaces.load(grid_dir)
    with pytest.raises(ValueError, match=r"amplitude 0\.03 m is outside.*amplitude range \[0\.0025, 0\.02\] m"):
        s.k1(0.03, 5.0)
    with pytest.raises(ValueError, match=r"frequency 1\.0 Hz is outside.*frequency range \[2\.0, 15\.0\] Hz"):
        s.c1([0.005, 0.01], [5.0, 1.0])


def test_extrapolate_clamps_to_edge(grid_dir):
    s = surfaces.load(grid_dir, extrapolate=True)
    assert s.k1(0.03, 20.0) == fun_bilinear_k(0.02, 15.0)
    assert s.c1(0.001, 1.0) == fun_bilinear_c(0.0025, 2.0)
    strict = surfaces.load(grid_dir)
    assert strict.k1(0.03, 20.0, extrapolate=True) == fun_bilinear_k(0.02, 15.0)


def test_single_frequency_grid(tmp_path):
    _write_grid_csv(tmp_path / "surfaces.csv", AMPS, [5.0], fun_bilinear_k, fun_bilinear_c)
    s = surfaces.load(tmp_path)
    assert s.k1(0.0075, 5.0) == pytest.approx(fun_bilinear_k(0.0075, 5.0), rel=1e-12)
    with pytest.raises(ValueError, match="frequency range"):
        s.k1(0.0075, 5.5)


def test_incomplete_grid_is_refused(tmp_path):
    _write_grid_csv(tmp_path / "surfaces.csv", AMPS, FREQS, fun_bilinear_k, fun_bilinear_c)
    lines = (tmp_path / "surfaces.csv").read_text().splitlines()
    (tmp_path / "surfaces.csv").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(ValueError, match="not a complete regular grid.*missing"):
        surfaces.load(tmp_path)


def test_surfaces_frozen_readonly_picklable(grid_dir):
    s = surfaces.load(grid_dir)
    with pytest.raises(AttributeError):
        s.amplitudes = np.zeros(4)
    with pytest.raises(ValueError, match="read-only"):
        s.grids["stiffness_N_per_m"][0, 0] = 0.0
    s.k1(0.005, 3.0)  # builds the interpolator cache
    t = pickle.loads(pickle.dumps(s))  # e.g. to hand to worker processes of a parametric study
    assert t.k1(0.0071, 4.3) == s.k1(0.0071, 4.3)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no surfaces.csv"):
        surfaces.load(tmp_path)


# ---------------------------------------------------------------------------------------------
# The sweep engine (with the cheap analytic point function surfaces.synthetic_point)
# ---------------------------------------------------------------------------------------------

SW_AMPS = [0.005, 0.01, 0.015]
SW_FREQS = [2.0, 5.0, 10.0]
FN = "leafspring.fem.surfaces:synthetic_point"


def _compared_meta(out):
    meta = json.loads((out / "surfaces.json").read_text())
    meta.pop("run")  # timestamps, wall times, executor, computed/reused counts
    return meta


def test_sweep_outputs(tmp_path):
    calls = []
    s = run_sweep(None, SW_AMPS, SW_FREQS[::-1], tmp_path, point_fn=synthetic_point, workers=1,
                  progress=lambda d, t: calls.append((d, t)))
    assert calls[0] == (0, 9) and calls[-1] == (9, 9)
    header, *rows = (tmp_path / "surfaces.csv").read_text().splitlines()
    assert header == ",".join(CSV_COLUMNS)
    assert [tuple(map(float, r.split(",")[:2])) for r in rows] == [(a, f) for a in SW_AMPS for f in SW_FREQS]
    for name in ("surfaces.json", "S_D_vs_frequency.png", "S_D_vs_amplitude.png", "S_D_maps.png",
                 "S_D_surfaces_3d.png"):
        assert (tmp_path / name).is_file()
    meta = s.metadata
    assert meta["point_function"] == FN
    assert meta["spring"]["toml"] == load_spring(None).to_toml()
    assert set(meta["versions"]) >= {"leafspring", "numpy", "numba", "scipy"}
    assert meta["run"]["computed"] == 9 and meta["run"]["reused"] == 0
    # the CSV holds exactly what the point function returned
    direct = synthetic_point(load_spring(None).to_toml(), 0.01, 5.0)
    assert s.k1(0.01, 5.0) == direct["stiffness_N_per_m"]
    assert s.grids["measured_amplitude_m"][1, 1] == direct["amplitude_m"]
    # point files: named after the grid point, keyed by content
    p = json.loads((tmp_path / "points" / point_filename(0.01, 5.0)).read_text())
    assert p["key"] == point_key(load_spring(None).to_toml(), FN, {}, 0.01, 5.0)


def test_rerun_reuses_and_other_inputs_recompute(tmp_path):
    run_sweep(None, SW_AMPS[:2], SW_FREQS[:2], tmp_path, point_fn=synthetic_point, workers=1)
    first = (tmp_path / "surfaces.csv").read_bytes()
    again = run_sweep(None, SW_AMPS[:2], SW_FREQS[:2], tmp_path, point_fn=synthetic_point, workers=1)
    assert again.metadata["run"]["computed"] == 0
    assert (tmp_path / "surfaces.csv").read_bytes() == first
    # a point file made with other inputs (here: a forged key) is recomputed, never mixed in
    pf = tmp_path / "points" / point_filename(SW_AMPS[0], SW_FREQS[0])
    data = json.loads(pf.read_text())
    data["key"], data["row"]["stiffness_N_per_m"] = "0" * 64, 1.0
    pf.write_text(json.dumps(data))
    again = run_sweep(None, SW_AMPS[:2], SW_FREQS[:2], tmp_path, point_fn=synthetic_point, workers=1)
    assert again.metadata["run"]["computed"] == 1
    assert (tmp_path / "surfaces.csv").read_bytes() == first
    # other point kwargs: every point recomputed with them
    other = run_sweep(None, SW_AMPS[:2], SW_FREQS[:2], tmp_path, point_fn=synthetic_point, workers=1,
                      point_kwargs={"viscous": 3.0e3})
    assert other.metadata["run"]["computed"] == 4
    assert other.metadata["point_kwargs"] == {"viscous": 3.0e3}
    assert (tmp_path / "surfaces.csv").read_bytes() != first


def _failing_point(spring_toml_text, amplitude, frequency):
    if frequency > 4:
        raise RuntimeError("solver diverged")
    return synthetic_point(spring_toml_text, amplitude, frequency)


def test_failed_points_keep_the_others(tmp_path):
    with pytest.raises(SweepError, match=r"2 of 4 points failed.*f=5\.0 Hz: RuntimeError: solver diverged"):
        run_sweep(None, SW_AMPS[:2], SW_FREQS[:2], tmp_path, point_fn=_failing_point, workers=1)
    assert len(list((tmp_path / "points").glob("*.json"))) == 2
    assert not (tmp_path / "surfaces.csv").exists()


@pytest.mark.parametrize("kwargs, err, msg", [
    (dict(amplitudes=[0.01, 0.01]), ValueError, "given twice"),
    (dict(frequencies=[0.0, 2.0]), ValueError, "not a positive finite"),
    (dict(workers=2, scheduler="tcp://127.0.0.1:1"), ValueError, "not both"),
    (dict(workers=0), ValueError, "positive integer"),
    (dict(point_fn=lambda s, a, f: {}), TypeError, "module level"),
    (dict(point_fn="leafspring.fem.no_such_module:fn"), SweepError, "cannot be imported"),
    (dict(point_kwargs={"x": object()}), TypeError, "JSON-serialisable"),
])
def test_sweep_argument_errors(tmp_path, kwargs, err, msg):
    args = dict(amplitudes=SW_AMPS, frequencies=SW_FREQS, point_fn=synthetic_point, workers=1)
    args.update(kwargs)
    with pytest.raises(err, match=msg):
        run_sweep(None, out_dir=tmp_path, **args)


_KILLED_SWEEP = """
import sys
from leafspring.fem import sweep, synthetic
sweep.run_sweep(None, {amps!r}, {freqs!r}, sys.argv[1], point_fn=synthetic.synthetic_point,
                   point_kwargs={{"delay_s": 0.25}}, workers=2)
"""


def test_sweep_killed_and_rerun_equals_uninterrupted(tmp_path):
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    script = _KILLED_SWEEP.format(amps=SW_AMPS, freqs=SW_FREQS)
    before = kill_sweep_after(script, killed, 3, timeout=120)
    points = killed / "points"
    assert 3 <= len(before) < 9
    assert not (killed / "surfaces.csv").exists()

    resumed = run_sweep(None, SW_AMPS, SW_FREQS, killed, point_fn=synthetic_point,
                        point_kwargs={"delay_s": 0.25}, workers=1)
    assert resumed.metadata["run"]["computed"] == 9 - len(before)  # nothing finished recomputed
    assert all((points / name).read_bytes() == data for name, data in before.items())
    run_sweep(None, SW_AMPS, SW_FREQS, clean, point_fn=synthetic_point, point_kwargs={"delay_s": 0.25}, workers=1)
    assert (killed / "surfaces.csv").read_bytes() == (clean / "surfaces.csv").read_bytes()
    assert _compared_meta(killed) == _compared_meta(clean)


def test_dask_path_equals_local_path(tmp_path):
    distributed = pytest.importorskip("distributed")
    local, dask_out = tmp_path / "local", tmp_path / "dask"
    run_sweep(None, SW_AMPS[:2], SW_FREQS, local, point_fn=synthetic_point, workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        s = run_sweep(None, SW_AMPS[:2], SW_FREQS, dask_out, point_fn=synthetic_point, scheduler=cl.scheduler_address)
    assert s.metadata["run"]["executor"].startswith("dask")
    assert (dask_out / "surfaces.csv").read_bytes() == (local / "surfaces.csv").read_bytes()
    assert _compared_meta(dask_out) == _compared_meta(local)
    for p in (local / "points").glob("*.json"):
        a, b = json.loads(p.read_text()), json.loads((dask_out / "points" / p.name).read_text())
        assert (a["key"], a["row"]) == (b["key"], b["row"])


# ---------------------------------------------------------------------------------------------
# leafspring sweep (CLI)
# ---------------------------------------------------------------------------------------------


def test_parse_grid():
    assert parse_grid(["0.0025:0.02:0.0025"], "amplitudes", "m") == [0.0025, 0.005, 0.0075, 0.01, 0.0125, 0.015,
                                                                   0.0175, 0.02]
    assert parse_grid(["2:15:1"], "frequencies", "Hz") == [float(f) for f in range(2, 16)]
    assert parse_grid(["0.005", "0.01:0.02:0.005"], "amplitudes", "m") == [0.005, 0.01, 0.015, 0.02]
    log = parse_grid(["log:0.0005:0.02:8"], "amplitudes", "m")
    assert log[0] == 0.0005 and log[-1] == 0.02 and len(log) == 8
    exact = 0.0005 * 40.0 ** (np.arange(8) / 7)
    assert np.allclose(log, exact, rtol=5e-3, atol=0)  # log-spaced up to rounding to 3 significant digits
    for bad in (["0.005:0.012:0.005"], ["1:2"], ["x"], ["-0.01"], ["0.02:0.01:0.005"], ["log:0.02:0.01:5"],
                ["log:0:0.01:5"], ["log:0.001:0.01:1"], ["log:0.001:0.01"], ["log:0.001:0.01:2.5"]):
        with pytest.raises(argparse.ArgumentTypeError, match="--amplitudes"):
            parse_grid(bad, "amplitudes", "m")


def test_cli_sweep(tmp_path, capsys):
    from leafspring.cli import main

    argv = ["sweep", "--amplitudes", "0.005:0.01:0.005", "--frequencies", "2", "5", "--workers", "1",
            "--element-size", "0.02", "--cycles", "4", "--point-function", FN, "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr()
    assert "4 points: 4 computed, 0 reused" in out.out
    assert "sweep [" in out.err  # the progress bar goes to stderr
    s = surfaces.load(tmp_path)
    assert s.metadata["point_kwargs"] == {"element_size": 0.02, "max_cycles": 4}
    np.testing.assert_array_equal(s.amplitudes, [0.005, 0.01])
    assert main(argv) == 0
    assert "0 computed, 4 reused" in capsys.readouterr().out


def test_cli_sweep_errors(tmp_path, capsys):
    from leafspring.cli import main

    assert main(["sweep", "--amplitudes", "0.005:0.012:0.005", "--out", str(tmp_path)]) == 2
    assert "whole number of STEPs" in capsys.readouterr().err
    assert main(["sweep", "--spring", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "spring file not found" in capsys.readouterr().err
    assert main(["sweep", "--point-function", "leafspring.fem.no_such:fn", "--out", str(tmp_path)]) == 2
    assert "cannot be imported" in capsys.readouterr().err


def _half_steady_point(spring_toml_text, amplitude, frequency, **kw):
    r = synthetic_point(spring_toml_text, amplitude, frequency)
    if frequency >= 10.0:
        r.update(steady=False, cycles=24, cycle_scatter=0.05)
    return r


def _old_point(spring_toml_text, amplitude, frequency, **kw):
    r = synthetic_point(spring_toml_text, amplitude, frequency)
    del r["cycle_scatter"]  # a point function written before the column existed
    return r


def test_unsteady_points_reported_with_their_scatter(tmp_path):
    import json
    import math

    from leafspring.fem.surfaces import load

    run_sweep(None, [0.005, 0.010], [5.0, 12.0], tmp_path / "a", point_fn=_half_steady_point, workers=1)
    surf = load(tmp_path / "a")
    assert list(surf.grids["cycle_scatter"][:, 1]) == [0.05, 0.05] and list(surf.grids["cycle_scatter"][:, 0]) == [0, 0]
    meta = json.loads((tmp_path / "a" / "surfaces.json").read_text())
    un = meta["summary"]["unsteady_points"]
    assert [(u["amplitude_m"], u["frequency_Hz"], u["cycle_scatter"]) for u in un] == [(0.005, 12.0, 0.05),
                                                                                     (0.010, 12.0, 0.05)]
    assert "cycle_scatter" in meta["columns"]
    run_sweep(None, [0.005], [5.0, 12.0], tmp_path / "b", point_fn=_old_point, workers=1)
    assert all(math.isnan(v) for v in load(tmp_path / "b").grids["cycle_scatter"].ravel())


def test_cycle_limit_rings_the_slowest_mode_down():
    # the mass-proportional term decays every mode at least as exp(-alpha t / 2) (the beta term only adds):
    # 1 % after t = 2 ln(100) / alpha
    import math

    from leafspring.fem.rig.damping import MAX_CYCLE_LIMIT, MIN_CYCLE_LIMIT, cycle_limit
    from leafspring.fem.spring import load_spring

    s = load_spring().with_damping(0.02, 50.0)
    # band 50-250 Hz, f_c = 500 Hz: A/50 + B 50/1.01 = A/250 + B 250/1.25 = 0.02 gives A = 0.02 x 50 x 19/24
    assert s.damping_alpha == pytest.approx(4 * math.pi * 0.02 * 50 * 19 / 24, rel=1e-3)
    t = 2 * math.log(100) / s.damping_alpha
    assert cycle_limit(s, 10.0) == 1 + math.ceil(10.0 * t) == 11
    assert cycle_limit(s, 0.5) == MIN_CYCLE_LIMIT
    assert cycle_limit(s.with_damping(0.0), 5.0) == MAX_CYCLE_LIMIT
    assert cycle_limit(load_spring(), 13.0) == MAX_CYCLE_LIMIT  # the default damping: 40 cycles, clipped
