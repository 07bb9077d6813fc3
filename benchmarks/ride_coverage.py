"""How much of a ride's tracked time lies outside the surfaces' grid, class 4 at 10-40 m/s.

Issue 10. Not a test; run::

    leafspring sweep --workers 2 --out results/default_sweep          # the default grid
    python benchmarks/ride_coverage.py --surfaces results/default_sweep [--out benchmarks/results/ride_coverage.md]

For each track class and speed (default class 4 at 10, 20, 30, 40 m/s; 1000 m, seed 0) a nonlinear ride with
the surfaces: the fraction of the tracked time whose amplitude or frequency lies outside the grid (held at its
edge values there), and the tracked amplitude and frequency (1st / 50th / 99th percentile).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("ride_coverage.md",)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surfaces", required=True, help="sweep folder (or its surfaces.csv)")
    ap.add_argument("--classes", type=int, nargs="+", default=[4], help="track classes (default 4)")
    ap.add_argument("--speeds", type=float, nargs="+", default=[10.0, 20.0, 30.0, 40.0], help="speeds [m/s]")
    ap.add_argument("--length", type=float, default=1000.0, help="track length [m] (default 1000)")
    ap.add_argument("--seed", type=int, default=0, help="rail seed (default 0)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "ride_coverage.md"))
    a = ap.parse_args()

    from leafspring.fem.surfaces import load
    from leafspring.vehicle.ride import RideConfig, simulate
    from leafspring.vehicle.track import random_track

    surf = load(a.surfaces)
    A, f = surf.amplitudes, surf.frequencies
    lines = ["# Ride coverage of the surfaces' grid", "", f"`{' '.join(['python', *sys.argv])}`", "",
             f"Grid: {A.size} amplitudes {A[0] * 1e3:g}-{A[-1] * 1e3:g} mm x {f.size} frequencies {f[0]:g}-{f[-1]:g} Hz "
             f"({surf.source}). Nonlinear rides, {a.length:g} m, seed {a.seed}.", "",
             "| class | speed [m/s] | tracked time outside the grid | tracked A 1 / 50 / 99 % [mm] | "
             "tracked f 1 / 50 / 99 % [Hz] |", "|---|---|---|---|---|"]
    for c in a.classes:
        track = random_track(c, a.length, a.seed)
        for v in a.speeds:
            r = simulate(track, RideConfig(speed=v, mode="nonlinear"), surf)
            amp, fr = r.update_amp, r.update_freq
            good = np.isfinite(amp) & np.isfinite(fr)
            pa = np.percentile(amp[good], [1, 50, 99]) * 1e3
            pf = np.percentile(fr[good], [1, 50, 99])
            lines.append(f"| {c} | {v:g} | {100 * r.summary['tracker_outside_grid_fraction']:.1f} % | "
                         f"{pa[0]:.3f} / {pa[1]:.3f} / {pa[2]:.3f} | {pf[0]:.2f} / {pf[1]:.2f} / {pf[2]:.2f} |")
    emit(lines + [""], a.out)


if __name__ == "__main__":
    main()
