"""Rail synthesis: the FFT (chunked chirp-z) method against the direct sum, and whole `leafspring track` runs.

    python benchmarks/bench_track.py [--repeats 5] [--process-repeats 3] [--out benchmarks/results/track.md]

Measured in one run, on this machine:

* in this process, the stored samples of a class-4 rail (r, r', r'' every 0.05 m,
  ``RandomTrack.evaluate_grid``) by both methods side by side: medians of ``--repeats`` (the direct sum
  only up to ``--direct-max-km``, where it is still affordable), their ratio, and the FFT alone up to
  200 km; the first, compiling calls are not counted;
* equality: for every class at 1 km and 5 km, max |FFT - direct| / RMS(direct) of r, r' and r'';
* whole processes (run first, while this process is small): ``leafspring track --length L`` (class 4, FFT; imports, synthesis, track.csv,
  track.json and the two plots) in a subprocess, medians of ``--process-repeats``; wall time and the
  child's CPU time (user + system, from os.wait4) and peak memory.

Goals: 100 km class 4 in < 3 s whole process; cost per km flat from 1 to 200 km.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("track.md",)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _table import command, emit  # noqa: E402

from leafspring.vehicle import track as T  # noqa: E402


def _grid(tr, method):
    n = int(np.ceil(tr.length / T.GRID_SPACING)) + 3
    return tr.evaluate_grid(-T.GRID_SPACING, T.GRID_SPACING, n, method=method)


def _timed(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _process(length_m, repeats):
    """Median wall [s], CPU [s] and max peak RSS [MB] of `leafspring track --length L` in a fresh process."""
    walls, cpus, rss = [], [], []
    with tempfile.TemporaryDirectory(prefix="bench_track_") as tmp:
        for i in range(repeats):
            t0 = time.perf_counter()
            proc = subprocess.Popen([sys.executable, "-m", "leafspring.cli", "track", "--track-class", "4",
                                     "--length", str(length_m), "--out", os.path.join(tmp, f"t{i}")],
                                    stdout=subprocess.DEVNULL, close_fds=False)   # posix_spawn: the child's
            #                                      peak memory does not start from a copy of this process
            _, status, ru = os.wait4(proc.pid, 0)
            walls.append(time.perf_counter() - t0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            if proc.returncode:
                raise SystemExit(f"leafspring track --length {length_m} failed ({proc.returncode})")
            cpus.append(ru.ru_utime + ru.ru_stime)
            rss.append(ru.ru_maxrss / 1024)
    return statistics.median(walls), statistics.median(cpus), max(rss)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--process-repeats", type=int, default=3)
    ap.add_argument("--direct-max-km", type=float, default=5.0)
    ap.add_argument("--out", default="benchmarks/results/track.md")
    args = ap.parse_args(argv)
    cmd = command()

    proc_rows = []
    for km in (1, 10, 50, 100, 200):
        wall, cpu, rss = _process(1000.0 * km, args.process_repeats)
        proc_rows.append((km, wall, cpu, rss))
        print(f"process {km} km: {wall:.2f} s wall, {cpu:.2f} s CPU, {rss:.0f} MB", flush=True)

    warm = T.random_track(4, 200.0, 0)
    _grid(warm, "fft"), _grid(warm, "direct")                     # compile / load the kernels

    rows = []
    for km in (1, 2, 5, 10, 20, 50, 100, 200):
        tr = T.random_track(4, 1000.0 * km, 0)
        t_fft = _timed(lambda: _grid(tr, "fft"), args.repeats)
        t_dir = _timed(lambda: _grid(tr, "direct"), max(1, args.repeats // 2)) if km <= args.direct_max_km else None
        rows.append((km, tr.amplitudes.size, t_fft, t_dir))
        print(f"{km} km: fft {t_fft:.3f} s, direct {t_dir}", flush=True)

    eq = []
    for km in (1, 5):
        for c in range(1, 7):
            tr = T.random_track(c, 1000.0 * km, 0)
            a, b = _grid(tr, "fft"), _grid(tr, "direct")
            eq.append((km, c, [float(np.max(np.abs(u - v)) / np.sqrt(np.mean(v**2))) for u, v in zip(a, b)]))
    print("equality done", flush=True)

    lines = [
        "# Rail synthesis: FFT (chunked chirp-z) against the direct sum; whole `leafspring track` runs",
        "",
        f"`{cmd}` on {platform.node()} ({os.cpu_count()} cores, Python {platform.python_version()}), "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {os.getloadavg()[0]:.1f} at the end "
        "(the machine is shared: wall times rise with the load, CPU times much less).",
        "",
        f"## In-process: r, r', r'' every 0.05 m, class 4 (medians of {args.repeats} runs; direct: "
        f"{max(1, args.repeats // 2)})",
        "",
        "| length [km] | lines N | samples | FFT [s] | FFT per km [ms] | direct [s] | direct / FFT |",
        "|---|---|---|---|---|---|---|",
    ]
    for km, nl, tf, td in rows:
        lines.append(f"| {km} | {nl} | {int(1000 * km / T.GRID_SPACING) + 3} | {tf:.3f} | {1e3 * tf / km:.1f} | "
                     + (f"{td:.2f} | {td / tf:.0f}x |" if td is not None else "not run (O(n N)) | |"))
    lines += ["", "## Equality: max |FFT - direct| / RMS(direct) on the stored grid (seed 0)", "",
              "| length [km] | class | r | r' | r'' |", "|---|---|---|---|---|"]
    for km, c, e in eq:
        lines.append(f"| {km} | {c} | {e[0]:.1e} | {e[1]:.1e} | {e[2]:.1e} |")
    worst = max(max(e) for *_, e in eq)
    lines += ["", f"Worst over all: {worst:.1e} (goal < 1e-9).", "",
              f"## Whole process: `leafspring track --track-class 4 --length L --out DIR` (FFT; medians of "
              f"{args.process_repeats} runs)", "",
              "| length [km] | wall [s] | CPU [s] | peak memory [MB] | CPU above the 1 km run, per km [ms] "
              "| wall above the 1 km run, per km [ms] |",
              "|---|---|---|---|---|---|"]
    base_w, base_c = proc_rows[0][1], proc_rows[0][2]
    for km, wall, cpu, rss in proc_rows:
        per_c = f"{1e3 * (cpu - base_c) / (km - 1):.1f}" if km > 1 else "-"
        per_w = f"{1e3 * (wall - base_w) / (km - 1):.1f}" if km > 1 else "-"
        lines.append(f"| {km} | {wall:.2f} | {cpu:.2f} | {rss:.0f} | {per_c} | {per_w} |")
    lines += ["", "The 1 km run is the fixed cost (Python, numpy/scipy/numba/matplotlib imports, kernel loading, "
              "the two figures); the length-dependent rest is the synthesis, track.csv (20 000 rows a km) and "
              "the plot's envelope.", ""]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
