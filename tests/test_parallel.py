"""leafspring.parallel: results and errors come back, and no worker outlives its parent -- for the
helper itself and for every fan-out command (sweep, diagnose, ride-study) killed with SIGKILL."""
import os
import signal
import subprocess
import sys
import time
from contextlib import closing
from pathlib import Path

import pytest

from leafspring.parallel import WorkerError, map_unordered

LEAFSPRING = [sys.executable, "-c", "import sys; from leafspring.cli import main; sys.exit(main())"]


def _square(x, delay=0.0):
    time.sleep(delay)
    if x == 3:
        raise ValueError("three")
    if x == 5:
        os._exit(7)  # a worker dying mid-task
    return x * x


def _count_up(n, fail_at=None):
    for k in range(n):
        if k == fail_at:
            raise ValueError(f"stopped at {k}")
        yield k * 10


@pytest.mark.parametrize("workers", [1, 2])
def test_generator_tasks_report_each_item_as_it_comes(workers):
    """A task that yields (a sweep's chain of points) reports every item (the executor's callback once per
    item), and an exception once, after the items before it."""
    from leafspring.executor import run_tasks

    got = []
    run_tasks([(n, _count_up, (n, fail), None) for n, fail in ((3, None), (4, 2))],
              lambda item, outcome: got.append((item, _value_or_error(outcome))), workers=workers)
    assert sorted(got, key=repr) == sorted([(3, 0), (3, 10), (3, 20), (4, 0), (4, 10), (4, "stopped at 2")],
                                           key=repr)


def _value_or_error(outcome):
    try:
        return outcome()
    except ValueError as exc:
        return str(exc)


def test_results_errors_and_dead_workers_come_back():
    got = {}
    with closing(map_unordered(_square, [(i, 0.05) for i in range(8)], 2)) as outcomes:
        for o in outcomes:
            got[o.index] = o
    assert sorted(got) == list(range(8))
    assert [got[i].result() for i in (0, 1, 2, 4, 6, 7)] == [0, 1, 4, 16, 36, 49]
    with pytest.raises(ValueError, match="three"):
        got[3].result()
    with pytest.raises(WorkerError, match="exit code 7"):
        got[5].result()


def test_one_worker_runs_in_this_process():
    assert [o.result() for o in map_unordered(_square, [(2,), (4,)], 1)] == [4, 16]


def _session(sid: int) -> list[int]:
    """Pids of the live (non-zombie) processes of session ``sid``."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[3]) == sid and fields[0] != "Z":
            pids.append(int(d.name))
    return pids


def _workers(sid: int) -> list[int]:
    out = []
    for pid in _session(sid):
        try:
            if b"leafspring.parallel" in Path(f"/proc/{pid}/cmdline").read_bytes():
                out.append(pid)
        except OSError:
            pass
    return out


def _kill_parent_and_check(argv, n_workers=2, cwd=None, timeout=120.0):
    """Start ``argv`` in a new session, wait for ``n_workers`` workers, SIGKILL the parent only and
    assert that every process of the session is gone within a few seconds."""
    proc = subprocess.Popen(argv, start_new_session=True, cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + timeout
        while len(_workers(proc.pid)) < n_workers:
            if proc.poll() is not None:
                pytest.fail(f"ended before its workers started: {proc.stderr.read().decode()[-2000:]}")
            assert time.monotonic() < deadline, "workers did not start"
            time.sleep(0.1)
        time.sleep(0.5)  # let them get busy
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 10.0
        while _session(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _session(proc.pid)
        err = proc.stderr.read().decode()
    finally:
        for pid in _session(proc.pid):  # never leave anything behind, even when failing
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        proc.stderr.close()
    assert not left, f"processes outlived their SIGKILLed parent: {left}"
    assert "leaked semaphore" not in err and "Traceback" not in err, err


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")


@needs_proc
def test_helper_workers_die_with_their_parent():
    script = ("import time\nfrom leafspring.parallel import map_unordered\n"
              "for o in map_unordered(time.sleep, [(30,)] * 4, 2):\n    pass\n")
    _kill_parent_and_check([sys.executable, "-c", script])


@needs_proc
def test_sweep_workers_die_with_it(tmp_path):
    _kill_parent_and_check(LEAFSPRING + ["sweep", "--amplitudes", "0.005", "0.01", "--frequencies", "2", "4",
                                         "--element-size", "0.04", "--workers", "2", "--out", str(tmp_path / "s")])


@needs_proc
def test_ride_study_workers_die_with_it(tmp_path):
    _kill_parent_and_check(LEAFSPRING + ["ride-study", "--classes", "1", "2", "--speeds", "10", "20",
                                         "--workers", "2", "--out", str(tmp_path / "r")])


@needs_proc
def test_diagnose_workers_die_with_it(tmp_path):
    from leafspring.cli import main

    camp = tmp_path / "camp"
    assert main(["make-campaign", "--effect", "none", "--model", "surrogate", "--grid", "small",
                 "--out", str(camp)]) == 0
    # a fresh FE cache: diagnose must first run FE records on its workers
    _kill_parent_and_check(LEAFSPRING + ["diagnose", str(camp), "--model", "fe", "--element-size", "0.04",
                                         "--workers", "2", "--cache", str(tmp_path / "cache"),
                                         "--out", str(tmp_path / "rep")])
