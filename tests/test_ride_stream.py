"""vehicle/ride.py streaming: results unchanged against the previous (whole-array) implementation, chunk
invariance, decimated output = the full-rate series subsampled, band spectrum, CLI errors, ride-study on
worker processes, worker pools dying with their parent.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from leafspring.vehicle import track as T
from leafspring.vehicle.examples import example_surfaces
from leafspring.vehicle.ride import RideConfig, RideDiverged, simulate

# Summaries of three rides (class 3, 400 m, seed 5, rail by the direct sum, 25 m/s, example surfaces) from the
# implementation before streaming (commit 7f35759: whole-ride arrays, one kernel call, rfft of the record).
PREVIOUS = {
    "linear": dict(sperling_wz=2.395935355286231, sperling_wz_rms_form=2.712591805684773,
                   body_accel_rms_m_per_s2=0.2924216932521722, body_accel_max_m_per_s2=0.7841797433957408,
                   bogie1_accel_max_m_per_s2=0.9459291314228635, bogie2_accel_max_m_per_s2=0.900701987412304,
                   body_pivot_accel_max_m_per_s2=1.0363210550721444, deflection_max_m=0.0032708282881047687,
                   k1_mean_N_per_m=2641137.375767858, c1_mean_N_s_per_m=18738.60946792857,
                   tracker_outside_grid_fraction=0.0, fixed_point_iterations=0,
                   update_amp_nansum=0.0, update_freq_nansum=0.0, k1_at_updates_sum=824034861.2395715, n=15505),
    "nonlinear": dict(sperling_wz=2.346798602361164, sperling_wz_rms_form=2.6736870847065353,
                      body_accel_rms_m_per_s2=0.27521406767709494, body_accel_max_m_per_s2=0.8218865995952321,
                      bogie1_accel_max_m_per_s2=0.9459291314228635, bogie2_accel_max_m_per_s2=0.9773265835529543,
                      body_pivot_accel_max_m_per_s2=1.1201290098552674, deflection_max_m=0.002971780046231835,
                      k1_mean_N_per_m=2992413.681743548, c1_mean_N_s_per_m=17859.7050894516,
                      tracker_outside_grid_fraction=0.09191176470588236, fixed_point_iterations=0,
                      update_amp_nansum=0.2661075072408332, update_freq_nansum=754.1594768013113,
                      k1_at_updates_sum=933914272.14676, n=15505),
    "nonlinear_fp": dict(sperling_wz=2.350439631174968, sperling_wz_rms_form=2.673050841192157,
                         body_accel_rms_m_per_s2=0.27556836274811414, body_accel_max_m_per_s2=0.8059510185737102,
                         bogie1_accel_max_m_per_s2=0.8926727157892113, bogie2_accel_max_m_per_s2=1.0425364262413657,
                         body_pivot_accel_max_m_per_s2=1.1390879046649562, deflection_max_m=0.0033736260098733446,
                         k1_mean_N_per_m=3028520.9626367455, c1_mean_N_s_per_m=17772.21702873546,
                         tracker_outside_grid_fraction=0.13970588235294118, fixed_point_iterations=5,
                         update_amp_nansum=0.2650712463340542, update_freq_nansum=751.7722020781328,
                         k1_at_updates_sum=945111139.9517405, n=15505),
}
TIMING = ("fixed_point_rms_change", "wall_time_s", "real_time_factor", "cpu_time_s", "kernel_wall_time_s", "kernel_cpu_time_s",
          "kernel_real_time_factor")


@pytest.fixture(scope="module")
def surf(tmp_path_factory):
    from leafspring.fem.surfaces import load

    d = tmp_path_factory.mktemp("ex")
    example_surfaces(d / "surfaces.csv")
    return load(d)


# The summaries above were recorded on one machine; another CPU (FMA contraction, vector width, numpy's
# SIMD sin/exp, libm) gives results that differ in the last bits (seen: 1-2 ulp in Sperling Wz and body
# RMS). So they are compared with a relative tolerance, REL_PREVIOUS: the ride is 15505 RK4 steps of a
# stable, damped linear system, whose round-off grows at most like n * eps * (a modest amplification) ~ 1e-11;
# the tracker's discrete choices (its spectral peak bin, the grid cell) sit far from ties on this track, a
# flip would move the lookups by percent, and the previous implementation differed from this one in the
# order of its sums (whole-array FFT against a streaming window). 1e-9 is 1e3 above the round-off and
# 1e6 below any real change of the tracker or of the integration. Counts stay exact.
REL_PREVIOUS = 1e-9
COUNTS = ("n", "fixed_point_iterations")


@pytest.mark.parametrize("case", list(PREVIOUS))
def test_tracker_and_sperling_unchanged_against_the_previous_implementation(case, surf):
    tr = T.random_track(3, 400.0, 5, method="direct")
    cfg = RideConfig(speed=25.0, mode="linear" if case == "linear" else "nonlinear", fixed_point=case.endswith("fp"))
    r = simulate(tr, cfg, surf, chunk_steps=4000)          # several chunks
    ref = PREVIOUS[case]
    s = r.summary
    got = {}
    for key in ref:
        if key == "n":
            got[key] = r.t.size
        elif key == "update_amp_nansum":
            got[key] = float(np.nansum(r.update_amp))
        elif key == "update_freq_nansum":
            got[key] = float(np.nansum(r.update_freq))
        elif key == "k1_at_updates_sum":
            got[key] = float(r.k1[np.round(r.update_t / cfg.dt).astype(int)].sum())
        else:
            got[key] = s[key]
    for key, value in ref.items():
        if key in COUNTS:
            assert got[key] == value, key
        else:
            assert got[key] == pytest.approx(value, rel=REL_PREVIOUS, abs=0.0), key


def test_chunks_do_not_change_a_bit(surf):
    tr = T.random_track(2, 300.0, 1)
    cfg = RideConfig(speed=30.0, mode="nonlinear")
    a = simulate(tr, cfg, surf, chunk_steps=10**9)
    for chunk in (1, 777, 2000):
        b = simulate(tr, cfg, surf, chunk_steps=chunk)
        assert np.array_equal(a.x, b.x) and np.array_equal(a.k1, b.k1)
        assert np.array_equal(a.update_amp, b.update_amp, equal_nan=True)
        for k in a.outputs:
            assert np.array_equal(a.outputs[k], b.outputs[k])
        assert {k: v for k, v in a.summary.items() if k not in TIMING} == \
            {k: v for k, v in b.summary.items() if k not in TIMING}


@pytest.mark.parametrize("rate", [100.0, 50.0, 40.0, 1000.0])
def test_decimated_output_is_the_full_rate_series_subsampled(rate, surf):
    tr = T.random_track(1, 250.0, 3)
    full = simulate(tr, RideConfig(speed=20.0, mode="nonlinear"), surf, chunk_steps=3000)
    dec = simulate(tr, RideConfig(speed=20.0, mode="nonlinear", output_rate=rate), surf, chunk_steps=3000)
    stride = int(round(1000.0 / rate))
    n = full.t.size
    assert dec.t.size == (n - 1) // stride + 1
    assert np.array_equal(dec.t, full.t[::stride])
    for a, b in ((dec.x, full.x), (dec.k1, full.k1), (dec.c1, full.c1), (dec.rail, full.rail)):
        assert np.array_equal(a, b[::stride])
    for k in full.outputs:
        assert np.array_equal(dec.outputs[k], full.outputs[k][::stride])
    assert np.array_equal(dec.update_amp, full.update_amp, equal_nan=True)
    assert np.array_equal(dec.tracker_samples, full.tracker_samples)
    same = {k: v for k, v in full.summary.items() if k not in TIMING + ("output_rate_Hz", "output_samples")}
    assert same == {k: dec.summary[k] for k in same}
    assert dec.summary["output_rate_Hz"] == pytest.approx(rate)


def test_output_rate_checks():
    for bad, match in ((-5.0, "positive"), (0.0, "positive"), (2000.0, "above the integration rate"),
                       (300.0, "must divide")):
        with pytest.raises(ValueError, match=match):
            RideConfig(output_rate=bad)


def test_band_spectrum_equals_rfft():
    from leafspring.vehicle import comfort as R

    a = np.random.default_rng(4).standard_normal(200_003) + np.sin(0.02 * np.arange(200_003))
    ref = R._spectrum(a, 1e-3)
    old = R.SPECTRUM_RFFT_MAX
    try:
        R.SPECTRUM_RFFT_MAX = 1000
        new = R._spectrum(a, 1e-3)
    finally:
        R.SPECTRUM_RFFT_MAX = old
    assert np.array_equal(ref[0], new[0])
    assert np.max(np.abs(ref[1] - new[1])) < 1e-12 * np.max(ref[1])
    assert R.sperling_wz(a, 1e-3, _spec=new) == pytest.approx(R.sperling_wz(a, 1e-3, _spec=ref), rel=1e-12)


def test_divergence_is_an_error_naming_dt():
    tr = T.random_track(1, 200.0, 0)
    with pytest.raises(RideDiverged, match="smaller --dt"):
        simulate(tr, RideConfig(speed=30.0, c1=2e6))


# ------------------------------------------------------------------------------------------
# CLI
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, option", [
    (["--output-rate", "-5"], "--output-rate"),
    (["--output-rate", "0"], "--output-rate"),
    (["--output-rate", "5000"], "--output-rate"),
    (["--output-rate", "300"], "--output-rate"),
    (["--speed", "-1"], "--speed"),
    (["--dt", "0"], "--dt"),
    (["--length", "-10"], "--length"),
    (["--output-rate", "nan"], "--output-rate"),
])
def test_ride_bad_options_are_one_line_errors(argv, option, tmp_path, capsys):
    from leafspring.cli import main

    assert main(["ride", "--length", "200", "--out", str(tmp_path / "r")] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "r").exists()


def test_ride_cli_output_rate_full_rate_and_sizes(tmp_path):
    from leafspring.cli import main

    assert main(["ride", "--length", "200", "--speed", "20", "--out", str(tmp_path / "d")]) == 0
    assert main(["ride", "--length", "200", "--speed", "20", "--full-rate", "--out", str(tmp_path / "f")]) == 0
    d = (tmp_path / "d" / "ride.csv").read_text().splitlines()
    f = (tmp_path / "f" / "ride.csv").read_text().splitlines()
    assert d[0] == f[0]
    assert len(d) - 1 == (len(f) - 2) // 20 + 1                    # default 50 Hz at dt = 1 ms
    assert d[1:] == f[1::20]
    s = json.loads((tmp_path / "d" / "summary.json").read_text())
    sf = json.loads((tmp_path / "f" / "summary.json").read_text())
    assert s["output_rate_Hz"] == 50.0 and sf["output_rate_Hz"] == 1000.0
    assert s["sperling_wz"] == sf["sperling_wz"]
    k = (tmp_path / "d" / "k1c1.csv").read_text().splitlines()
    assert len(k) - 1 == int(s["n_steps"]) // 200 + 1                # one row per update (0.2 s)
    with pytest.raises(SystemExit):
        main(["ride", "--full-rate", "--output-rate", "100", "--out", str(tmp_path / "x")])


def test_track_cli_class_constants(tmp_path):
    from leafspring.cli import main

    assert main(["track", "--track-class", "6", "--length", "200", "--class-constants", "fryba",
                 "--out", str(tmp_path / "t")]) == 0
    meta = json.loads((tmp_path / "t" / "track.json").read_text())
    assert meta["A_v"] == 0.98e-8 and meta["class_constants"] == "fryba"
    assert main(["track", "--length", "-1", "--out", str(tmp_path / "u")]) == 2


def assert_same_rows(rows, reference):
    """Study rows equal but for their timings, NaN equal to NaN (a linear ride tracks nothing: its tracked
    amplitude and frequency ranges are NaN)."""
    drop = ("wall_time_s", "real_time_factor")

    def same(a, b):
        return a == b or (isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b))

    assert len(rows) == len(reference)
    for r, ref in zip(rows, reference):
        assert r.keys() == ref.keys()
        assert all(same(r[k], ref[k]) for k in ref if k not in drop), (r, ref)


def test_ride_study_on_two_workers_equals_in_process(tmp_path):
    from leafspring.vehicle.study import run_study

    example_surfaces(tmp_path / "s" / "surfaces.csv")
    kw = dict(classes=(1, 6), speeds=(10.0, 30.0), length=120.0, surfaces=str(tmp_path / "s"))
    one = run_study(workers=1, **kw)
    two = run_study(workers=2, **kw)
    assert len(two) == 2 * 2 * 2
    assert_same_rows(two, one)


def test_local_workers_die_with_their_parent(tmp_path):
    """SIGKILL the parent alone (not its group): its spawn workers exit by themselves."""
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(os.path.dirname(__file__))!r})
        from leafspring.executor import run_tasks
        from test_ride_stream import _sleeper
        run_tasks([(i, _sleeper, ({str(tmp_path)!r}, i), None) for i in range(2)], lambda item, out: out(),
                  workers=2)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    try:
        while len(list(tmp_path.glob("pid*"))) < 2:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.1)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    pids = [int(p.read_text()) for p in tmp_path.glob("pid*")]
    deadline = time.monotonic() + 10
    alive = pids
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [p for p in pids if _alive(p)]
    for p in alive:                                    # clean up before failing
        os.kill(p, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived their parent"


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:                                               # a zombie (exited, not yet reaped) counts as dead
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _sleeper(folder, i):
    with open(os.path.join(folder, f"pid{i}"), "w") as fh:
        fh.write(str(os.getpid()))
    time.sleep(60)


def test_ride_study_on_a_dask_cluster_equals_in_process(tmp_path):
    distributed = pytest.importorskip("distributed")
    from leafspring.vehicle.study import run_study

    example_surfaces(tmp_path / "s" / "surfaces.csv")
    kw = dict(classes=(2,), speeds=(20.0,), length=120.0, surfaces=str(tmp_path / "s"))
    one = run_study(workers=1, **kw)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        dask_rows = run_study(scheduler=cl.scheduler_address, **kw)
    assert_same_rows(dask_rows, one)
    with pytest.raises(ValueError, match="not both"):
        run_study(workers=2, scheduler="tcp://127.0.0.1:1", **kw)
