"""A line-scale ride as a user runs it: `leafspring ride` over 100 km, nonlinear with surfaces, whole process.

    python benchmarks/bench_ride_line.py [--length 100000] [--speed 30] [--repeats 3] \\
        [--out benchmarks/results/ride_line.md]
    python benchmarks/bench_ride_line.py --element [FILE] [--out benchmarks/results/ride_line_element.md]

Each run is ``leafspring ride --surfaces DIR --track-class 4 --speed V --length L --out OUT`` in a fresh
process with default options (50 Hz output): the nonlinear ride and its linear companion, the rail
synthesis, imports, kernel loading, the CSVs, summary and plots all included. Measured per run: wall
time, the child's CPU time (user + system) and peak memory (os.wait4's rusage), and the size of OUT.
Real-time factor = simulated time of the ride (summary.json ``duration_s``) / time; the process
simulates it twice (nonlinear + linear companion). The surfaces are the hand-made leaf-spring-like
``leafspring.vehicle.examples.example_surfaces`` (what the tests use; the cost of the look-up does not
depend on the grid). Goals: whole process >= 300x real time, peak memory < 2 GB, outputs < 50 MB.

``--element``: ``leafspring ride --element FILE`` (every spring the hysteretic element; default FILE the reference
spring's, ``leafspring/data/reference-element.toml``; one simulation, no companion) beside the surface ride as
above, runs alternating, into ``ride_line_element.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("ride_line.md", "ride_line_element.md")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _table import command, emit  # noqa: E402


MEASURES = ("wall", "cpu", "rss", "size", "ride_rtf", "kernel_rtf")


def run_once(argv_ride, out: Path) -> dict:
    """One `leafspring ARGV --out OUT` in a fresh process: wall, CPU, peak memory, output size, its summary."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "leafspring.cli", *argv_ride, "--out", str(out)],
                            stdout=subprocess.DEVNULL, close_fds=False)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status):
        raise SystemExit(f"leafspring {' '.join(argv_ride)} failed")
    s = json.loads((out / "summary.json").read_text())
    size = sum(p.stat().st_size for p in out.iterdir())
    return dict(wall=wall, cpu=ru.ru_utime + ru.ru_stime, rss=ru.ru_maxrss / 1024, size=size / 1e6,
                T=s["duration_s"], files={p.name: p.stat().st_size for p in out.iterdir()},
                ride_rtf=s["real_time_factor"], kernel_rtf=s["kernel_real_time_factor"], s=s)


def side_by_side(args, cmd):
    """--element: the surface ride (the baseline) and the element ride, alternately, each ``repeats`` times."""
    from leafspring.vehicle.examples import example_surfaces

    runs = {"surfaces": [], "element": []}
    with tempfile.TemporaryDirectory(prefix="bench_ride_line_") as tmp:
        tmp = Path(tmp)
        example_surfaces(tmp / "surfaces" / "surfaces.csv")
        common = ["--track-class", "4", "--speed", f"{args.speed:g}", "--length", f"{args.length:g}"]
        for i in range(args.repeats):
            for mode, springs in (("surfaces", ["--surfaces", str(tmp / "surfaces")]),
                                  ("element", ["--element", args.element])):
                r = run_once(["ride", *springs, *common], tmp / f"{mode}{i}")
                runs[mode].append(r)
                print(f"run {i} {mode}: {r['wall']:.1f} s wall, {r['cpu']:.1f} s CPU, {r['rss']:.0f} MB, "
                      f"{r['size']:.1f} MB out", flush=True)
    med = {m: {k: statistics.median(r[k] for r in rs) for k in MEASURES} for m, rs in runs.items()}
    T = runs["element"][0]["T"]
    s, e = runs["surfaces"][0]["s"], runs["element"][0]["s"]
    ms, me = med["surfaces"], med["element"]
    lines = [
        f"# Line-scale ride: `leafspring ride` over {args.length / 1000:g} km, class 4, {args.speed:g} m/s, whole "
        "process: the element ride beside the surface ride",
        "",
        f"`{cmd}` on {platform.node()} ({os.cpu_count()} cores, Python {platform.python_version()}), "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {os.getloadavg()[0]:.1f} at the end "
        "(a shared machine: under load the wall time exceeds the CPU time, so CPU is the figure to compare).",
        "",
        f"Simulated: {T:.0f} s of ride ({e['n_steps']} RK4 steps of {1e3 * e['dt_s']:g} ms); the surface ride "
        "(`--surfaces`, the hand-made `example_surfaces`) runs twice (nonlinear + linear companion), the element "
        f"ride (`--element {Path(args.element).name}`) once; output {e['output_rate_Hz']:g} Hz. Runs alternate; "
        f"medians of {args.repeats} each.",
        "",
        "| measurement | surface ride | element ride | goal (element) |",
        "|---|---|---|---|",
        f"| whole process, wall | {ms['wall']:.1f} s = {T / ms['wall']:.0f}x | {me['wall']:.1f} s = "
        f"{T / me['wall']:.0f}x real time | >= 300x |",
        f"| whole process, CPU (user + system) | {ms['cpu']:.1f} s = {T / ms['cpu']:.0f}x | {me['cpu']:.1f} s = "
        f"{T / me['cpu']:.0f}x real time | |",
        f"| peak memory (max RSS) | {ms['rss']:.0f} MB | {me['rss']:.0f} MB | < 2048 MB |",
        f"| outputs (folder) | {ms['size']:.1f} MB | {me['size']:.1f} MB | < 50 MB |",
        f"| `simulate()` / `simulate_element()` alone (its summary, wall) | {ms['ride_rtf']:.0f}x | "
        f"{me['ride_rtf']:.0f}x real time | |",
        f"| its kernel (wall) | {ms['kernel_rtf']:.0f}x | {me['kernel_rtf']:.0f}x real time | |",
        "",
        "Files of one element run: " + ", ".join(f"{k} {v / 1e6:.2f} MB" for k, v in
                                                sorted(runs["element"][0]["files"].items())),
        "",
        f"Element ride: body RMS {e['body_accel_rms_m_per_s2']:.3f} m/s^2, max {e['body_accel_max_m_per_s2']:.3f} "
        f"m/s^2, Sperling Wz {e['sperling_wz']:.3f}, spring-force RMS {e['spring_force_rms_mean_N']:.0f} N; surface "
        f"ride: body RMS {s['body_accel_rms_m_per_s2']:.3f}, max {s['body_accel_max_m_per_s2']:.3f}, Wz "
        f"{s['sperling_wz']:.3f} (hand-made surfaces, not this spring's).",
        "",
    ]
    emit(lines, args.out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--length", type=float, default=100_000.0)
    ap.add_argument("--speed", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=None, help="default benchmarks/results/ride_line.md (--element: "
                                                  "ride_line_element.md)")
    ap.add_argument("--element", nargs="?", const=str(Path(__file__).resolve().parents[1] / "leafspring" / "data"
                                                      / "reference-element.toml"), default=None, metavar="FILE")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = "benchmarks/results/ride_line_element.md" if args.element else "benchmarks/results/ride_line.md"
    cmd = command()

    from leafspring.vehicle.examples import example_surfaces

    if args.element:
        return side_by_side(args, cmd)
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_ride_line_") as tmp:
        tmp = Path(tmp)
        example_surfaces(tmp / "surfaces" / "surfaces.csv")
        for i in range(args.repeats):
            argv_ride = ["ride", "--surfaces", str(tmp / "surfaces"), "--track-class", "4", "--speed",
                         f"{args.speed:g}", "--length", f"{args.length:g}"]
            runs.append(run_once(argv_ride, tmp / f"ride{i}"))
            print(f"run {i}: {runs[-1]['wall']:.1f} s wall, {runs[-1]['cpu']:.1f} s CPU, {runs[-1]['rss']:.0f} MB, "
                  f"{runs[-1]['size']:.1f} MB out", flush=True)
    med = {k: statistics.median(r[k] for r in runs) for k in ("wall", "cpu", "rss", "size", "ride_rtf", "kernel_rtf")}
    T = runs[0]["T"]
    s = runs[0]["s"]
    lines = [
        f"# Line-scale ride: `leafspring ride` over {args.length / 1000:g} km, class 4, nonlinear, "
        f"{args.speed:g} m/s, whole process",
        "",
        f"`{cmd}` on {platform.node()} ({os.cpu_count()} cores, Python {platform.python_version()}), "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {os.getloadavg()[0]:.1f} at the end "
        "(a shared machine: under load the wall time exceeds the CPU time).",
        "",
        f"Simulated: {T:.0f} s of ride ({s['n_steps']} RK4 steps of {1e3 * s['dt_s']:g} ms), run twice (nonlinear "
        f"+ linear companion); output {s['output_rate_Hz']:g} Hz. Medians of {args.repeats} runs.",
        "",
        "| measurement | value | goal |",
        "|---|---|---|",
        f"| whole process, wall | {med['wall']:.1f} s = {T / med['wall']:.0f}x real time | >= 300x |",
        f"| whole process, CPU (user + system) | {med['cpu']:.1f} s = {T / med['cpu']:.0f}x real time | |",
        f"| peak memory (max RSS) | {med['rss']:.0f} MB | < 2048 MB |",
        f"| outputs (folder) | {med['size']:.1f} MB | < 50 MB |",
        f"| nonlinear `simulate()` alone (its summary) | {med['ride_rtf']:.0f}x real time | |",
        f"| its RK4 + tracker kernel | {med['kernel_rtf']:.0f}x real time | |",
        "",
        "Files of one run: " + ", ".join(f"{k} {v / 1e6:.2f} MB" for k, v in sorted(runs[0]["files"].items())),
        "",
        f"Ride: body RMS {s['body_accel_rms_m_per_s2']:.3f} m/s^2, max {s['body_accel_max_m_per_s2']:.3f} m/s^2, "
        f"Sperling Wz {s['sperling_wz']:.3f}; tracker outside the surfaces' grid "
        f"{100 * s['tracker_outside_grid_fraction']:.0f} % of the updates.",
        "",
    ]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
