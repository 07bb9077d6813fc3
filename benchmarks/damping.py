"""Structural damping (spring file [damping]): what it does to the surfaces, the impact test and the run time.

Run from the repository root (not a test)::

    python benchmarks/damping.py [--repeats 5] [--out benchmarks/results/damping.md]

Measured in one run, reference spring, default mesh, damping off (ratio 0) against the spring's default
(``fem.spring.DEFAULT_DAMPING_RATIO`` over ``DEFAULT_DAMPING_FREQUENCY``-``DEFAULT_DAMPING_UPPER_FREQUENCY``;
mass-proportional plus low-passed stiffness-proportional, relative to the rig's imposed motion, ``fem.rig.damping``);
S and D are those of the surfaces (force low-passed at ``fem.metrics.loops.FORCE_CUTOFF``):

* the 2-8 Hz part of the surface: S and D at A = 5, 10 mm and f = 2, 5, 8 Hz (cyclic test as in a sweep,
  at most 6 cycles, stops when steady); goal: S and D move by < 1 %;
* the 13 Hz spike: S at A = 7.5, 10 mm for 12, 13, 14 Hz, off, default and 2 % over the band, with the cycles run,
  steadiness and the last cycle-to-cycle change of S;
* steadiness of four sweep points at the large-amplitude / high-frequency corner: off with the former
  6-cycle limit, on with the damping-dependent limit (``fem.rig.damping.cycle_limit``);
* the impact test at the paper's four preloads (2-5 t): f_n and damping ratio, off and default;
* wall time of one cyclic point (3 cycles, 5 Hz, 10 mm, one core, median of ``--repeats``, off and on
  interleaved);
  goal < 5 s.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import time

import numpy as np

from leafspring.fem.rig.damping import cycle_limit, ratio_at
from leafspring.fem.rig import cyclic_point, cyclic_test, impact_test
from leafspring.fem.spring import load_spring
from _table import command, emit

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("damping.md",)

PRELOADS = (19613.3, 29419.95, 39226.6, 49033.25)  # [N] 2, 3, 4, 5 t


def first_harmonic_stiffness(r, f):
    """|F1| / |X1| of the last cycle [N/m]: the dynamic stiffness at the drive frequency (a ring of the
    leaves' modes at higher frequencies, which inflates the half peak-to-peak F0 of S, does not enter it)."""
    m = r.time >= r.cycle_start[-1]
    t, x, F = r.time[m], r.displacement[m], r.force[m]
    e = np.exp(-2j * np.pi * f * t)
    return float(abs(np.sum((F - F.mean()) * e)) / abs(np.sum((x - x.mean()) * e)))


def _cyc(spec, A, f, **kw):
    r = cyclic_test(spec, A, f, **kw)
    s = r.summary
    c = r.cycles
    scatter = abs(c[-1]["stiffness_N_per_m"] / c[-2]["stiffness_N_per_m"] - 1.0) if len(c) > 1 else float("nan")
    return dict(S=s["stiffness_N_per_m"], D=s["damping_D"], E=s["loop_energy_J"], S1=first_harmonic_stiffness(r, f),
                Su=s["stiffness_unfiltered_N_per_m"], n=s["cycles"], steady=s["steady"], scatter=scatter)


def _spike(S3):
    return S3[1] / (0.5 * (S3[0] + S3[2])) - 1.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="benchmarks/results/damping.md")
    args = ap.parse_args()
    on = load_spring()
    off = on.with_damping(0.0)
    strong = on.with_damping(0.02)
    cmd = command()
    lines = ["# Structural damping: surfaces, 13 Hz spike, impact, speed", "",
             f"`{cmd}`; {datetime.date.today()}, {platform.processor() or platform.machine()}, "
             f"{os.cpu_count()} cores. Reference spring, default mesh; off = ratio 0, on = the default "
             f"[damping] ratio = {on.damping_ratio} over {on.damping_frequency:g}-{on.damping_upper_frequency:g} Hz "
             f"(mass-proportional plus low-passed stiffness-proportional, relative to the rig's imposed motion; "
             f"`fem.rig.damping`).", "",
             "## 2-8 Hz surface (goal: moves < 1 %)", "",
             "S = F0/x0 (half peak-to-peak of the force low-passed at 100 Hz, the surfaces' S), Su the same on the "
             "unfiltered force (the former rule), S1 = |F1|/|X1| (first harmonic of the last cycle), "
             "E = loop energy, D = E/(F0 x0); d = on/off - 1.", "",
             "| A [mm] | f [Hz] | S off [kN/mm] | dS | dSu | S1 off [kN/mm] | dS1 | E off [J] | dE | D off | dD |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    worst = {"S": 0.0, "Su": 0.0, "S1": 0.0, "E": 0.0, "D": 0.0}
    for A in (0.005, 0.010):
        for f in (2.0, 5.0, 8.0):
            a, b = _cyc(off, A, f), _cyc(on, A, f)
            d = {k: b[k] / a[k] - 1 for k in worst}
            worst = {k: max(worst[k], abs(d[k])) for k in worst}
            lines.append(f"| {A * 1e3:g} | {f:g} | {a['S'] / 1e6:.4f} | {d['S']:+.2%} | {d['Su']:+.2%} | {a['S1'] / 1e6:.4f} | "
                         f"{d['S1']:+.2%} | {a['E']:.2f} | {d['E']:+.2%} | {a['D']:.4f} | {d['D']:+.2%} |")
    lines += ["", "Largest change over these points: " + ", ".join(f"{k} {v:.2%}" for k, v in worst.items()) + ".", "",
              "## The 13 Hz spike: S [kN/mm] (cycles run, steady, last cycle-to-cycle change of S)", "",
              "| A [mm] | f [Hz] | off | on (default) | on (0.02 over the band) | S1 off / on / 0.02 |",
              "|---|---|---|---|---|---|"]
    bumps = {}
    for A in (0.0075, 0.010):
        for f in (12.0, 13.0, 14.0):
            cells, s1 = [], []
            for sp in (off, on, strong):
                c = _cyc(sp, A, f)
                bumps.setdefault((A, id(sp)), []).append(c["S"])
                cells.append(f"{c['S'] / 1e6:.4f} ({c['n']}, {'steady' if c['steady'] else 'NOT steady'}, "
                             f"{c['scatter']:.2%})")
                s1.append(f"{c['S1'] / 1e6:.4f}")
            lines.append(f"| {A * 1e3:g} | {f:g} | " + " | ".join(cells) + " | " + " / ".join(s1) + " |")
    lines += ["", "Spike = S(13 Hz) / mean(S(12), S(14)) - 1: " + "; ".join(
        f"A = {A * 1e3:g} mm: off {_spike(bumps[(A, id(off))]):+.2%}, on {_spike(bumps[(A, id(on))]):+.2%}, "
        f"0.02 {_spike(bumps[(A, id(strong))]):+.2%}" for A in (0.0075, 0.010)) + ".", "",
              "## Steadiness at the large-amplitude / high-frequency corner (sweep points, `cyclic_point`)", "",
              "off: the former fixed limit of 6 cycles; on: the default damping with `fem.rig.damping.cycle_limit` "
              "(cycles for the start transient to ring down to 1 %, clipped to 6-24).", "",
              "| A [mm] | f [Hz] | off: cycles, steady, scatter | on: limit | on: cycles, steady, scatter |",
              "|---|---|---|---|---|"]
    for A, f in ((0.0125, 10.0), (0.015, 12.0), (0.020, 13.0), (0.020, 15.0)):
        a = cyclic_point(off.to_toml(), A, f, max_cycles=6)
        b = cyclic_point(on.to_toml(), A, f)
        lines.append(f"| {A * 1e3:g} | {f:g} | {a['cycles']}, {a['steady']}, {a['cycle_scatter']:.2%} | "
                     f"{cycle_limit(on, f)} | {b['cycles']}, {b['steady']}, {b['cycle_scatter']:.2%} |")
    lines += ["", "## Impact test: f_n [Hz] and damping ratio per preload", "",
              "| preload [N] | f_n off | xi off | f_n on | xi on | expected on: xi off + xi_band(f_n) |",
              "|---|---|---|---|---|---|"]
    for P in PRELOADS:
        a = impact_test(off, P).summary
        b = impact_test(on, P).summary
        exp = a["damping_ratio"] + float(ratio_at(on, b["natural_frequency_Hz"]))
        lines.append(f"| {P:.0f} | {a['natural_frequency_Hz']:.2f} | {a['damping_ratio']:.5f} | "
                     f"{b['natural_frequency_Hz']:.2f} | {b['damping_ratio']:.5f} | {exp:.5f} |")
    lines += ["", "## Wall time of one cyclic point (3 cycles, 5 Hz, A = 10 mm, one core; goal < 5 s)", "",
              "| damping | median [s] | min | max |", "|---|---|---|---|"]
    ts = {"off": [], "on": []}
    for sp in (off, on):
        cyclic_test(sp, 0.010, 5.0, min_cycles=3, max_cycles=3)  # compile / load the cache
    for _ in range(args.repeats):  # interleaved, so a change of the machine's load hits both alike
        for name, sp in (("off", off), ("on", on)):
            t0 = time.perf_counter()
            cyclic_test(sp, 0.010, 5.0, min_cycles=3, max_cycles=3)
            ts[name].append(time.perf_counter() - t0)
    for name, v in ts.items():
        lines.append(f"| {name} | {statistics.median(v):.2f} | {min(v):.2f} | {max(v):.2f} |")
    lines += ["", f"Load average {os.getloadavg()[0]:.1f} at the end (the machine is shared: times are upper bounds).", ""]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
