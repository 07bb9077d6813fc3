"""How far the linear, surface and element rides are from the FE spring in the loop.

Not a test; slow. Run::

    nice -n 10 python benchmarks/ride_comparison.py --surfaces benchmarks/results/ride_comparison_surfaces_supports \\
        [--classes 3 4 5] [--speeds 10 20 30 40] [--duration 60] [--bump-speeds 10 20] [--no-random]
        [--element FILE] [--out benchmarks/results/ride_comparison.md]

The surfaces of (b) in benchmarks/results/ride_comparison_surfaces_supports/ are a sweep of the reference spring on
the channel the wagon model needs, ``leafspring sweep --amplitudes log:0.00005:0.02:6 --frequencies 0.7 2 4 6 8 11
14 --force-channel supports --workers 2 --no-plots --out DIR`` (6 amplitudes 0.05-20 mm x 7 frequencies 0.7-14
Hz, covering what the rides track; its surfaces.json records the run); any sweep folder can be given instead.

Every case (a rail: class C at V m/s for --duration s, seed 0; or the paper's Fig. 20 bump, 20 mm x 1 m,
ridden to the end of its 120 m track) is ridden with

  (a) constant k1, c1 (the paper's linear case; the project's defaults 2.3e6 N/m, 1.5e4 N s/m per spring),
  (b) the surfaces and the STFT tracker (the paper's nonlinear case), (b-fp) the same with --fixed-point,
  (c) the hysteretic spring element, if ``--element FILE`` is given (through ``leafspring ride --element FILE``;
      the column stays empty otherwise),
  (d) the FE spring in the loop (``leafspring.vehicle.fe.loop``, the reference spring at 20 mm elements),

and the table gives body acceleration RMS and maximum, Sperling Wz, bogie acceleration RMS and spring-force
RMS of each, each against (d) in per cent. ride_comparison.png: body-acceleration PSDs (Welch) per case.
One FE ride of 60 s costs about 400 s of CPU per process on this machine (``benchmarks/results/ride_fe.md``),
so the full table (12 rails + the bump) takes hours on 2 cores: each case's results are stored in
benchmarks/results/ride_comparison_runs/ (small JSON, PSD included) and reused on a rerun; ``--cases`` runs a
subset by name, ``--stored-only`` writes the table of the cases already stored.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("ride_comparison.md", "ride_comparison.png", "ride_comparison_60s.md", "ride_comparison_60s.png",
           "ride_comparison_runs/",
           "ride_comparison_surfaces_*/")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "benchmarks" / "results" / "ride_comparison_runs"
METRICS = (("body_accel_rms_m_per_s2", "body RMS"), ("body_accel_max_m_per_s2", "body max"),
           ("sperling_wz", "Wz"), ("bogie_accel_rms_m_per_s2", "bogie RMS"), ("spring_force_rms_N", "force RMS"))
NPERSEG = 4096
CLASSES, SPEEDS = (3, 4, 5), (10.0, 20.0, 30.0, 40.0)  # the table's random rails: track classes x speeds [m/s]


def _psd(body, dt):
    from scipy.signal import welch

    body = np.asarray(body, dtype=float)
    f, p = welch(body, fs=1.0 / dt, nperseg=min(NPERSEG, body.size))
    keep = f <= 30.0
    return {"f_Hz": f[keep].tolist(), "psd": p[keep].tolist()}


def _track(case):
    from leafspring.vehicle.track import BumpTrack, random_track

    if case["kind"] == "bump":
        return BumpTrack()
    return random_track(case["class"], case["speed"] * case["duration"] + 60.0, case.get("seed", 0))


def _ride_linear_or_surfaces(case, mode, surfaces, fixed_point=False):
    from leafspring.vehicle.fe.loop import linear_ride_metrics
    from leafspring.vehicle.ride import RideConfig, simulate

    track = _track(case)
    if mode == "linear":
        cfg = RideConfig(speed=case["speed"], mode="linear", output_rate=None)
        res = simulate(track, cfg, duration=case.get("duration"))
    else:
        cfg = RideConfig(speed=case["speed"], mode="nonlinear", fixed_point=fixed_point, output_rate=None)
        res = simulate(track, cfg, surfaces, duration=case.get("duration"))
    s = {k: res.summary[k] for k in ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz")}
    s.update(linear_ride_metrics(res))
    s["psd"] = _psd(res.outputs["body_centre"], cfg.dt)
    return s


def _ride_fe(case, workers):
    from leafspring.vehicle.fe.loop import FERideConfig, ride_fe

    track = _track(case)
    res = ride_fe(track, FERideConfig(speed=case["speed"], workers=workers, output_rate=None),
                  duration=case.get("duration"))
    s = {k: res["summary"][k] for k in ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz",
                                        "bogie_accel_rms_m_per_s2", "spring_force_rms_N",
                                        "energy_balance_error_max", "wall_time_s", "cpu_time_s",
                                        "residual_extrapolation", "clamp_motion", "cpu_time_scope")}
    s["ride_s"] = res["summary"]["duration_s"]
    s["psd"] = _psd(res["body"], res["summary"]["dt_s"])
    return s


def _ride_element(case, element):
    """(c) the element ride (what ``leafspring ride --element FILE`` runs), over the same rail and ride time as
    the others, every step kept; bogie and spring-force RMS with the FE ride's definitions (the two bogies'
    RMS in quadrature; one spring's force about its preload, the four axles' RMS in quadrature). ``element``:
    an element file or a :class:`~leafspring.vehicle.element.SpringElement`."""
    from leafspring.vehicle.element import SpringElement, read_element
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element

    el = element if isinstance(element, SpringElement) else read_element(element)
    res = simulate_element(_track(case), ElementRideConfig(speed=case["speed"], output_rate=None), el,
                           duration=case.get("duration"))
    sm = res.summary
    s = {k: sm[k] for k in ("body_accel_rms_m_per_s2", "body_accel_max_m_per_s2", "sperling_wz")}
    s["bogie_accel_rms_m_per_s2"] = float(np.sqrt((sm["bogie1_accel_rms_m_per_s2"] ** 2
                                                   + sm["bogie2_accel_rms_m_per_s2"] ** 2) / 2))
    s["spring_force_rms_N"] = float(np.sqrt(np.mean(np.square(sm["spring_force_rms_N"]))))
    s["spring_force_rms_axle_N"] = [float(v) for v in sm["spring_force_rms_N"]]
    s["ride_s"] = sm["duration_s"]
    s["psd"] = _psd(res.outputs["body_centre"], sm["dt_s"])
    return s


def _cached(name, fn):
    from leafspring.io import write_json

    path = RUNS / f"{name}.json"
    if path.exists():
        return json.loads(path.read_text())
    RUNS.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    s = fn()
    s["bench_wall_s"] = time.perf_counter() - t0
    write_json(path, s)
    return s


def _case_name(case):
    if case["kind"] == "bump":
        return f"bump_v{case['speed']:g}"
    seed = case.get("seed", 0)
    return f"class{case['class']}_v{case['speed']:g}_{case['duration']:g}s" + (f"_seed{seed}" if seed else "")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surfaces", required=True, help="sweep folder (or its surfaces.csv) for (b)")
    ap.add_argument("--classes", type=int, nargs="+", default=list(CLASSES))
    ap.add_argument("--speeds", type=float, nargs="+", default=list(SPEEDS))
    ap.add_argument("--duration", type=float, default=60.0, help="ride time of the random rails [s]")
    ap.add_argument("--bump-speeds", type=float, nargs="*", default=[20.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0],
                    help="rail seeds of every random case (seed 0: the table's rails; others add _seedK to the name)")
    ap.add_argument("--no-random", action="store_true", help="the bump only")
    ap.add_argument("--element", default=None, help="element file for (c) (leafspring ride --element FILE)")
    ap.add_argument("--cases", nargs="+", default=None, metavar="NAME",
                    help="only these of the cases above, by name (class4_v20_60s, bump_v20, ...)")
    ap.add_argument("--stored-only", action="store_true",
                    help="the table of the cases whose rides are all stored; run nothing")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "ride_comparison.md"))
    a = ap.parse_args(argv)

    from leafspring.fem.surfaces import load

    surf = load(a.surfaces)
    import hashlib

    # (b)'s stored results are keyed by the surfaces they were ridden on
    tag = hashlib.sha256(b"".join(np.ascontiguousarray(v, dtype=float).tobytes() for _, v in
                                  sorted(surf.grids.items()))).hexdigest()[:8]
    cases = [] if a.no_random else [{"kind": "rail", "class": c, "speed": v, "duration": a.duration, "seed": s}
                                     for c in a.classes for v in a.speeds for s in a.seeds]
    cases += [{"kind": "bump", "speed": v} for v in a.bump_speeds]
    if a.cases:
        unknown = sorted(set(a.cases) - {_case_name(c) for c in cases})
        if unknown:
            ap.error(f"--cases: {', '.join(unknown)} not among the cases of --classes/--speeds/--duration/"
                     f"--bump-speeds ({', '.join(_case_name(c) for c in cases)})")
        cases = [c for c in cases if _case_name(c) in a.cases]
    rides = {}
    for case in cases:
        name = _case_name(case)
        # each ride of the case: its stored run's name and how to make it (one list for both uses)
        runs = {"a": (name + "_a", lambda: _ride_linear_or_surfaces(case, "linear", surf)),
                "b": (name + f"_b_{tag}", lambda: _ride_linear_or_surfaces(case, "nonlinear", surf)),
                "b-fp": (name + f"_bfp_{tag}", lambda: _ride_linear_or_surfaces(case, "nonlinear", surf, True))}
        if a.element:
            runs["c"] = (name + "_c", lambda: _ride_element(case, a.element))
        runs["d"] = (name + "_d", lambda: _ride_fe(case, a.workers))
        if a.stored_only and not all((RUNS / f"{key}.json").exists() for key, _ in runs.values()):
            continue
        rides[name] = {m: _cached(key, make) for m, (key, make) in runs.items()}
        print(f"{name}: done", file=sys.stderr, flush=True)
    if not rides:
        ap.error("no case has all its rides stored in " + str(RUNS) + " (run without --stored-only)")

    models = ["a", "b", "b-fp", "c", "d"]
    label = {"a": "(a) linear", "b": "(b) surfaces", "b-fp": "(b) surfaces, fixed point", "c": "(c) element",
             "d": "(d) FE in the loop"}
    lines = ["# The linear and surface rides against the FE spring in the loop", "",
             f"Surfaces: `{a.surfaces}`. (d): the reference spring (mu = 0.3, 20 mm elements), supports channel, "
             f"exchange step 1 ms. Each cell: the value, and in brackets the difference from (d) in per cent. "
             f"(c) empty: not run (give --element FILE).", ""]
    for key, title in METRICS:
        lines += [f"## {title}", "", "| case | " + " | ".join(label[m] for m in models) + " |",
                  "|---|" + "---:|" * len(models)]
        for name, r in rides.items():
            ref = r["d"][key]
            cells = []
            for m in models:
                if m not in r or key not in r[m]:
                    cells.append("")
                    continue
                v = r[m][key]
                cells.append(f"{v:.4g}" if m == "d" else f"{v:.4g} ({100 * (v / ref - 1):+.1f} %)")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["FE energy-balance error (max of the 4 springs) and cost of (d):", "",
              "| case | energy-balance error | wall [s] | CPU per process [s] | coupling (residual, clamp motion) |",
              "|---|---:|---:|---|---|"]
    scoped = {n for n, r in rides.items() if r["d"].get("cpu_time_scope") == "ride"}
    for name, r in rides.items():
        d = r["d"]
        cpu = d["cpu_time_s"] if name in scoped else ["-"] + d["cpu_time_s"][1:]
        lines.append(f"| {name} | {d['energy_balance_error_max']:.1e} | {d['wall_time_s']:.0f} | "
                     f"{', '.join(c if isinstance(c, str) else f'{c:.0f}' for c in cpu)} | "
                     f"{d.get('residual_extrapolation', '?')}, {d.get('clamp_motion', '?')} |")
    lines += ["", "CPU per process: this process first (its springs), then the worker's, over the ride. \"-\": "
              "not known for rides stored before the ride's own CPU was recorded (that figure included the "
              "script's earlier work in the same process); the worker's is the ride's.", ""]
    # what the full table costs, from the stored (d) rides' CPU per ride second of their busiest known process
    rates = [max(r["d"]["cpu_time_s"] if n in scoped else r["d"]["cpu_time_s"][1:]) / r["d"]["ride_s"]
             for n, r in rides.items() if "ride_s" in r["d"]]
    rate = float(np.median(rates)) if rates else None
    if rate is not None:
        full = 12 * a.duration + 107.6 / 20.0
        lines += [f"Ran: {', '.join(rides)}. The full table (classes 3, 4, 5 x 10, 20, 30, 40 m/s x {a.duration:g} s, "
                  f"and the bump at 20 m/s) is {full:.0f} s of FE ride; at {rate:.1f} s of CPU per ride second "
                  f"in the busiest process (the median of the rides above) that is about "
                  f"{full * rate / 3600:.1f} h on 2 free cores.", ""]
    lines += _summary(rides, models, label)
    lines += _ensembles(rides, models, label)
    table_rails = {n: r for n, r in rides.items() if "_seed" not in n}   # the PSDs of the table's rails
    if table_rails:
        _plot(table_rails, label, Path(a.out).with_suffix(".png"))
    lines.append(f"Body-acceleration PSDs: `{Path(a.out).with_suffix('.png').name}`.")
    emit(lines, a.out)
    return 0


#: the metrics of the summaries (key, title)
SUMMARY_KEYS = (("body_accel_rms_m_per_s2", "body RMS"), ("sperling_wz", "Wz"), ("spring_force_rms_N", "spring-force RMS"))


def _ensemble_rel(rides, names, m, key):
    """Ride ``m``'s mean of ``key`` over the rails ``names`` against (d)'s mean over them, in per cent (None if
    a ride lacks it)."""
    if not all(m in rides[n] and key in rides[n][m] for n in names):
        return None
    return 100 * (np.mean([rides[n][m][key] for n in names]) / np.mean([rides[n]["d"][key] for n in names]) - 1)


def _summary(rides, models, label, groups=None, head=None):
    """The range over the random rails of each ride's difference from (d), and the bump's, per metric: the
    summary that README and the user guide quote (written here, not typed there). ``groups``: a rail's name ->
    the rails whose ensemble mean stands for it (:func:`_ensembles`); ``head``: the section's title and text."""
    groups = groups or {}
    rails = [n for n in rides if not n.startswith("bump") and "_seed" not in n]
    bumps = [n for n in rides if n.startswith("bump")]
    out = head or ["## Summary: each ride against (d)", "",
                   f"Range over the random rails run ({', '.join(rails)}; seed 0 each); in brackets the bump "
                   f"({', '.join(bumps)}).", ""]
    out = out + ["| ride | " + " | ".join(t for _, t in SUMMARY_KEYS) + " |", "|---|" + "---|" * len(SUMMARY_KEYS)]
    for m in models:
        if m == "d":
            continue
        cells = []
        for key, _ in SUMMARY_KEYS:
            vr = [v for v in (_ensemble_rel(rides, groups.get(n, [n]), m, key) for n in rails) if v is not None]
            vb = [v for v in (_ensemble_rel(rides, [n], m, key) for n in bumps) if v is not None]
            cell = f"{min(vr):+.1f} … {max(vr):+.1f} %" if vr else ""
            if vb:
                cell += f" (bump {', '.join(f'{v:+.1f} %' for v in vb)})"
            cells.append(cell)
        out.append(f"| {label[m]} | " + " | ".join(cells) + " |")
    return out + [""]


def _ensembles(rides, models, label):
    """Cases ridden on several rails (seed 0 and ``--seeds``): each ride's ensemble mean of every metric against
    (d)'s ensemble mean over the same rails, and the range of the rails' own differences. A random rail's
    ride statistic is an estimate of the ensemble's; where one rail's difference from (d) moves by more than
    the bound from rail to rail, the ensemble mean is what a spring model can be held to."""
    groups = {}
    for n in rides:
        if not n.startswith("bump"):
            groups.setdefault(n.split("_seed")[0], []).append(n)
    groups = {g: ns for g, ns in groups.items() if len(ns) > 1}
    if not groups:
        return []
    out = ["## Ensembles of rails", "",
           "Cases ridden on several rails of the same class and speed (seed 0 and others; every ride on the same "
           "rails). Each cell: the ride's mean over the rails against (d)'s mean over the same rails, in per "
           "cent; in brackets the same over the rails other than seed 0 (the table's rail, on which the case "
           "was found ill-conditioned), then the range of the single rails' differences and the standard error of "
           "their mean (their sample standard deviation over the square root of the number of rails).", ""]
    for g, ns in groups.items():
        out += [f"### {g}: {len(ns)} rails ({', '.join(ns)})", "",
                "| ride | " + " | ".join(t for _, t in SUMMARY_KEYS) + " |", "|---|" + "---|" * len(SUMMARY_KEYS)]
        fresh = [n for n in ns if "_seed" in n]   # the rails other than the table's seed 0
        for m in models:
            if m == "d" or not all(m in rides[n] for n in ns):
                continue
            cells = []
            for key, _ in SUMMARY_KEYS:
                each = [_ensemble_rel(rides, [n], m, key) for n in ns]
                se = np.std(each, ddof=1) / np.sqrt(len(each))   # the mean's sampling error over rails
                cells.append(f"{_ensemble_rel(rides, ns, m, key):+.1f} % ({_ensemble_rel(rides, fresh, m, key):+.1f} % "
                             f"without seed 0; {min(each):+.1f} … {max(each):+.1f} %, s.e. {se:.1f} %)")
            out.append(f"| {label[m]} | " + " | ".join(cells) + " |")
        out.append("")
    # the summary again, each case with several rails taken as its ensemble (the seed-0 rail alone above)
    head = ["### Summary with the ensembles", "",
            f"Range over the random rails as in the summary above, each of {', '.join(groups)} taken as the mean "
            "over its rails instead of its seed-0 rail; in brackets the bump.", ""]
    return out + _summary(rides, models, label, groups, head)


def _plot(rides, label, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from leafspring.io import save_figure

    n = len(rides)
    cols = min(4, n)   # the four speeds of a rail class side by side
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.3 * rows), squeeze=False, layout="constrained")
    for k, (ax, (name, r)) in enumerate(zip(axes.flat, rides.items())):
        for m in ("a", "b", "b-fp", "c", "d"):
            if m in r and "psd" in r[m]:
                ax.semilogy(r[m]["psd"]["f_Hz"], r[m]["psd"]["psd"], lw=1.4 if m == "d" else 0.9, label=label[m],
                            color="k" if m == "d" else None)
        ax.set_title(name, fontsize=9)
        if k >= n - cols:
            ax.set_xlabel("f [Hz]", fontsize=8)
        if k % cols == 0:
            ax.set_ylabel("body accel PSD\n[(m/s$^2$)$^2$/Hz]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlim(0, 30)
        top = max(max(r[m]["psd"]["psd"]) for m in r if "psd" in r[m])
        ax.set_ylim(top * 1e-8, top * 3)   # eight decades: the linear ride's spectrum ends where the rail's does
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_axis_off()
    handles, labels = axes.flat[0].get_legend_handles_labels()
    (axes.flat[n] if n < rows * cols else axes.flat[0]).legend(handles, labels, fontsize=8, loc="center")
    save_figure(fig, path, dpi=90)   # a committed figure of 13 panels: kept to a few hundred kB


if __name__ == "__main__":
    sys.exit(main())
