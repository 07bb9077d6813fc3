"""Sweep speed, before and after the assembled step bound and the horizontal mass scaling, side by side in one run.

Issue 23. Run from the repository root (not a test)::

    python benchmarks/bench_sweep_speed.py [--repeats 3] [--point-repeats 5] [--full]

"Before" is the code as the previous stop shipped it, bit for bit: the sweep with ``--horizontal-mass-scale 1
--step-bound element --no-continuation`` (the preload reuse and the mass scaling of points below 2 Hz on, as
shipped then); "after" is today's defaults (the assembled step bound, the ux masses of the points up to 5 Hz
times 4, continuation along each amplitude's frequencies). Measured in one
run, on this machine, each pair alternating (before, after, before, after, ...) so that a change of load hits
both:

* one cyclic point, reference spring, default mesh, exactly 3 cycles at 5 Hz, A = 10 mm, in this process (one
  core, the preload reused); median of ``--point-repeats``;
* README's main job as a whole command (``leafspring sweep --amplitudes 0.00005 0.0004 0.0012 0.02
  --frequencies 0.7 6 --force-channel supports --out DIR``, 2 workers, plots included); median of ``--repeats``;
* with ``--full``: the default grid (``leafspring sweep --force-channel supports --out DIR``, 12 x 17 points),
  once before and once after, and their surfaces compared point by point (S and D of the supports channel):
  the largest differences, by point, against the goal (0.5 % in S, 2 % in D at every point). Where before
  and after differ by more than that, neither is taken as the truth: the point is run once more from the
  preload with the after settings until its loop has settled far below the sweep's steadiness test
  (``--settle-cycles``, default 12 cycles), and both are compared with that.

Goals (issue 23): the default grid < 60 s on 2 cores; one point < 0.4 s on one core.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import tempfile
import time

from leafspring.fem.rig import cyclic_test
from leafspring.fem.sweep_commands import (HORIZONTAL_MASS_SCALE, HORIZONTAL_SCALING_FREQUENCY, ROTARY_MASS_SCALE,
                                           TRANSVERSE_MASS_SCALE)
from leafspring.fem.spring import load_spring
from _table import emit, time_cli

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("sweep_speed.md",)
MAIN_JOB = ["sweep", "--amplitudes", "0.00005", "0.0004", "0.0012", "0.02", "--frequencies", "0.7", "6",
            "--force-channel", "supports"]


# the previous stop's sweep, bit for bit
BEFORE = ["--horizontal-mass-scale", "1", "--rotary-mass-scale", "1", "--transverse-mass-scale", "0", "--step-bound",
          "element", "--no-continuation"]
AFTER_POINT = {"horizontal_mass_scale": HORIZONTAL_MASS_SCALE, "rotary_mass_scale": ROTARY_MASS_SCALE,
               "transverse_mass_scale": TRANSVERSE_MASS_SCALE,
               "horizontal_scaling_frequency": HORIZONTAL_SCALING_FREQUENCY, "step_bound": "assembled"}


def time_points(spec, repeats):
    """(before, after) wall times of one 3-cycle point, and the two summaries."""
    runs = {"before": {}, "after": AFTER_POINT}
    out = {k: [] for k in runs}
    summaries = {}
    for k, kw in runs.items():  # compile / load the cache; fills the preload cache
        summaries[k] = cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3, **kw).summary
    for _ in range(repeats):
        for k, kw in runs.items():
            t0 = time.perf_counter()
            cyclic_test(spec, 0.010, 5.0, min_cycles=3, max_cycles=3, **kw)
            out[k].append(time.perf_counter() - t0)
    return out["before"], out["after"], summaries


def compare_surfaces(before_dir, after_dir):
    """Point-by-point relative differences (after / before - 1) of S and D, rows sorted by frequency."""
    import csv

    def read(d):
        with open(os.path.join(d, "surfaces.csv")) as f:
            return {(float(r["amplitude_m"]), float(r["frequency_Hz"])): r for r in csv.DictReader(f)}

    b, a = read(before_dir), read(after_dir)
    rows = []
    for key in sorted(b, key=lambda k: (k[1], k[0])):
        rb, ra = b[key], a[key]
        rows.append({"A": key[0], "f": key[1],
                     "dS": float(ra["stiffness_N_per_m"]) / float(rb["stiffness_N_per_m"]) - 1.0,
                     "dD": float(ra["damping_D"]) / float(rb["damping_D"]) - 1.0,
                     "D": float(rb["damping_D"]), "Db": float(rb["damping_D"]), "Da": float(ra["damping_D"]),
                     "Sb": float(rb["stiffness_N_per_m"]), "Sa": float(ra["stiffness_N_per_m"]),
                     "eb": max(float(ra["energy_balance_error"]),
                                                             float(rb["energy_balance_error"])),
                     "cycles": f"{rb['cycles']} / {ra['cycles']}"})
    return rows


def difference_lines(rows, n_d, goal=""):
    """Markdown lines of a point-by-point comparison (:func:`compare_surfaces`): the largest changes and energy-balance
    error in one sentence (then ``goal``), and a table of the ``n_d`` largest |D changes| and the 4 largest |S
    changes| not among them."""
    worst_s = max(rows, key=lambda r: abs(r["dS"]))
    worst_d = max(rows, key=lambda r: abs(r["dD"]))
    lines = [f"Points: {len(rows)}. Largest |S change| {abs(worst_s['dS']):.3%} at (A {worst_s['A'] * 1e3:.3g} mm, "
             f"f {worst_s['f']:g} Hz); largest |D change| {abs(worst_d['dD']):.2%} at (A "
             f"{worst_d['A'] * 1e3:.3g} mm, f {worst_d['f']:g} Hz); largest energy-balance error "
             f"{max(r['eb'] for r in rows):.2e}.{goal}", "",
             f"The {n_d} largest differences (by |D change|, then the 4 largest by |S change| not among them):", "",
             "| A [mm] | f [Hz] | S change | D change | D before | cycles (before / after) |",
             "|---:|---:|---:|---:|---:|---|"]
    by_d = sorted(rows, key=lambda r: -abs(r["dD"]))[:n_d]
    by_s = [r for r in sorted(rows, key=lambda r: -abs(r["dS"])) if r not in by_d][:4]
    for r in by_d + by_s:
        lines.append(f"| {r['A'] * 1e3:.3g} | {r['f']:g} | {r['dS']:+.3%} | {r['dD']:+.2%} | {r['D']:.3g} | "
                     f"{r['cycles']} |")
    return lines


def time_command(args, out=None):
    """Wall time of one whole ``leafspring`` command (2 workers) writing to ``out`` (None: a temporary folder)."""
    with tempfile.TemporaryDirectory() as d:
        return time_cli(sys.executable, args + ["--workers", "2"], out or os.path.join(d, "s"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--point-repeats", type=int, default=5)
    ap.add_argument("--full", action="store_true", help="also run the default grid, before and after")
    ap.add_argument("--settle-cycles", type=int, default=12,
                    help="cycles of the settled reference run at points where before and after disagree")
    ap.add_argument("--out", default="benchmarks/results/sweep_speed.md")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    spec = load_spring()
    print("one point, before and after ...", flush=True)
    p_before, p_after, summaries = time_points(spec, args.point_repeats)
    time_command(MAIN_JOB + ["--no-plots"])  # numba's on-disk cache warm for the workers
    time_command(MAIN_JOB + ["--no-plots"] + BEFORE)
    mj_before, mj_after = [], []
    for r in range(args.repeats):
        print(f"main job, repeat {r + 1}/{args.repeats} ...", flush=True)
        mj_before.append(time_command(MAIN_JOB + BEFORE))
        mj_after.append(time_command(MAIN_JOB))
    full = full_before = rows = None
    if args.full:
        with tempfile.TemporaryDirectory() as d:
            print("default grid, before ...", flush=True)
            full_before = time_command(["sweep", "--force-channel", "supports"] + BEFORE, os.path.join(d, "before"))
            print("default grid, after ...", flush=True)
            full = time_command(["sweep", "--force-channel", "supports"], os.path.join(d, "after"))
            rows = compare_surfaces(os.path.join(d, "before"), os.path.join(d, "after"))
    med = statistics.median

    def cell(ts):
        return f"{med(ts):.2f} s (min {min(ts):.2f}, max {max(ts):.2f})"

    sb, sa = summaries["before"], summaries["after"]
    lines = ["# Sweep speed before and after (issue 23)", "",
             f"{datetime.datetime.now():%Y-%m-%d %H:%M}, {platform.machine()}, {os.cpu_count()} cores, load average "
             f"{load0:.1f} at start, {os.getloadavg()[0]:.1f} at the end; reference spring, default mesh", "",
             "Before: the element step bound, no horizontal mass scaling, every point from the preload (the previous "
             f"stop's code, bit for bit). After: the assembled step bound, the ux masses x {HORIZONTAL_MASS_SCALE:g} "
             f"at points up to {HORIZONTAL_SCALING_FREQUENCY:g} Hz, and the sweep's points of each amplitude "
             "continued one from the other (the one-point rows: one point from the preload, so without "
             "continuation).", "",
             "| measurement | before | after | speed-up |", "|---|---:|---:|---:|",
             f"| one point: 3 cycles at 5 Hz, A = 10 mm, one core, the preload reused (median of "
             f"{args.point_repeats}) | {cell(p_before)} | {cell(p_after)} | {med(p_before) / med(p_after):.2f}x |",
             f"| its time step [us] | {sb['time_step_s'] * 1e6:.3f} | {sa['time_step_s'] * 1e6:.3f} | "
             f"{sa['time_step_s'] / sb['time_step_s']:.2f}x |",
             f"| its S (supports) [N/mm], D (supports) | {sb['channels']['supports']['stiffness_N_per_m'] / 1e3:.2f}, "
             f"{sb['channels']['supports']['damping_D']:.4f} | "
             f"{sa['channels']['supports']['stiffness_N_per_m'] / 1e3:.2f}, "
             f"{sa['channels']['supports']['damping_D']:.4f} | |",
             f"| README's main job, whole command, 2 workers (median of {args.repeats}) | {cell(mj_before)} | "
             f"{cell(mj_after)} | {med(mj_before) / med(mj_after):.2f}x |"]
    if full is not None:
        lines.append(f"| the default grid, `leafspring sweep --force-channel supports --out DIR`, whole command, "
                     f"2 workers (once each) | {full_before:.0f} s | {full:.0f} s | {full_before / full:.2f}x |")
        worst_s = max(rows, key=lambda r: abs(r["dS"]))
        worst_d = max(rows, key=lambda r: abs(r["dD"]))
        apart = [r for r in rows if abs(r["dS"]) > 0.005 or abs(r["dD"]) > 0.02]
        for r in apart:  # a settled reference where they disagree
            print(f"settled reference at A {r['A']} m, f {r['f']} Hz ...", flush=True)
            ref = cyclic_test(spec, r["A"], r["f"], min_cycles=args.settle_cycles, max_cycles=args.settle_cycles,
                              mass_scaling_frequency=2.0, force_channel="supports", **AFTER_POINT).summary
            r["ref_S"], r["ref_D"] = ref["stiffness_N_per_m"], ref["damping_D"]
            r["ref_scatter"] = ref["cycle_scatter"]
        lines += ["", "## The default grid after against before, point by point (supports channel)", "",
                  *difference_lines(rows, 12, " Goal: |S| <= 0.5 %, |D| <= 2 % at every point: " + (
                      "met." if abs(worst_s["dS"]) <= 0.005 and abs(worst_d["dD"]) <= 0.02 else "not met."))]
        if apart:
            lines += ["", f"Points where before and after differ by more than 0.5 % in S or 2 % in D: {len(apart)}, "
                      f"each against a settled reference (the after settings from the preload, "
                      f"{args.settle_cycles} cycles; its D from the last cycle, its last cycle-to-cycle change "
                      "given):", "",
                      "| A [mm] | f [Hz] | D settled | its last change | D before, error | D after, error | "
                      "S before, error | S after, error |", "|---:|---:|---:|---:|---:|---:|---:|---:|"]
            for r in apart:
                eb, ea = r["Db"] / r["ref_D"] - 1, r["Da"] / r["ref_D"] - 1
                sb, sa = r["Sb"] / r["ref_S"] - 1, r["Sa"] / r["ref_S"] - 1
                lines.append(f"| {r['A'] * 1e3:.3g} | {r['f']:g} | {r['ref_D']:.4g} | {r['ref_scatter']:.1e} | "
                             f"{r['Db']:.4g}, {eb:+.1%} | {r['Da']:.4g}, {ea:+.1%} | {sb:+.3%} | {sa:+.3%} |")
            worst_b = max(abs(r["Db"] / r["ref_D"] - 1) for r in apart)
            worst_a = max(abs(r["Da"] / r["ref_D"] - 1) for r in apart)
            lines += ["", f"At these points the largest |D error| against the settled reference: before {worst_b:.1%}, "
                      f"after {worst_a:.1%}."]
        lines += ["", "Largest |change| by frequency:", "", "| f [Hz] | scaled | S | D |", "|---:|---|---:|---:|"]
        for f in sorted({r["f"] for r in rows}):
            rf = [r for r in rows if r["f"] == f]
            lines.append(f"| {f:g} | {'yes' if f <= HORIZONTAL_SCALING_FREQUENCY else 'no'} | "
                         f"{max(abs(r['dS']) for r in rf):.3%} | {max(abs(r['dD']) for r in rf):.2%} |")
    lines += ["", "Goals: the default grid < 60 s on 2 cores "
              + ("(not timed in this run)" if full is None else f"({'met' if full < 60 else 'not met'}: {full:.0f} s)")
              + f"; one point < 0.4 s on one core ({'met' if med(p_after) < 0.4 else 'not met'}: {med(p_after):.2f} s)."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
