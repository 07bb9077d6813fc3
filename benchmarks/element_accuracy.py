"""The hysteretic spring element against FE cyclic tests, FE drives it was not fitted on, and CalculiX.

Issue 21, item 3. Not a test; run::

    python benchmarks/element_accuracy.py [--work results/element_bench] [--workers 2] \\
        [--out benchmarks/results/element.md]

1. Identification (``leafspring element``'s :func:`leafspring.vehicle.element.identify_element`): FE cyclic tests
   of the reference spring at 2 Hz, 12 amplitudes log-spaced 0.05-20 mm (cached in WORK/identify/fe), against
   the element's own loops (:meth:`SpringElement.loop_metrics`, same loop metrics): S and E per amplitude.
   Goals: S within 2 %, E within 10 %.
2. Drives it was not identified on, through the FE (:func:`leafspring.vehicle.fe.history.fe_history`: the clamp
   driven from the relaxed preload, the force on the rig's 100 Hz channel) and through the element (driven by
   the FE's own recorded clamp deflection):
   - two tones, 8 mm at 1.5 Hz plus 0.5 mm at 9 Hz (rising over the first 1.5 Hz period, then 2 periods): the
     small tone's velocity (28 mm/s) stays below the large one's (75 mm/s) except within 3 % of the period
     around the peaks, so it closes no minor loop; hence also 4 mm at 1 Hz plus 0.5 mm at 9 Hz (25 against
     28 mm/s: a minor loop of about 1 mm stroke every 9 Hz period, riding on the 8 mm stroke);
   - a stretch of the element ride's own axle-1 deflection (class 4, 20 m/s, seed 0, first 6 s; its sign
     turned to the rig's compression-positive convention, rising over the first 0.5 s).
   Force RMS error over the record after the rise, as a fraction of the FE force range (goal < 5 %); minor
   loops: every pair of consecutive reversals of the deflection (local extrema) less than 2 mm apart after the
   rise, secant stiffness dF/dx between them, element against FE (goal within 5 %: median and the share within).
3. The committed CalculiX loops (``benchmarks/calculix/results/loop_mu0.3_A*.csv``, read as
   ``benchmarks/accuracy_loops.py`` reads them: last cycle, ``fem.metrics.loops.loop_metrics``): S and E of the element's
   loop at the same amplitude against CalculiX's (1-15 mm; the 0.5 mm loop listed too).

The FE records are cached in WORK (npz), so a rerun only evaluates the element.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("element.md",)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

CCX = ROOT / "benchmarks" / "calculix" / "results"
MINOR_SPAN = 2e-3   # m: consecutive reversals closer than this are a minor loop's ...
MINOR_MIN = 1e-4    # m: ... and at least this far apart (below it the secant is the FE force channel's ripple)


def fe_record(work: Path, name: str, spec, deflection, duration):
    """The FE record of a drive, cached in WORK/name.npz."""
    from leafspring.vehicle.fe.history import fe_history

    path = work / f"{name}.npz"
    if path.exists():
        d = np.load(path)
        if "F_supports_filtered" in d.files:   # records of before the supports channel: recomputed
            return {k: d[k] for k in d.files}
    print(f"FE drive {name}: {duration:g} s ...", flush=True)
    rec = fe_history(spec, deflection, duration)
    np.savez(path.with_suffix(".tmp.npz"), **{k: np.asarray(v) for k, v in rec.items()})
    path.with_suffix(".tmp.npz").replace(path)
    return rec


def rise(t, T):
    return np.where(t < T, 0.5 * (1.0 - np.cos(np.pi * np.clip(t, 0, T) / T)), 1.0)


def compare_drive(el, rec, t_settle, channel="supports"):
    """Force RMS error / FE force range after t_settle, and the minor loops' secant stiffnesses, on the FE's
    ``channel`` (``actuator`` or ``supports``, each on the rig's 100 Hz channel)."""
    t, x = rec["t"], rec["x"]
    F = rec["F_filtered"] if channel == "actuator" else rec["F_supports_filtered"]
    v = np.gradient(x, t)
    Fe, _ = el.force_history(x, v, preloaded=True)      # the FE starts from its relaxed preload, loaded to it
    sel = t >= t_settle
    rng = float(np.ptp(F[sel]))
    rms = float(np.sqrt(np.mean((Fe[sel] - F[sel]) ** 2)))
    # reversals: sign changes of the deflection's increments (ignoring flat steps)
    dx = np.diff(x)
    sgn = np.sign(dx)
    nz = np.flatnonzero(sgn)
    rev = [nz[i] + 1 for i in range(1, nz.size) if sgn[nz[i]] != sgn[nz[i - 1]]]
    rev = [i for i in rev if t[i] >= t_settle]
    sec_fe, sec_el, spans = [], [], []
    for i, j in zip(rev[:-1], rev[1:]):
        span = abs(x[j] - x[i])
        if MINOR_MIN <= span < MINOR_SPAN:
            sec_fe.append((F[j] - F[i]) / (x[j] - x[i]))
            sec_el.append((Fe[j] - Fe[i]) / (x[j] - x[i]))
            spans.append(span)
    sec_fe, sec_el = np.array(sec_fe), np.array(sec_el)
    err = sec_el / sec_fe - 1 if sec_fe.size else np.array([np.nan])
    spans = np.array(spans)
    big = spans >= 3e-4
    return dict(range=rng, rms=rms, rel=rms / rng, n_minor=int(sec_fe.size), spans=spans,
                n_big=int(big.sum()), within_big=float(np.mean(np.abs(err[big]) <= 0.05)) if big.any() else math.nan,
                err_max_big=float(np.max(np.abs(err[big]))) if big.any() else math.nan,
                secant_fe=float(np.median(sec_fe)) if sec_fe.size else math.nan,
                secant_el=float(np.median(sec_el)) if sec_el.size else math.nan,
                err_median=float(np.median(err)), err_max=float(np.max(np.abs(err))),
                within=float(np.mean(np.abs(err) <= 0.05)), t=t, x=x, F=F, Fe=Fe,
                energy_balance_error=float(rec["energy_balance_error"]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", default="results/element_bench")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default="benchmarks/results/element.md")
    args = ap.parse_args(argv)
    from leafspring.fem.metrics.loops import loop_metrics
    from leafspring.fem.spring import load_spring
    from leafspring.gap.reference import read_loop_csv
    from leafspring.vehicle.element import identify_element

    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    spec = load_spring()
    el, table = identify_element(spec, work / "identify", workers=args.workers)
    el.write(work / "element.toml")
    el0, _ = identify_element(spec, work / "identify", workers=args.workers, load_gain=0.0)
    L = ["# The hysteretic spring element against the FE and CalculiX (reference spring)", "",
         f"Element: {el.stiffness.size} sliders (slip displacements "
         f"{', '.join(f'{1e3 * d:.3g}' for d in el.slip)} mm), k_inf {el.elastic_stiffness / 1e6:.4f} kN/mm, "
         f"stuck stiffness {el.stuck_stiffness / 1e6:.4f} kN/mm, c_s {el.damping:.3g} N s/m, slip limits "
         f"proportional to the spring's load: x max(0, 1 + g k_inf q / P), g = {el.load_gain:.3g} fitted to the "
         f"shape of the FE's 20 mm loop (its force within {el.info['load_gain_loop_rms_error']:.2%} RMS of the "
         f"range). Beside it in table 2 the same identification with constant slip limits (g = 0, exactly "
         f"Masing; `identify_element(..., load_gain=0)`).", "",
         "## 1. FE cyclic tests at 2 Hz (the identification's loops)", "",
         "| A [mm] | S FE [kN/mm] | S element | S error | E FE [J] | E element [J] | E error |",
         "|---|---|---|---|---|---|---|"]
    for r in table:
        L.append(f"| {1e3 * r['amplitude_m']:.3g} | {r['S_fe_N_per_m'] / 1e6:.4f} | {r['S_element_N_per_m'] / 1e6:.4f} "
                 f"| {r['S_error']:+.2%} | {r['E_fe_J']:.4g} | {r['E_element_J']:.4g} | {r['E_error']:+.2%} |")
    L += ["", f"Worst |S error| {max(abs(r['S_error']) for r in table):.2%} (goal 2 %), worst |E error| "
              f"{max(abs(r['E_error']) for r in table):.2%} (goal 10 %). Below 0.3 mm the FE loop is stuck (E is "
              f"its structural damping, carried by c_s).", ""]

    # 2. drives it was not identified on
    def two_tone(t):
        return rise(t, 1 / 1.5) * (8e-3 * np.sin(2 * np.pi * 1.5 * t) + 0.5e-3 * np.sin(2 * np.pi * 9.0 * t))

    def two_tone_minor(t):
        return rise(t, 1.0) * (4e-3 * np.sin(2 * np.pi * 1.0 * t) + 0.5e-3 * np.sin(2 * np.pi * 9.0 * t))

    drives = [("two_tone", "two tones: 8 mm at 1.5 Hz + 0.5 mm at 9 Hz", two_tone, 3.0 / 1.5, 1 / 1.5),
              ("two_tone_minor", "two tones: 4 mm at 1 Hz + 0.5 mm at 9 Hz", two_tone_minor, 3.0, 1.0)]
    ride_q = ride_history(el, work)
    tq = np.arange(ride_q.size) * 1e-3

    def ride_drive(t):
        return rise(t, 0.5) * np.interp(t, tq, -ride_q)

    drives.append(("ride_stretch", "element ride's axle-1 deflection, class 4, 20 m/s, 6 s", ride_drive, 6.0, 0.5))
    L += ["## 2. Drives it was not identified on (FE driven at its clamp, element driven by the FE's deflection)", "",
          "| drive | force range [kN] | force RMS error [N] | / range | minor loops | median secant FE "
          "[kN/mm] | element | median error | max error | within 5 % | strokes >= 0.3 mm: n, within 5 %, max | "
          "FE energy error |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    results = {}
    for name, label, fn, dur, settle in drives:
        rec = fe_record(work, name, spec, fn, dur)
        for channel, tag, e in (("actuator", f"g = {el.load_gain:.2g}", el), ("supports", f"g = {el.load_gain:.2g}", el),
                                ("supports", "g = 0", el0)):
            c = compare_drive(e, rec, settle, channel)
            if e is el and channel == "supports":
                results[name] = c
            L.append(f"| {label}, {tag}, FE {channel} | {c['range'] / 1e3:.2f} | {c['rms']:.0f} | {c['rel']:.2%} | {c['n_minor']} | "
                     f"{c['secant_fe'] / 1e6:.3f} | {c['secant_el'] / 1e6:.3f} | {c['err_median']:+.2%} | "
                     f"{c['err_max']:.2%} | {c['within']:.0%} | {c['n_big']}, {c['within_big']:.0%}, "
                     f"{c['err_max_big']:.1%} | {c['energy_balance_error']:.1e} |")
    L += ["", "Goals: force RMS error < 5 % of the force range; minor loops' secant stiffness within 5 %. Minor "
              f"loop: consecutive reversals of the deflection {MINOR_MIN * 1e3:g}-{MINOR_SPAN * 1e3:g} mm apart after the "
              "rise (secant dF/dx between them, the FE force on the 100 Hz channel). Both start from the preload "
              "state (the element's sliders at their loading slip limits, `SpringElement.preloaded`). FE actuator: "
              "the force at the driven clamp, which carries the spring's own inertia (clamp-side mass 48.7 kg: "
              "-m w^2 is -2.4 % of the stuck stiffness at 9 Hz, more at the ride's higher frequencies); FE supports: "
              "the force into the frame, the spring without its inertia, as the element stands for it in the ride "
              "(whose wagon carries the spring's mass in the axle and bogie, `force_channels.md`). The actuator rows "
              "are the comparison as first made; the supports rows the one the goal is scored on.", ""]

    # 3. CalculiX
    L += ["## 3. CalculiX loops (mu 0.3, quasi-static; `benchmarks/calculix/results/loop_mu0.3_A*.csv`)", "",
          "| A [mm] | S CalculiX [kN/mm] | S element | S error | E CalculiX [J] | E element [J] | E error |",
          "|---|---|---|---|---|---|---|"]
    worst_s = worst_e = 0.0
    for A in (0.5, 1, 2.5, 5, 10, 15):
        x, F = read_loop_csv(CCX / f"loop_mu0.3_A{A:g}mm.csv")
        m = loop_metrics(x, F, 1.0)
        me = el.loop_metrics(m.amplitude, 2.0)
        es, ee = me.stiffness / m.stiffness - 1, me.loop_energy / m.loop_energy - 1
        if A >= 1:
            worst_s, worst_e = max(worst_s, abs(es)), max(worst_e, abs(ee))
        L.append(f"| {A:g} | {m.stiffness / 1e6:.4f} | {me.stiffness / 1e6:.4f} | {es:+.2%} | {m.loop_energy:.4g} | "
                 f"{me.loop_energy:.4g} | {ee:+.2%} |")
    L += ["", f"1-15 mm: worst |S error| {worst_s:.2%} (goal 2 %), worst |E error| {worst_e:.2%} (goal 10 %). "
              "(0.5 mm: the FE itself is +6.7 % in E against CalculiX there, `accuracy_loops.md`.)", ""]
    plot(results, work / "element_drives.png")
    L.append(f"Plots of the drives: `{work / 'element_drives.png'}` (not committed).")
    emit(L, args.out)


def ride_history(el, work: Path):
    """The element ride's axle-1 extension at every step for the first 6 s (class 4, 20 m/s, seed 0)."""
    from leafspring.vehicle.element.ride import ElementRideConfig, simulate_element
    from leafspring.vehicle.track import random_track

    tr = random_track(4, 400.0, 0)
    r = simulate_element(tr, ElementRideConfig(speed=20.0, output_rate=None), el, duration=6.0)
    return np.asarray(r.outputs["deflection_axle1"])


def plot(results, path):
    from leafspring.io import save_figure
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 2, figsize=(12, 4 * len(results)))
    for row, (name, c) in zip(axes, results.items()):
        row[0].plot(c["t"], c["F"] / 1e3, lw=0.8, label="FE (100 Hz channel)")
        row[0].plot(c["t"], c["Fe"] / 1e3, lw=0.8, label="element", alpha=0.8)
        row[0].set_xlabel("t [s]")
        row[0].set_ylabel("force about the preload [kN]")
        row[0].set_title(name)
        row[1].plot(1e3 * c["x"], c["F"] / 1e3, lw=0.6, label="FE")
        row[1].plot(1e3 * c["x"], c["Fe"] / 1e3, lw=0.6, label="element", alpha=0.8)
        row[1].set_xlabel("deflection about the preload [mm]")
        for a in row:
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
    save_figure(fig, path)


if __name__ == "__main__":
    main()
