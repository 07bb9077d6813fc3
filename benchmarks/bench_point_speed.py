"""One cyclic point and the FE spring on a ride drive: this install against another, alternating (issue 23).

Run from the repository root (not a test)::

    python benchmarks/bench_point_speed.py --before OLD_PYTHON [--rounds 4] [--repeats 3] [--duration 4]

``--before PYTHON``: an interpreter with another checkout of leafspring installed (the code before a change).
Both are timed in one run, in rounds that alternate the two (before, after, after, before, ...), so that a drift
of this shared machine's speed hits both alike; each round runs a fresh process of each install in a scratch
folder (so each interpreter imports its own install), which warms numba's cache and then times, one core:

* one cyclic point: the reference spring, default mesh, exactly 3 cycles at 5 Hz, A = 10 mm, with each install's
  own sweep settings up to 5 Hz (the assembled step bound and the inertia scales of its ``fem.sweep_commands``, as
  many as its ``fem.rig.cyclic_test`` takes; the table lists them), the preload reused: the issue's "one cyclic
  point", median of ``--repeats``;
* the FE spring driven with a ride's deflection (the drive of ``bench_fe_spring.py``, its first ``--duration``
  seconds) with the fast settings (``vehicle.fe.loop.FE_FAST``; ``vehicle.fe.history.fe_history``), on the
  default mesh and on 30 mm elements, median of ``--repeats``.

A figure per install is the median over the rounds; the speed-up is given both as the ratio of those medians and
as the median of each round's own ratio (its before and after ran next to each other), which a drift between
rounds does not move. What the change does to the results is shown beside: the
point's S and D (actuator channel) and the FE spring's force (100 Hz filter, after the ramp) of each install,
and the RMS of their difference.

Goals (issue 23): one point < 0.4 s on one core; the FE spring >= 2x real time on one core.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _table import alternate, emit
from bench_fe_spring import RAMP, ride_deflection

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("point_speed.md", "point_speed_selective.md")
COARSE = 0.030  # [m] the coarse mesh of bench_fe_spring.py
# run in each install: argv = repeats, drive file, duration, trace prefix, coarse element size; prints one JSON line
CHILD = """
import json, statistics, sys, time
import numpy as np
from leafspring.fem.assembly.settings import SolverSettings
from leafspring.fem.rig import cyclic_test
from leafspring.fem.spring import load_spring
from leafspring.vehicle.fe.history import fe_history
from leafspring.vehicle.fe.loop import FE_FAST

repeats, drive_file, duration, prefix = int(sys.argv[1]), sys.argv[2], float(sys.argv[3]), sys.argv[4]
spec = load_spring()
# the point's settings: this install's sweep defaults up to 5 Hz (its sweep_commands constants, as many of the
# scales as its cyclic_test takes), the assembled step bound
import inspect
from leafspring.fem import sweep_commands as sc
takes = inspect.signature(cyclic_test).parameters
point_kw = {"horizontal_scaling_frequency": sc.HORIZONTAL_SCALING_FREQUENCY, "step_bound": "assembled"}
for name in ("horizontal_mass_scale", "rotary_mass_scale", "transverse_mass_scale"):
    if name in takes and hasattr(sc, name.upper()):
        point_kw[name] = getattr(sc, name.upper())
d = np.load(drive_file)
tq, q, ramp = d["t"], d["q"], float(d["ramp"])

def drive(t):
    return np.clip(t / ramp, 0.0, 1.0) ** 2 * np.interp(t, tq, q)

def timed(fn):
    fn()  # numba's cache, the preload
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), r

out = {}
w, r = timed(lambda: cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3, **point_kw))
out["point"] = {"wall": w, "S": r.summary["stiffness_N_per_m"], "D": r.summary["damping_D"],
                "eb": r.summary["energy_balance_error"], "settings": point_kw}
for name, settings in (("fe", None), ("fe_coarse", SolverSettings(element_size=float(sys.argv[5])))):
    kw = {} if settings is None else {"settings": settings}
    w, rec = timed(lambda: fe_history(spec, drive, duration, **FE_FAST, **kw))
    np.save(f"{prefix}_{name}.npy", np.asarray(rec["F_supports_filtered"]))
    out[name] = {"wall": w, "eb": rec["energy_balance_error"]}
print(json.dumps(out))
"""


def child(python, repeats, drive_file, duration, prefix, cwd):
    res = subprocess.run([python, "-c", CHILD, str(repeats), str(drive_file), str(duration), str(prefix), str(COARSE)],
                         check=True, cwd=cwd, capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, metavar="PYTHON",
                    help="an interpreter with the code before a change installed, timed alongside this one")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=4.0, help="seconds of ride drive (default 4)")
    ap.add_argument("--out", default="benchmarks/results/point_speed.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    sides = {"before": args.before, "after": sys.executable}
    got = {k: [] for k in sides}
    with tempfile.TemporaryDirectory() as d:
        tq, q = ride_deflection(args.duration)
        drive_file = Path(d) / "drive.npz"
        np.savez(drive_file, t=tq, q=q, ramp=RAMP)
        for r in range(args.rounds):
            for k in alternate(sides, r):
                print(f"round {r + 1}/{args.rounds}: {k} ...", flush=True)
                got[k].append(child(sides[k], args.repeats, drive_file, args.duration, Path(d) / k, d))
        traces = {k: {n: np.load(Path(d) / f"{k}_{n}.npy") for n in ("fe", "fe_coarse")} for k in sides}
    med = {k: {n: statistics.median(g[n]["wall"] for g in got[k]) for n in ("point", "fe", "fe_coarse")}
           for k in sides}
    last = {k: got[k][-1] for k in sides}
    rate = 2000.0  # fe_history's default sample rate
    sel = slice(int(RAMP * rate), None)

    def rms_diff(n):
        a, b = traces["before"][n][sel], traces["after"][n][sel]
        return float(np.sqrt(np.mean((a - b) ** 2))), float(np.sqrt(np.mean((a - a.mean()) ** 2)))

    lines = ["# One cyclic point and the FE spring, before and after in one run (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring, one core", "",
             f"before: the code before the change (`--before`); after: this checkout. {args.rounds} rounds, the two "
             "alternating (before, after, after, before, ...); each figure the median over the rounds of a process's "
             f"median of {args.repeats}. The point's settings: before {last['before']['point']['settings']}; after "
             f"{last['after']['point']['settings']}.", "",
             "| measurement | before | after | speed-up | speed-up within a round: median (range) |",
             "|---|---:|---:|---:|---:|"]
    rows = (("one cyclic point: 3 cycles at 5 Hz, A = 10 mm, default mesh, sweep settings, wall [s]", "point"),
            (f"the FE spring, fast settings, default mesh, {args.duration:g} s of ride drive, wall [s]", "fe"),
            (f"the same on {COARSE * 1e3:g} mm elements, wall [s]", "fe_coarse"))
    for label, n in rows:
        b, a = med["before"][n], med["after"][n]
        pairs = sorted(gb[n]["wall"] / ga[n]["wall"] for gb, ga in zip(got["before"], got["after"]))
        lines.append(f"| {label} | {b:.3f} | {a:.3f} | {b / a:.2f}x | {statistics.median(pairs):.2f}x "
                     f"({pairs[0]:.2f}-{pairs[-1]:.2f}) |")
    for label, n in rows[1:]:
        b, a = med["before"][n], med["after"][n]
        lines.append(f"| real-time factor: {label.split(', wall')[0]} | {args.duration / b:.2f}x | "
                     f"{args.duration / a:.2f}x | | |")
    pb, pa = last["before"]["point"], last["after"]["point"]
    lines += ["", "What the change does to the results (FE against FE):", "",
              "| result | before | after | relative difference |", "|---|---:|---:|---:|",
              f"| the point's S (actuator) [N/mm] | {pb['S'] / 1e3:.3f} | {pa['S'] / 1e3:.3f} | "
              f"{pa['S'] / pb['S'] - 1:.1e} |",
              f"| the point's D (actuator) | {pb['D']:.5f} | {pa['D']:.5f} | {pa['D'] / pb['D'] - 1:.1e} |",
              f"| energy-balance error: point; FE spring | {pb['eb']:.1e}; {last['before']['fe']['eb']:.1e} | "
              f"{pa['eb']:.1e}; {last['after']['fe']['eb']:.1e} | |"]
    for label, n in (("default mesh", "fe"), (f"{COARSE * 1e3:g} mm", "fe_coarse")):
        dr, rms = rms_diff(n)
        lines.append(f"| the FE spring's force ({label}): RMS after - before, of its RMS {rms:.0f} N | | | "
                     f"{dr / rms:.1e} |")
    pt = med["after"]["point"]
    fe = args.duration / med["after"]["fe"]
    fec = args.duration / med["after"]["fe_coarse"]
    lines += ["", f"Goals: one point < 0.4 s: {pt:.3f} s ({'met' if pt < 0.4 else 'not met'}); the FE spring >= 2x "
              f"real time: {fe:.2f}x on the default mesh ({'met' if fe >= 2 else 'not met'}), {fec:.2f}x on "
              f"{COARSE * 1e3:g} mm elements ({'met' if fec >= 2 else 'not met'})."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
