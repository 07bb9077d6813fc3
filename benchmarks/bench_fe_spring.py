"""The FE spring on a ride-like drive, one core: real-time factor before and after the fast settings (issue 23).

Run from the repository root (not a test)::

    python benchmarks/bench_fe_spring.py [--duration 6] [--repeats 3]
    python benchmarks/bench_fe_spring.py --track-class 6 --seed 3 --speed 30 --repeats 1 \
        --out benchmarks/results/fe_spring_other_drive.md

The drive is a ride's own spring deflection: the shipped element's ride (``leafspring/data/reference-element.toml``;
class 4 rail, seed 0, 20 m/s unless ``--track-class``, ``--seed``, ``--speed`` say otherwise; the second command's
drive is one the fast settings were not chosen on), axle 1, its first ``--duration`` seconds, ramped in over 0.5 s. The reference
spring's FE (default mesh) is driven with it at its clamp in this process, one core, two ways, alternating
(before, after, before, ...) so that a change of load hits both; median of ``--repeats``:

* as the ride's FE spring runs today (``vehicle.fe.history.fe_history``: the element step bound, physical masses);
* with the fast settings (``vehicle.fe.loop.FE_FAST`` at every frequency: the assembled step bound, the
  horizontal (ux) masses x 8, the rotary inertias x 4 and the elements' relative transverse motion x (1 + 4):
  ``horizontal_mass_scale``, ``rotary_mass_scale``, ``transverse_mass_scale``, ``step_bound``);
* with the fast settings on a mesh of ``--coarse`` elements (default 30 mm; the rig tests' default is 20 mm),
  whose loops against CalculiX are in ``benchmarks/results/accuracy_loops_coarse.md``
  (``python benchmarks/accuracy_loops.py --sizes 0.03 0.04 --out benchmarks/results/accuracy_loops_coarse.md``).

Also, the FE spring as the ride loop drives it (``vehicle.fe.loop.FESpring.advance``, one call per 1 ms exchange
step, with its Python round trip), each way. Accuracy of the fast settings on this drive: the RMS of the force
difference (supports channel, the rig's 100 Hz filter) against the RMS of the force, over the drive after its
ramp; and the FE's energy-balance error.

Goal (issue 23): the FE spring >= 2x real time on one core on a ride-like drive.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import time

import numpy as np

from _table import emit

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("fe_spring.md", "fe_spring_other_drive.md")
from leafspring.vehicle.fe.loop import FE_FAST as FAST  # the fast settings of ride --fe-spring --fe-fast
RAMP = 0.5  # [s]


def ride_deflection(duration, track_class=4, seed=0, speed=20.0):
    """(t, q): the element ride's axle-1 deflection (compression positive), 1 ms steps, over a random rail of
    ``track_class`` and ``seed`` at ``speed`` [m/s]."""
    from leafspring.vehicle.element import read_element
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.track import random_track

    el = read_element(os.path.join(os.path.dirname(__file__), "..", "leafspring", "data", "reference-element.toml"))
    r = simulate_element(random_track(track_class, max(400.0, 2.0 * speed * duration), seed),
                         ElementRideConfig(speed=speed, output_rate=None), el, duration=duration)
    q = -np.asarray(r.outputs["deflection_axle1"])
    return np.arange(q.size) * 1e-3, q


def table(args, coarse, runs, loop, recs, q, load0) -> list[str]:
    """The markdown table: per measurement one cell per way (before, after, coarse), each but the first followed
    by its speed-up over before where the row has one."""
    med = statistics.median
    ways = list(runs)

    def row(label, cells, speedups=None):
        out = [cells[0]]
        for k in range(1, len(ways)):
            out += [cells[k], "" if speedups is None else f"{speedups[k]:.2f}x"]
        return "|" + "".join(f" {c} |" if c else " |" for c in [label, *out])

    b = recs["before"]
    sel = b["t"] >= RAMP
    Fb = b["F_supports_filtered"][sel]
    rms = float(np.sqrt(np.mean((Fb - Fb.mean()) ** 2)))
    drms, crms = (float(np.sqrt(np.mean((recs[k]["F_supports_filtered"][sel] - Fb) ** 2))) for k in ways[1:])
    lines = ["# The FE spring on a ride-like drive (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring, default mesh, one core", "",
             f"Drive: the shipped element's ride (class {args.track_class}, seed {args.seed}, {args.speed:g} m/s), axle-1 "
             f"deflection, {args.duration:g} s "
             f"(ramped in over {RAMP:g} s); stroke range {1e3 * (q.max() - q.min()):.2f} mm. Before: the element "
             "step bound, physical masses (the ride's FE spring by default). After: the fast settings "
             f"(`FE_FAST`: {', '.join(f'{k} = {v}' for k, v in FAST.items())}). {coarse}: the same on "
             f"{args.coarse * 1e3:g} mm elements.", "",
             f"| measurement | before | after | speed-up | {coarse} | speed-up (coarse) |", "|---|---:|---:|---:|---:|---:|"]
    for label, i in (("`fe_history`, wall [s]", 0), ("`fe_history`, CPU [s]", 1)):
        v = [med(x[i] for x in runs[k]) for k in ways]
        lines.append(row(f"{label} (median of {args.repeats})", [f"{x:.2f}" for x in v], [v[0] / x for x in v]))
    wall = [med(x[0] for x in runs[k]) for k in ways]
    lines.append(row("real-time factor, `fe_history` (simulated / wall)", [f"{args.duration / x:.2f}x" for x in wall]))
    ex = [loop[k] for k in ways]
    lines += [row("the ride loop's `FESpring.advance`, 1 ms exchange steps, wall [s]", [f"{x[0]:.2f}" for x in ex],
                  [ex[0][0] / x[0] for x in ex]),
              row("real-time factor, `FESpring.advance`", [f"{args.duration / x[0]:.2f}x" for x in ex]),
              row("FE step [us] (sub-steps per 1 ms)", [f"{x[1] * 1e6:.3f} ({x[2]})" for x in ex]),
              row("energy-balance error (`fe_history`; `advance`)",
                  [f"{recs[k]['energy_balance_error']:.1e}; {x[3]:.1e}" for k, x in zip(ways, ex)]),
              "", f"Force (supports channel, 100 Hz filter) after the ramp: RMS {rms:.0f} N about its mean; RMS of the "
              f"difference after - before {drms:.1f} N, {drms / rms:.2%} of it; {coarse} - before {crms:.1f} N, "
              f"{crms / rms:.2%} of it. These are FE against FE: what the settings and the mesh change. Against CalculiX "
              f"the {args.coarse * 1e3:g} mm mesh's loops are in `accuracy_loops_coarse.md`.", "",
              f"Goal: >= 2x real time on one core: {args.duration / wall[1]:.2f}x with `fe_history` and "
              f"{args.duration / ex[1][0]:.2f}x through `FESpring.advance` on the default mesh "
              f"({'met' if args.duration / wall[1] >= 2.0 else 'not met'}); {args.duration / wall[2]:.2f}x and "
              f"{args.duration / ex[2][0]:.2f}x on the {args.coarse * 1e3:g} mm mesh "
              f"({'met' if args.duration / ex[2][0] >= 2.0 else 'not met'})."]
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=6.0, help="seconds of ride drive (default 6)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--coarse", type=float, default=0.030, help="element size [m] of the coarse mesh (default 0.030)")
    ap.add_argument("--track-class", type=int, default=4, help="the drive's rail class (default 4)")
    ap.add_argument("--seed", type=int, default=0, help="the drive's rail seed (default 0)")
    ap.add_argument("--speed", type=float, default=20.0, help="the drive's speed [m/s] (default 20)")
    ap.add_argument("--out", default="benchmarks/results/fe_spring.md")
    args = ap.parse_args()
    from leafspring.fem.assembly.settings import SolverSettings
    from leafspring.fem.spring import load_spring
    from leafspring.vehicle.fe.history import fe_history
    from leafspring.vehicle.fe.loop import FESpring

    load0 = os.getloadavg()[0]
    spec = load_spring()
    tq, q = ride_deflection(args.duration, args.track_class, args.seed, args.speed)

    def drive(t):
        return np.clip(t / RAMP, 0.0, 1.0) ** 2 * np.interp(t, tq, q)

    coarse = f"after, {args.coarse * 1e3:g} mm mesh"
    ways = {"before": ({}, None), "after": (FAST, None), coarse: (FAST, args.coarse)}  # settings, element size

    def history(kw, size):
        return fe_history(spec, drive, args.duration, **kw,
                          **({} if size is None else {"settings": SolverSettings(element_size=size)}))

    runs = {k: [] for k in ways}
    recs = {}
    for k, w in ways.items():  # compile / load the caches, and the records compared below
        recs[k] = history(*w)
    for r in range(args.repeats):
        for k, w in ways.items():
            print(f"history {k}, repeat {r + 1}/{args.repeats} ...", flush=True)
            c0, t0 = time.process_time(), time.perf_counter()
            history(*w)
            runs[k].append((time.perf_counter() - t0, time.process_time() - c0))
    loop = {}
    h = 1e-3
    n_ex = int(round(args.duration / h))
    for k, (kw, size) in ways.items():
        print(f"exchange loop {k} ...", flush=True)
        sp = FESpring(spec, **kw, **({} if size is None else {"element_size": size}))
        sp.set_exchange_step(h)
        d = drive(np.arange(n_ex + 1) * h)
        t0 = time.perf_counter()
        for i in range(n_ex):
            sp.advance(d[i], d[i + 1])
        loop[k] = (time.perf_counter() - t0, sp.dt, sp.n_sub, sp.energy()["energy_balance_error"])
    lines = table(args, coarse, runs, loop, recs, q, load0)
    emit(lines, args.out)


if __name__ == "__main__":
    main()
