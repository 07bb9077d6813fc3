"""The element rides of the ride comparison: the hysteretic element as every spring, on the comparison's rails.

Issue 21, item 4, case (c). Not a test; run::

    python benchmarks/element_rides.py [--element leafspring/data/reference-element.toml] [--duration 60] \\
        [--out benchmarks/results/element_rides.md]

Rails: classes 3, 4, 5 (paper Table 1, seed 0) at 10, 20, 30, 40 m/s, ``--duration`` seconds of ride each (the
rail 60 V + the wagon's length long), and the paper's Fig. 20 bump (1-cos, H = 20 mm, L = 1 m, 120 m of rail) at
the same speeds. Per ride: body-centre acceleration RMS and maximum, Sperling Wz, the bogies' acceleration RMS
(mean of the two), the spring-force RMS (one spring, mean of the four axles, about the preload), over every
step (``leafspring.vehicle.element.ride.simulate_element``). Also ``element_rides.csv`` beside the table.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("element_rides.md", "element_rides.csv")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

KEYS = ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz", "bogie_accel_rms_m_per_s2",
        "spring_force_rms_mean_N")


def rides(element, duration, classes=(3, 4, 5), speeds=(10.0, 20.0, 30.0, 40.0)):
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.model import WagonParams
    from leafspring.vehicle.track import BumpTrack, random_track

    L = WagonParams().length
    out = []
    for c in list(classes) + ["bump"]:
        for V in speeds:
            tr = BumpTrack(length=120.0) if c == "bump" else random_track(c, duration * V + L + 1.0, 0)
            r = simulate_element(tr, ElementRideConfig(speed=V, output_rate=50.0), element,
                                 duration=None if c == "bump" else duration)
            s = dict(r.summary)
            s["bogie_accel_rms_m_per_s2"] = 0.5 * (s["bogie1_accel_rms_m_per_s2"] + s["bogie2_accel_rms_m_per_s2"])
            out.append({"track": str(c), "speed_m_per_s": V, "duration_s": s["duration_s"],
                        **{k: s[k] for k in KEYS}})
            print(f"class {c} {V:g} m/s: " + ", ".join(f"{k} {s[k]:.4g}" for k in KEYS), flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--element", default=str(ROOT / "leafspring" / "data" / "reference-element.toml"))
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--out", default="benchmarks/results/element_rides.md")
    args = ap.parse_args(argv)
    from leafspring.io import write_csv
    from leafspring.vehicle.element import read_element

    el = read_element(args.element)
    rows = rides(el, args.duration)
    cols = ["track", "speed_m_per_s", "duration_s", *KEYS]
    write_csv(Path(args.out).with_suffix(".csv"), cols, [[r[k] for r in rows] for k in cols])
    lines = ["# Element rides (issue 21, item 4 case (c))", "",
             f"Element `{Path(args.element).name}` ({el.stiffness.size} sliders, stuck stiffness "
             f"{el.stuck_stiffness / 1e6:.3f} kN/mm, load gain {el.load_gain:g}); the sliders start in the preload "
             f"state. Rails of seed 0, {args.duration:g} s each; the bump: 120 m of rail.", "",
             "| rail | V [m/s] | T [s] | body RMS [m/s^2] | body max [m/s^2] | Wz | bogie RMS [m/s^2] | spring-force "
             "RMS [N] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['track']} | {r['speed_m_per_s']:g} | {r['duration_s']:.1f} | "
                     f"{r['body_accel_rms_m_per_s2']:.4f} | {r['body_accel_max_m_per_s2']:.4f} | {r['sperling_wz']:.3f} | "
                     f"{r['bogie_accel_rms_m_per_s2']:.4f} | {r['spring_force_rms_mean_N']:.0f} |")
    # the step: halving dt (1 ms -> 0.5 ms) on the hardest random case (class 3 at 40 m/s)
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.model import WagonParams
    from leafspring.vehicle.track import random_track

    tr = random_track(3, args.duration * 40.0 + WagonParams().length + 1.0, 0)
    a, b = (simulate_element(tr, ElementRideConfig(speed=40.0, dt=dt, output_rate=50.0), el,
                             duration=args.duration).summary for dt in (1e-3, 5e-4))
    lines += ["", "Step: class 3 at 40 m/s with dt = 0.5 ms instead of 1 ms moves body RMS by "
                  f"{a['body_accel_rms_m_per_s2'] / b['body_accel_rms_m_per_s2'] - 1:+.1e}, max by "
                  f"{a['body_accel_max_m_per_s2'] / b['body_accel_max_m_per_s2'] - 1:+.1e}, Wz by "
                  f"{a['sperling_wz'] / b['sperling_wz'] - 1:+.1e}, spring-force RMS by "
                  f"{a['spring_force_rms_mean_N'] / b['spring_force_rms_mean_N'] - 1:+.1e} (relative)."]
    emit(lines, args.out)


if __name__ == "__main__":
    main()
