"""A ride's files: ride.csv, k1c1.csv, track.csv and summary.json (and, through :mod:`.plots`, its figures).

:func:`write_ride` writes one :class:`leafspring.vehicle.ride.RideResult` (with its linear companion,
if any); :func:`describe_track` is the track's entry in summary.json.
"""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from leafspring.io import write_csv, write_json

from .model import N_AXLES
from .ride import RideResult
from .track import GRID_SPACING

__all__ = ["write_ride", "describe_track"]


def write_ride(result: RideResult, track, out_dir, *, companion: RideResult | None = None) -> dict:
    """Write ride.csv, k1c1.csv, track.csv, summary.json and the plots into ``out_dir``.

    ride.csv: the kept samples (the output rate); k1c1.csv: one row per k1/c1 update (the values
    in force from then on); track.csv: the rail at the output spacing V/rate (at least
    :data:`~leafspring.vehicle.track.GRID_SPACING`). ``companion``: the linear ride on the same
    track, overlaid in the Fig. 23-like plot. Returns the summary written.
    """
    from . import plots

    out = Path(out_dir)
    r = result
    # the outputs (model.output_matrices): accelerations [m/s^2], then the axle springs' extensions [m]
    cols = ["t_s"] + [f"{k}_m" if k.startswith("deflection_") else f"{k}_accel_m_per_s2" for k in r.outputs]
    write_csv(out / "ride.csv", cols, [r.t] + list(r.outputs.values()))
    uk = r.update_k1 if r.update_k1 is not None else r.k1
    uc = r.update_c1 if r.update_c1 is not None else r.c1
    ut = r.update_t if r.update_k1 is not None else r.t
    write_csv(out / "k1c1.csv", ["t_s"] + [f"k1_axle{a + 1}_N_per_m" for a in range(N_AXLES)]
              + [f"c1_axle{a + 1}_N_s_per_m" for a in range(N_AXLES)],
              [ut] + [uk[:, a] for a in range(N_AXLES)] + [uc[:, a] for a in range(N_AXLES)])
    spacing = GRID_SPACING
    if r.t.size > 1:
        spacing = max(GRID_SPACING, r.config.speed * float(r.t[1] - r.t[0]))
    x = np.arange(0.0, track.length, spacing)
    write_csv(out / "track.csv", ["x_m", "irregularity_m"], [x, track.profile(x)])
    summary = dict(r.summary)
    summary["config"] = asdict(r.config)
    summary["track"] = describe_track(track)
    if companion is not None:
        summary["linear_companion"] = {k: companion.summary[k] for k in
                                       ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz")}
    write_json(out / "summary.json", summary)
    plots.ride_figures(r, track, out, companion=companion)
    return summary


def describe_track(track) -> dict:
    """The track's type, length and defining parameters (class, seed, bump shape, ...) for summary.json."""
    d = {"type": type(track).__name__, "length_m": float(track.length)}
    for k in ("track_class", "seed", "convention", "constants", "method", "height", "bump_length", "position",
              "amplitude", "wavelength"):
        if hasattr(track, k):
            d[k] = getattr(track, k)
    if hasattr(track, "amplitudes"):
        d["n_lines"] = int(track.amplitudes.size)
        d["band_cycles_per_m"] = [float(track.frequencies[0]), float(track.frequencies[-1])]
    return d
