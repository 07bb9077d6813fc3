"""Is the default surface smooth in frequency, steady, and does a finer grid resolve what is not?

Not a test; run::

    python benchmarks/surface_smoothness.py [--workers 2] [--out benchmarks/results/surface_smoothness.md]

Two streams on the default sweep grid (``leafspring sweep``'s defaults), each point a ``cyclic_point`` as in a
sweep (cycle limit ``fem.rig.damping.cycle_limit``, stops when steady):

* before: the former rules, structural damping mass-proportional only (``[damping] upper_frequency = 0``:
  ratio 0.0048 at 50 Hz, falling as 1/f) and S, D on the unfiltered clamp force;
* after: the defaults, damping 0.0048 over 50-250 Hz (``fem.rig.damping``) and S, D on the force low-passed at
  ``fem.metrics.loops.FORCE_CUTOFF`` (the rig's force channel filter).

For each stream: the share of steady points, and every step between neighbouring frequencies of S or D above
STEP (3 %); a change of D is judged relative to max(|D|, ``fem.metrics.loops.D_FLOOR``), as the steadiness test
judges it (a stuck loop's D is near 0, and its relative changes mean nothing). Every such step of the after stream is refined on a 4x finer frequency grid (three points between
the two neighbours): it counts as resolved when no step on the finer grid is above STEP (a real variation,
e.g. the flank of a resonance, spread over the finer points), as unresolved otherwise. The filter's cut-off
was chosen on the frequency scan at A = 6.73 mm (``loop_ringing.py``), which is also a row of the default grid;
the counts are given with and without that row. Each point's summary is kept under ``--cache`` (one JSON
file a point, written atomically), so an interrupted run resumes and a rerun only evaluates.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("surface_smoothness.md", "surface_smoothness.png")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402

from leafspring.executor import run_tasks  # noqa: E402
from leafspring.fem.metrics.loops import D_FLOOR  # noqa: E402
from leafspring.fem.rig import cyclic_point  # noqa: E402
from leafspring.io import write_json  # noqa: E402
from leafspring.fem.spring import load_spring  # noqa: E402
from leafspring.fem.sweep_commands import DEFAULT_AMPLITUDES, DEFAULT_FREQUENCIES, parse_grid  # noqa: E402
from leafspring.progress import Progress  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STEP = 0.03  # a neighbour step of S or D above 3 % (issue 12)
CHOSEN_ON = 0.00673  # [m] the amplitude of the scan the force filter was chosen on
FINER = 4  # refinement of the frequency grid for every step above STEP


def _metrics(summary, filtered):
    """(S [N/m], D [-], steady) of a cyclic point's summary, on the filtered or the unfiltered force."""
    x0, E = summary["amplitude_m"], summary["loop_energy_J"]
    S = summary["stiffness_N_per_m"] if filtered else summary["stiffness_unfiltered_N_per_m"]
    return S, E / (S * x0 * x0), bool(summary["steady"])


def _run(text, points, workers, label, cache):
    out = {}
    path = {p: cache / f"A{p[0]:.6g}_f{p[1]:.6g}.json" for p in points}
    for p in points:
        if path[p].is_file():
            out[p] = json.loads(path[p].read_text())
    todo = [p for p in points if p not in out]
    prog = Progress(len(todo), f"{label} ({len(points) - len(todo)} cached)")

    def finished(item, outcome):
        out[item] = outcome()
        write_json(path[item], out[item])
        prog.update()

    if todo:
        run_tasks([((A, f), cyclic_point, (text, A, f), None) for A, f in todo], finished, workers=workers)
    prog.close()
    return out


def _step(q, a, b):
    """Relative step from a to b of S (``q`` "S") or D (``q`` "D", relative to max(|a|, D_FLOOR))."""
    return b / a - 1.0 if q == "S" else (b - a) / max(abs(a), D_FLOOR)


def _steps(table, amplitudes, frequencies, filtered):
    """Every neighbour step above STEP: list of (A, f_lo, f_hi, quantity, relative step)."""
    steps = []
    for A in amplitudes:
        for f0, f1 in zip(frequencies[:-1], frequencies[1:]):
            a, b = _metrics(table[(A, f0)], filtered), _metrics(table[(A, f1)], filtered)
            for q, i in (("S", 0), ("D", 1)):
                r = _step(q, a[i], b[i])
                if abs(r) > STEP:
                    steps.append((A, f0, f1, q, r))
    return steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--amplitudes", nargs="+", default=DEFAULT_AMPLITUDES)
    ap.add_argument("--frequencies", nargs="+", default=DEFAULT_FREQUENCIES)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "surface_smoothness.md"))
    ap.add_argument("--cache", default=str(ROOT / "results" / "surface_smoothness"),
                    help="folder of the points' summaries (resumes; default results/surface_smoothness)")
    a = ap.parse_args()
    cache = Path(a.cache)
    amplitudes = parse_grid(a.amplitudes, "amplitudes", "m")
    frequencies = parse_grid(a.frequencies, "frequencies", "Hz")
    after = load_spring()
    before = replace(after, damping_upper_frequency=0.0)
    grid = [(A, f) for A in amplitudes for f in frequencies]
    streams = {"before": (before, False), "after": (after, True)}
    tables, steps = {}, {}
    for name, (spec, filtered) in streams.items():
        tables[name] = _run(spec.to_toml(), grid, a.workers, f"{name}: {len(grid)} points",
                            cache / f"{name}_{spec.content_hash()}")
        steps[name] = _steps(tables[name], amplitudes, frequencies, filtered)

    # refine every step of the after stream on a 4x finer frequency grid
    fine_pts = sorted({(A, f0 + k * (f1 - f0) / FINER) for A, f0, f1, _, _ in steps["after"] for k in range(1, FINER)})
    fine = (_run(after.to_toml(), fine_pts, a.workers, f"refinement: {len(fine_pts)} points",
                 cache / f"after_{after.content_hash()}") if fine_pts else {})
    verdicts = []
    for A, f0, f1, q, r in steps["after"]:
        fs = [f0 + k * (f1 - f0) / FINER for k in range(FINER + 1)]
        vals = [_metrics((tables["after"] | fine)[(A, f)], True)[0 if q == "S" else 1] for f in fs]
        worst = max(abs(_step(q, v0, v1)) for v0, v1 in zip(vals[:-1], vals[1:]))
        verdicts.append((A, f0, f1, q, r, worst, worst <= STEP))

    def count(name, exclude_chosen):
        sel = [s for s in steps[name] if not (exclude_chosen and math.isclose(s[0], CHOSEN_ON, rel_tol=1e-3))]
        return len(sel)

    n_rows = len(amplitudes)
    has_chosen = any(math.isclose(A, CHOSEN_ON, rel_tol=1e-3) for A in amplitudes)
    lines = ["# Surface smoothness and steadiness on the default grid: before and after", "",
             f"Grid: {n_rows} amplitudes x {len(frequencies)} frequencies = {len(grid)} points; a step is a change of S "
             f"or D above {STEP:.0%} between neighbouring frequencies of one amplitude (D: relative to "
             f"max(|D|, {D_FLOOR}), as in the steadiness test).", "",
             "| stream | damping | force for S, D | steady | steps > 3 % (all rows) | steps > 3 % "
             f"(without A = {CHOSEN_ON * 1e3:g} mm) |",
             "|---|---|---|---|---|---|"]
    for name, (spec, filtered) in streams.items():
        steady = sum(_metrics(s, filtered)[2] for s in tables[name].values())
        band = ("mass-proportional, 0.0048 at 50 Hz" if spec.damping_upper_frequency == 0
                else f"0.0048 over {spec.damping_frequency:g}-{spec.damping_upper_frequency:g} Hz")
        force = "low-passed at 100 Hz" if filtered else "unfiltered"
        lines.append(f"| {name} | {band} | {force} | {steady}/{len(grid)} ({steady / len(grid):.1%}) | "
                     f"{count(name, False)} | {count(name, True) if has_chosen else '-'} |")
    lines += ["", "## Steps above 3 % of the after stream, refined on a 4x finer frequency grid", ""]
    if verdicts:
        lines += ["| A [mm] | f [Hz] | quantity | step | largest step on the finer grid | resolved |",
                  "|---|---|---|---|---|---|"]
        for A, f0, f1, q, r, worst, ok in verdicts:
            lines.append(f"| {A * 1e3:.3g} | {f0:g}-{f1:g} | {q} | {r:+.1%} | {worst:.1%} | {ok} |")
    else:
        lines.append("None.")
    lines += ["", "## Steps above 3 % of the before stream", ""]
    lines += ["| A [mm] | f [Hz] | quantity | step |", "|---|---|---|---|"]
    lines += [f"| {A * 1e3:.3g} | {f0:g}-{f1:g} | {q} | {r:+.1%} |" for A, f0, f1, q, r in steps["before"]]
    emit(lines + [""], a.out)
    flagged = {A for A, *_ in steps["after"]}
    plot(tables, fine, amplitudes, frequencies, flagged, Path(a.out).with_suffix(".png"))


def plot(tables, fine, amplitudes, frequencies, flagged, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # the amplitudes where the loop slips (S, D vary with f there) and every one with a step above STEP
    rows = [A for A in amplitudes if A >= 1e-3 or A in flagged]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for col, (name, filtered) in enumerate((("before", False), ("after", True))):
        for A in rows:
            S = [_metrics(tables[name][(A, f)], filtered)[0] / 1e6 for f in frequencies]
            D = [_metrics(tables[name][(A, f)], filtered)[1] for f in frequencies]
            line, = axes[0, col].plot(frequencies, S, "o-", ms=3, label=f"A = {A * 1e3:.3g} mm")
            axes[1, col].plot(frequencies, D, "o-", ms=3, color=line.get_color())
            if name == "after":
                fk = sorted(f for (a_, f) in fine if a_ == A)
                if fk:
                    axes[0, col].plot(fk, [_metrics(fine[(A, f)], True)[0] / 1e6 for f in fk], "x",
                                      color=line.get_color())
                    axes[1, col].plot(fk, [_metrics(fine[(A, f)], True)[1] for f in fk], "x",
                                      color=line.get_color())
        axes[0, col].set_title(f"{name}: " + ("damping 50-250 Hz, force low-passed at 100 Hz (x: 4x finer grid)"
                                              if filtered else "mass-proportional damping, unfiltered force"),
                               fontsize=9)
        axes[1, col].set_xlabel("frequency [Hz]")
    axes[0, 0].set_ylabel("S [kN/mm]")
    axes[1, 0].set_ylabel("D [-]")
    axes[0, 1].legend(fontsize=7, ncol=2)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
