"""Test helper: run a sweep script in its own process, to its end or SIGKILLed mid-run."""
import os
import signal
import subprocess
import sys
import time


def kill_sweep_after(script, out_dir, n_points, timeout=300.0):
    """Run ``script`` (``python -c``, argv[1] = out_dir); SIGKILL it and its workers once ``n_points``
    point files exist. Returns {file name: bytes} of the point files written before the kill."""
    proc = subprocess.Popen([sys.executable, "-c", script, str(out_dir)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    points = out_dir / "points"
    deadline = time.monotonic() + timeout
    try:
        while len(list(points.glob("A*.json"))) < n_points:
            assert proc.poll() is None, f"sweep ended early: {proc.stderr.read().decode()}"
            assert time.monotonic() < deadline, f"fewer than {n_points} points written in {timeout} s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker processes, mid-run
        proc.wait()
        proc.stderr.close()
    return {p.name: p.read_bytes() for p in points.glob("A*.json")}


def run_sweep_script(script, out_dir, timeout=300.0):
    """Run ``script`` (``python -c``, argv[1] = out_dir) to its end in a process of its own."""
    proc = subprocess.run([sys.executable, "-c", script, str(out_dir)], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, timeout=timeout)
    assert proc.returncode == 0, f"sweep failed: {proc.stderr.decode()}"
