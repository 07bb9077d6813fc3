"""What mass scaling of the slow sweep points changes, and what it saves: the same points run with and without it.

Issue 23. Run from the repository root (not a test)::

    python benchmarks/mass_scaling.py [--amplitudes log:0.00005:0.02:12] [--frequencies 0.5 1 1.5]
        [--mass-scaling-frequency 2] [--max-scale 4] [--workers 2] [--work DIR] [--out FILE]

Both sweeps are ``run_sweep`` with the FE rig's point function on the reference spring, the default grid's
amplitudes and its frequencies below the scaling frequency (the only points the option touches: a point at or
above it runs the unscaled code, which ``tests/test_fem_speed.py`` checks bit for bit). One sweep runs as
before (``--mass-scaling-frequency 0``), one with the scaling (``leafspring sweep``'s default, 2 Hz). Both keep
their points in ``--work`` (default ``benchmarks/results/.mass_scaling_work``, not committed), so an
interrupted run resumes.

``--max-scale`` is the largest mass scale (default ``fem.rig.cyclic.MASS_SCALE_MAX``); the stream without that cap,
``--frequencies 0.5 --max-scale 16 --out benchmarks/results/mass_scaling_max16.md``, shows why it is there.

The table gives, for every point and for all three force channels, the relative change of S and D that the
scaling causes, the bound the point reports (the stiffness the scaled inertia can add, (M - 1) m_c (2 pi f)^2,
as a fraction of S), and the points' summed wall time both ways.

Goal (issue 23): every point within 0.5 % in S and 2 % in D of the unscaled run.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
from pathlib import Path

import numpy as np

from leafspring.fem.rig.cyclic import MASS_SCALE_MAX
from leafspring.fem.spring import load_spring
from leafspring.fem.surfaces.sweep import run_sweep
from leafspring.fem.sweep_commands import DEFAULT_AMPLITUDES, DEFAULT_MASS_SCALING_FREQUENCY, parse_grid
from _table import emit

#: what this script keeps under benchmarks/results/ (the user guide's benchmark list is written from this)
RESULTS = ("mass_scaling.md", "mass_scaling_max16.md")
CHANNELS = ("actuator", "supports", "compensated")


def _points(out):
    import json

    rows = {}
    for p in sorted((Path(out) / "points").glob("*.json")):
        d = json.loads(p.read_text())  # a point file of fem.surfaces.sweep: row, extra (the other scalars), channels
        if "channels" not in d:
            continue
        r = {**d["row"], **d["extra"], "channels": d["channels"]}
        rows[(d["amplitude_m"], d["frequency_Hz"])] = (r, d.get("elapsed_s"))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--amplitudes", nargs="+", default=DEFAULT_AMPLITUDES)
    ap.add_argument("--frequencies", nargs="+", default=["0.5", "1", "1.5"])
    ap.add_argument("--mass-scaling-frequency", type=float, default=DEFAULT_MASS_SCALING_FREQUENCY)
    ap.add_argument("--max-scale", type=float, default=MASS_SCALE_MAX)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--work", default="benchmarks/results/.mass_scaling_work")
    ap.add_argument("--out", default="benchmarks/results/mass_scaling.md")
    args = ap.parse_args()
    amps = parse_grid(args.amplitudes, "amplitudes", "m")
    freqs = parse_grid(args.frequencies, "frequencies", "Hz")
    fm = args.mass_scaling_frequency
    if not all(f < fm for f in freqs):
        ap.error(f"--frequencies: give only frequencies below --mass-scaling-frequency {fm:g} Hz (the others "
                 f"are not scaled)")
    spec = load_spring()
    load0 = os.getloadavg()[0]
    walls = {}
    scaled_kw = {"mass_scaling_frequency": fm}
    if args.max_scale != MASS_SCALE_MAX:
        scaled_kw["mass_scale_max"] = args.max_scale
    scaled_tag = "scaled" if args.max_scale == MASS_SCALE_MAX else f"scaled_max{args.max_scale:g}"
    for tag, kw in (("unscaled", {}), (scaled_tag, scaled_kw)):
        out = Path(args.work) / tag
        t0 = time.perf_counter()
        print(f"{tag}: {len(amps) * len(freqs)} points into {out}", flush=True)
        run_sweep(spec, amps, freqs, out, point_kwargs=kw, workers=args.workers, plots=False,
                  progress=lambda d, n: print(f"  {tag} {d}/{n}", flush=True))
        walls["scaled" if tag == scaled_tag else tag] = time.perf_counter() - t0
    base, scaled = _points(Path(args.work) / "unscaled"), _points(Path(args.work) / scaled_tag)
    lines = ["# Mass scaling of the slow sweep points (issue 23)", "",
             f"{datetime.date.today()}, {platform.machine()}, {os.cpu_count()} cores, load average {load0:.1f} at "
             f"start, {os.getloadavg()[0]:.1f} at the end; reference spring, default mesh, {args.workers} workers",
             "",
             f"Points below {fm:g} Hz run with every mass scaled by M = min(({fm:g} Hz / f)^2, {args.max_scale:g}) "
             f"(their inertia that of the spring at f sqrt(M), their time step sqrt(M) longer; the damping forces "
             f"those of the real masses). Change = scaled / unscaled - 1 of the steady loop's S and D, each force channel; bound = "
             f"the point's own `inertia_bound_fraction`, (M - 1) m_c (2 pi f)^2 / S.", "",
             "| A [mm] | f [Hz] | M | bound | " + " | ".join(f"{c} S | {c} D" for c in CHANNELS)
             + " | cycles (unscaled / scaled) | wall [s] (unscaled / scaled) |",
             "|---:|---:|---:|---:|" + "---:|---:|" * len(CHANNELS) + "---:|---:|"]
    worst = {(c, m): (0.0, None) for c in CHANNELS for m in ("S", "D")}
    tw = [0.0, 0.0]
    for key in sorted(base):
        if key not in scaled:
            continue
        (rb, wb), (rs, ws) = base[key], scaled[key]
        cells = []
        for c in CHANNELS:
            dS = rs["channels"][c]["stiffness_N_per_m"] / rb["channels"][c]["stiffness_N_per_m"] - 1.0
            dD = rs["channels"][c]["damping_D"] / rb["channels"][c]["damping_D"] - 1.0
            cells += [f"{dS:+.3%}", f"{dD:+.3%}"]
            for m, d in (("S", dS), ("D", dD)):
                if abs(d) > abs(worst[(c, m)][0]):
                    worst[(c, m)] = (d, key)
        tw[0] += wb or 0.0
        tw[1] += ws or 0.0
        lines.append(f"| {key[0] * 1e3:.4g} | {key[1]:g} | {rs['mass_scale']:.3g} | {rs['inertia_bound_fraction']:.3%} "
                     f"| " + " | ".join(cells) + f" | {rb['cycles']} / {rs['cycles']} | "
                     f"{(wb or float('nan')):.1f} / {(ws or float('nan')):.1f} |")
    lines += ["", "Largest change, by channel (the goal: |S| <= 0.5 %, |D| <= 2 %):", "",
              "| channel | S | at (A mm, f Hz) | D | at (A mm, f Hz) |", "|---|---:|---|---:|---|"]
    ok = True
    for c in CHANNELS:
        (dS, kS), (dD, kD) = worst[(c, "S")], worst[(c, "D")]
        ok &= abs(dS) <= 0.005 and abs(dD) <= 0.02
        at = lambda k: "-" if k is None else f"({k[0] * 1e3:.4g}, {k[1]:g})"
        lines.append(f"| {c} | {dS:+.3%} | {at(kS)} | {dD:+.3%} | {at(kD)} |")
    n = len(set(base) & set(scaled))
    lines += ["", f"Points compared: {n}. Sum of the points' wall times: unscaled {tw[0]:.0f} s, scaled {tw[1]:.0f} s "
              f"({tw[0] / max(tw[1], 1e-9):.2f}x); this run's sweeps took {walls['unscaled']:.0f} s and "
              f"{walls['scaled']:.0f} s of wall time (a resumed sweep counts only what it computed).",
              f"Goal met: {'yes' if ok else 'no'}."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
