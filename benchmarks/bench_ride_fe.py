"""The FE spring in the loop: exchange-step convergence, FE energy balance, and the wall time of a 60 s ride.

    nice -n 10 python benchmarks/bench_ride_fe.py [--part halving|timing|all] [--halving-duration 10]
        [--steps 2e-3 1e-3 5e-4] [--halving-class 4] [--halving-speed 20] [--out benchmarks/results/ride_fe.md]

halving: class 4 at 20 m/s, the reference spring (mu = 0.3, 20 mm elements), rides of ``--halving-duration`` s
with exchange steps h = 2, 1, 0.5 ms; body acceleration RMS, Sperling Wz, bogie RMS and spring-force RMS of each
and their change on halving h (goal: < 0.5 % in body RMS from 1 ms to 0.5 ms), the FE energy-balance error of
each spring (goal < 1 %).
timing: a 60 s ride at 20 m/s on class 4 (1.3 km of track), the default command
``leafspring ride --fe-spring --speed 20 --length 1300 --duration 60`` on all cores (2 processes); wall time
(goal < 10 min) and CPU time per process. The machine is shared: a wall time measured while other work runs
is an upper bound; the CPU time of the busiest process is what the ride costs on a free core per process.
Every ride's summary is kept in benchmarks/results/ride_fe_runs/ (small JSON); a rerun reuses them unless
``--fresh``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("ride_fe.md", "ride_fe_halving_*.md", "ride_fe_runs/")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

RUNS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "ride_fe_runs")
KEYS = ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz", "bogie_accel_rms_m_per_s2",
        "spring_force_rms_N")


def _ride(name, *, speed, duration, length, h, workers, fresh, track_class=4, stored_only=False, **config):
    from leafspring.io import write_json
    from leafspring.vehicle.fe.loop import FERideConfig, ride_fe
    from leafspring.vehicle.track import random_track

    path = os.path.join(RUNS, name + ".json")
    if os.path.exists(path) and not fresh:
        with open(path) as fh:
            return json.load(fh)
    if stored_only:
        return None
    os.makedirs(RUNS, exist_ok=True)
    track = random_track(track_class, length, 0)
    cfg = FERideConfig(speed=speed, dt=h, workers=workers, output_rate=None, **config)
    t0 = time.perf_counter()
    load0 = os.getloadavg()[0]
    def progress(done, total):
        if done % max(1, total // 20) < 100:
            print(f"{name}: {done}/{total} steps, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)

    res = ride_fe(track, cfg, duration=duration, progress=progress)
    s = dict(res["summary"])
    s.pop("fe_energies_J", None)
    s.update(bench_wall_s=time.perf_counter() - t0, load_start=load0, load_end=os.getloadavg()[0],
             track_class=track_class)
    write_json(path, s)
    return s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("halving", "timing", "schemes", "all"), nargs="+", default=["all"])
    ap.add_argument("--halving-duration", type=float, default=10.0)
    ap.add_argument("--halving-class", type=int, default=4, help="track class of the halving rides (default 4)")
    ap.add_argument("--halving-speed", type=float, default=20.0, help="speed of the halving rides [m/s] (default 20)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--steps", type=float, nargs="+", default=[2e-3, 1e-3, 5e-4],
                    help="exchange steps of the halving part [s] (rides not stored are run)")
    ap.add_argument("--fresh", action="store_true", help="rerun rides whose summaries are stored")
    ap.add_argument("--stored-only", action="store_true", help="tabulate the stored rides only, run none")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                                                  "ride_fe.md"))
    args = ap.parse_args(argv)
    from _table import emit

    lines = ["# The FE spring in the loop: exchange step, energy balance, wall time", "",
             f"{platform.machine()}, {os.cpu_count()} cores (shared with other work: wall times are upper bounds); "
             f"reference spring (mu = 0.3, 20 mm elements, half model), supports force channel, class 4 rail "
             f"(seed 0), 20 m/s (the halving rides: class {args.halving_class}, {args.halving_speed:g} m/s).", ""]
    args.part = set(args.part)
    if args.part & {"halving", "all"}:
        D, C, V = args.halving_duration, args.halving_class, args.halving_speed
        case = "" if (C, V) == (4, 20.0) else f"c{C}_v{V:g}_"  # the default case keeps its stored names
        rows = []
        for h in sorted(args.steps, reverse=True):
            s = _ride(f"halving_{case}{D:g}s_h{h * 1e3:g}ms", speed=V, duration=D, length=V * D + 60.0, h=h,
                      workers=args.workers, fresh=args.fresh, stored_only=args.stored_only, track_class=C)
            if s is not None:
                rows.append((h, s))
        lines += [f"## Exchange-step halving ({D:g} s rides, class {C} at {V:g} m/s)", "",
                  "| h [ms] | FE sub-steps per h | body RMS [m/s^2] | change on halving | Wz | bogie RMS [m/s^2] "
                  "| spring-force RMS [N] | change | FE energy-balance error (max of 4) | wall [s] | CPU per process "
                  "per ride second [s] |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
        prev = None
        for h, s in rows:
            ch = "" if prev is None else f"{100 * (s['body_accel_rms_m_per_s2'] / prev['body_accel_rms_m_per_s2'] - 1):+.3f} %"
            per_second = ", ".join(f"{c / s['duration_s']:.2f}" for c in s["cpu_time_s"])
            chf = "" if prev is None else f"{100 * (s['spring_force_rms_N'] / prev['spring_force_rms_N'] - 1):+.3f} %"
            lines.append(f"| {h * 1e3:g} | {s['fe_substeps_per_exchange']} | {s['body_accel_rms_m_per_s2']:.5f} | {ch} | "
                         f"{s['sperling_wz']:.4f} | {s['bogie_accel_rms_m_per_s2']:.5f} | {s['spring_force_rms_N']:.1f} "
                         f"| {chf} | {s['energy_balance_error_max']:.2e} | {s['wall_time_s']:.0f} | "
                         f"{per_second} |")
            prev = s
        lines.append("")
    if args.part & {"schemes", "all"}:
        lines += ["## Coupling schemes (2 s rides, 50 mm elements)", "",
                  "Body RMS [m/s^2] at each exchange step h and its change from the step before. k_ref: the "
                  "coupling's reference stiffness (secant F_pre/d_pre = 2.3 kN/mm, or the reversal stiffness "
                  "6.5 kN/mm, the default); residual: the FE force beyond k_ref q held over the wagon's step, or "
                  "extrapolated linearly with its slope over one step or over 1 ms (the default).", "",
                  "| k_ref | residual | clamp motion | h = 2 ms | 1 ms | 0.5 ms |", "|---|---|---|---:|---:|---:|"]
        from leafspring.fem.spring import load_spring
        from leafspring.vehicle.fe.loop import FESpring

        sec = None
        for kname, resid, base, motion in (("secant", "hold", 1e-3, "linear"), ("reversal", "hold", 1e-3, "hermite"),
                                           ("reversal", "linear", 0.0, "hermite"),
                                           ("reversal", "linear", 1e-3, "hermite")):
            if kname == "secant" and sec is None:
                fs = FESpring(load_spring(), 0.05)
                sec = fs.F_pre / fs.d_pre
            cells, prev = [], None
            for h in (2e-3, 1e-3, 5e-4):
                tag = f"scheme_{kname}_{resid}{'' if resid == 'hold' else f'_base{base * 1e3:g}ms'}_{motion}_h{h * 1e3:g}ms"
                s = _ride(tag, speed=20.0, duration=2.0, length=200.0, h=h, workers=args.workers, fresh=args.fresh,
                          stored_only=args.stored_only, element_size=0.05, k_ref=sec if kname == "secant" else None,
                          extrapolation=resid, extrapolation_base=max(base, h), clamp_motion=motion)
                if s is None:
                    cells.append("")
                    continue
                v = s["body_accel_rms_m_per_s2"]
                cells.append(f"{v:.5f}" + ("" if prev is None else f" ({100 * (v / prev - 1):+.2f} %)"))
                prev = v
            base_s = "" if resid == "hold" else (" (slope over one step)" if base == 0.0 else " (slope over 1 ms)")
            lines.append(f"| {kname} | {resid}{base_s} | {motion} | " + " | ".join(cells) + " |")
        lines.append("")
    if args.part & {"timing", "all"}:
        s = _ride("timing_60s", speed=20.0, duration=60.0, length=1300.0, h=1e-3, workers=args.workers,
                  fresh=args.fresh, stored_only=args.stored_only)
    if args.part & {"timing", "all"} and s is None:
        lines += ["## A 60 s ride at 20 m/s, class 4", "", "Not run (no stored result).", ""]
    elif args.part & {"timing", "all"}:
        cpu = s["cpu_time_s"]
        lines += ["## A 60 s ride at 20 m/s, class 4", "",
                  "| ride [s] | processes | wall [s] | CPU per process [s] | load average (start, end) | body RMS "
                  "[m/s^2] | Wz | bogie RMS | spring-force RMS [N] | FE energy-balance error (max) | coupling "
                  "(residual, clamp motion) |",
                  "|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---|",
                  f"| {s['duration_s']:g} | {s['workers']} | {s['wall_time_s']:.0f} | "
                  f"{', '.join(f'{c:.0f}' for c in cpu)} | {s['load_start']:.1f}, {s['load_end']:.1f} | "
                  f"{s['body_accel_rms_m_per_s2']:.4f} | {s['sperling_wz']:.3f} | {s['bogie_accel_rms_m_per_s2']:.4f} "
                  f"| {s['spring_force_rms_N']:.0f} | {s['energy_balance_error_max']:.2e} | "
                  f"{s.get('residual_extrapolation', 'linear')}, {s.get('clamp_motion', 'hermite')} |", "",
                  f"Goal: < 600 s wall on 2 cores. Measured wall {s['wall_time_s']:.0f} s "
                  f"({'met' if s['wall_time_s'] < 600 else 'not met'} as measured); the busiest process's CPU time "
                  f"{max(cpu):.0f} s is the wall time on 2 free cores up to the exchange latency "
                  f"({'met' if max(cpu) < 600 else 'not met'} on that measure).", ""]
    emit(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
