"""Real-time factor of the ride simulation, linear and nonlinear (goal: nonlinear >= 1000x on one core).

    python benchmarks/bench_ride.py [--repeats 7] [--out benchmarks/results/ride.md]

Per case: one warm-up (numba compile / cache load), then the median over ``--repeats`` runs of
(a) the integration kernel alone (RK4 + in-kernel STFT tracker + surface look-ups) and
(b) the whole ``simulate()`` call (rail sampling, kernel, outputs). Real-time factor =
simulated time / wall time. The nonlinear case uses the hand-made surfaces of
``leafspring.vehicle.examples.example_surfaces`` (a real sweep's grid changes nothing in the
cost: the look-up is bilinear on any grid). Single-threaded (the kernel is serial).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("ride.md",)

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--length", type=float, default=1000.0)
    ap.add_argument("--out", default=None, help="also write the table here (markdown)")
    args = ap.parse_args(argv)

    from leafspring.fem.surfaces import load
    from leafspring.io import atomic_write
    from leafspring.vehicle.examples import example_surfaces
    from leafspring.vehicle.ride import RideConfig, simulate
    from leafspring.vehicle.track import random_track

    tmp = tempfile.mkdtemp(prefix="bench_ride_")
    example_surfaces(os.path.join(tmp, "surfaces.csv"))
    surf = load(tmp)
    track = random_track(4, args.length, seed=0)
    track.slope(0.0)                                  # build the rail samples once (not part of a ride)
    rows = []
    cases = [(v, m, 1e-3) for v in (10.0, 30.0) for m in ("linear", "nonlinear")]
    cases += [(30.0, m, 2e-3) for m in ("linear", "nonlinear")]   # headroom: dt = 2 ms still errs < 3e-4
    for speed, mode, dt in cases:
        if True:
            cfg = RideConfig(speed=speed, mode=mode, dt=dt)
            simulate(track, cfg, surf)                # warm-up
            kern, total, kcpu, tcpu = [], [], [], []
            for _ in range(args.repeats):
                r = simulate(track, cfg, surf)
                kern.append(r.summary["kernel_wall_time_s"])
                total.append(r.summary["wall_time_s"])
                kcpu.append(r.summary["kernel_cpu_time_s"])
                tcpu.append(r.summary["cpu_time_s"])
            T = r.summary["duration_s"]
            med = statistics.median
            rows.append((mode, speed, dt, T, r.summary["n_steps"], med(kern), med(total), med(kcpu), med(tcpu)))
    lines = [
        f"# Ride simulation real-time factor (class 4, {args.length:g} m track, RK4, tracker: 2 s Hann "
        f"window, 0.2 s hop, 50 Hz), medians of {args.repeats} runs, one core",
        "",
        "RTF = simulated time / time; 'CPU' is this thread's CPU time (robust to other load on a shared",
        "machine), 'wall' the elapsed time.",
        "",
        "| mode | V [m/s] | dt [ms] | simulated [s] | steps | kernel CPU [ms] | kernel RTF (CPU) | kernel RTF (wall) "
        "| simulate() CPU [ms] | simulate() RTF (CPU) | simulate() RTF (wall) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for mode, v, dt, T, n, k, t, kc, tc in rows:
        lines.append(f"| {mode} | {v:g} | {1e3 * dt:g} | {T:.1f} | {n} | {1e3 * kc:.1f} | {T / kc:.0f}x | {T / k:.0f}x "
                     f"| {1e3 * tc:.1f} | {T / tc:.0f}x | {T / t:.0f}x |")
    lines += ["", f"Written by `{' '.join(['python', *sys.argv])}`."]
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if args.out:
        with atomic_write(args.out) as fh:
            fh.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
