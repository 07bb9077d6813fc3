"""Cyclic loops about the preload against the independent CalculiX continuum; what causes the gap.

Issue 10. Not a test; run::

    python benchmarks/accuracy_loops.py [--workers 2] [--out benchmarks/results/accuracy_loops.md]
    python benchmarks/accuracy_loops.py --causes [--out benchmarks/results/accuracy_loops_causes.md]
    python benchmarks/accuracy_loops.py --scaled [--out benchmarks/results/accuracy_loops_scaled.md]
    python benchmarks/accuracy_loops.py --spring leafspring/data/asymmetric-spring.toml --sizes 0.02
    python benchmarks/accuracy_loops.py --sizes 0.03 0.04 --out benchmarks/results/accuracy_loops_coarse.md

For every (mu, A) that ``benchmarks/calculix/results/loops_summary.csv`` holds (mu 0.2, 0.3, 0.4; A 0.5, 1, 2.5,
5, 10, 15 mm), leafspring's ``cyclic_test`` at 2 Hz (its inertia effect on S and E is below 0.1 % there:
``benchmarks/results/accuracy_cyclic.md``) on two meshes (20 and 10 mm elements) beside CalculiX's quasi-static
loop: dynamic stiffness S = F0/x0, loop energy E, D = E/(F0 x0) and the stuck stiffness after the top reversal
(``fem.metrics.loops.stuck_stiffness``: secant over the first 0.5 mm of the unloading branch), all computed by the same
functions from both codes' last cycle, and leafspring's energy-balance error. Also plots the loops
(``accuracy_loops.png``).

``--causes``: what each candidate cause of the stick / micro-slip gap contributes, at A = 1 and 2.5 mm,
mu = 0.3: the liner pad as part of its leaf's section (``bonded_liners``), the contact penalty
(``contact_dt_shrink``: the stable step shrinks to that fraction, the penalty grows accordingly) and the mesh.
These rows use leafspring's quasi-static loop (``fem.rig.quasi_static_loop``, dynamic relaxation at every
increment), CalculiX's own protocol, so that a stiffer penalty is judged by its statics: in the explicit
cyclic test a penalty ~80 times the default (step 0.32 us) makes the contact chatter and the 1 mm loop softer
(S -11 %), an artefact of the explicit penalty, not of the stuck state.

``--spring FILE``: a spring meshed whole against its CalculiX full-spring loops
(``benchmarks/calculix/results/<tag>/``, ``run.py loops --spring FILE``), to ``accuracy_loops_<tag>.md``.

``--scaled``: the sweep's points as ``leafspring sweep`` runs them by default (below 2 Hz every mass x M =
min((2 Hz / f)^2, 4), see ``fem.rig.cyclic.mass_scale``; up to 5 Hz the horizontal masses x 4 more; the assembled
step bound) against the same CalculiX loops, beside the rig command's 2 Hz test, at mu 0.3 (``--mus``) and 0.5,
1 (``--frequencies``), 2 and 5 Hz, 20 mm elements. The scaled points are otherwise only compared with the
unscaled FE (``benchmarks/mass_scaling.py``, ``benchmarks/bench_sweep_speed.py --full``); this is their check
against an independent code.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

#: what this script keeps under benchmarks/results/ (file names, * for a run's tag; the user guide's benchmark
#: list is written from this)
RESULTS = ("accuracy_loops.md", "accuracy_loops.png", "accuracy_loops_causes.md", "accuracy_loops_scaled.md",
           "accuracy_loops_asymmetric.md", "accuracy_loops_asymmetric.png", "accuracy_loops_coarse.md",
           "accuracy_loops_coarse.png")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _table import emit  # noqa: E402
from bench_gap_independent import ccx_tag as spring_tag  # noqa: E402  (the CalculiX results' name of a spring file)

CCX = ROOT / "benchmarks" / "calculix" / "results"
FREQUENCY = 2.0  # [Hz] the rig frequency of the comparison (issue 10)
SIZES = (0.02, 0.01)  # [m] the default mesh and one twice as fine


def ccx_folder(spring=None):
    """Where the CalculiX loops of ``spring`` are: results/ for the reference, results/<tag>/ for a whole spring."""
    return CCX if spring is None else CCX / spring_tag(spring)


def scaled_bound(summary) -> float:
    """The stiffness share the point's selectively scaled inertia can add: all its scales' where it has more than the
    horizontal one (``selective_inertia_bound_fraction``), else the horizontal one's (0 without)."""
    return summary.get("selective_inertia_bound_fraction", summary.get("horizontal_inertia_bound_fraction", 0.0))


def ccx_loops(spring=None):
    """{(mu, A): dict(S, E, D, kst, x, F)} of the stored CalculiX loops (last cycle)."""
    from leafspring.fem.metrics.loops import loop_metrics, stuck_stiffness
    from leafspring.gap.reference import read_loop_csv

    out = {}
    folder = ccx_folder(spring)
    with open(folder / "loops_summary.csv") as fh:
        for r in csv.DictReader(fh):
            mu, A = float(r["mu"]), float(r["amplitude_m"])
            x, F = read_loop_csv(folder / f"loop_mu{mu:g}_A{A * 1e3:g}mm.csv")
            m = loop_metrics(x, F, 1.0)
            out[(mu, A)] = dict(S=m.stiffness, E=m.loop_energy, D=m.damping, kst=stuck_stiffness(x, F), x=x, F=F)
    return out


QS_STEPS = 160  # quasi-static loop increments per cycle (the stuck secant spans >= 10 of them at 1 mm)


def leafspring_loop(mu, A, settings_kw, protocol="cyclic", frequency=FREQUENCY, mass_scaling_frequency=None,
                    spring=None, options=None):
    """leafspring's cyclic test at ``frequency`` (default 2 Hz; ``mass_scaling_frequency`` and ``options``, more
    keywords, as in ``cyclic_test``) or, ``protocol="quasi-static"``, its quasi-static loop: metrics of the last
    cycle, energy error, wall time, the loop. ``spring``: a spring file (default the reference)."""
    from leafspring.fem.assembly.assemble import SolverSettings, assemble
    from leafspring.fem.solver.explicit import ExplicitSolver
    from leafspring.fem.metrics.loops import loop_metrics, stuck_stiffness
    from leafspring.fem.rig import cyclic_test, quasi_static_loop
    from leafspring.fem.spring import load_spring

    spec, settings = load_spring(spring).with_friction(mu), SolverSettings(**settings_kw)
    t0 = time.perf_counter()
    if protocol == "quasi-static":
        x, F, _ = quasi_static_loop(spec, A, settings=settings, steps_per_cycle=QS_STEPS)
        wall = time.perf_counter() - t0
        asm = assemble(spec, settings)
        extra = dict(energy_error=math.nan, cycles=2, dt=ExplicitSolver(asm.model, contact_omega2=asm.contact_omega2).dt)
    else:
        r = cyclic_test(spec, A, frequency, settings=settings, mass_scaling_frequency=mass_scaling_frequency,
                        **(options or {}))
        wall = time.perf_counter() - t0
        last = r.time >= r.cycle_start[-1] - 1e-12
        x, F = r.displacement[last], r.force[last]
        extra = dict(energy_error=r.summary["energy_balance_error"], cycles=r.summary["cycles"],
                     dt=r.summary["time_step_s"], mass_scale=r.summary.get("mass_scale", 1.0),
                     inertia_bound=r.summary.get("inertia_bound_fraction", 0.0),
                     horizontal=r.summary.get("horizontal_mass_scale", 1.0),
                     horizontal_bound=scaled_bound(r.summary))
    m = loop_metrics(x, F, frequency)
    return dict(S=m.stiffness, E=m.loop_energy, D=m.damping, kst=stuck_stiffness(x, F), wall=wall, x=x, F=F,
                **extra)


def leafspring_chain(mu, A, settings_kw, frequencies, mass_scaling_frequency, options):
    """The sweep's continuation at one amplitude: ``cyclic_test`` at each of ``frequencies`` in turn, each started
    from the top of the stroke of the one before (the first from the preload); per frequency the metrics of
    :func:`leafspring_loop` (without the loop itself)."""
    from leafspring.fem.assembly.assemble import SolverSettings
    from leafspring.fem.metrics.loops import loop_metrics, stuck_stiffness
    from leafspring.fem.rig import cyclic_test
    from leafspring.fem.spring import load_spring

    spec, settings = load_spring().with_friction(mu), SolverSettings(**settings_kw)
    out, start = [], None
    for f in frequencies:
        t0 = time.perf_counter()
        r = cyclic_test(spec, A, f, settings=settings, mass_scaling_frequency=mass_scaling_frequency, start=start,
                        hand_over=True, **options)
        wall = time.perf_counter() - t0
        start = r.continuation
        last = r.time >= r.cycle_start[-1] - 1e-12
        x, F = r.displacement[last], r.force[last]
        m = loop_metrics(x, F, f)
        out.append(dict(S=m.stiffness, E=m.loop_energy, D=m.damping, kst=stuck_stiffness(x, F), wall=wall,
                        energy_error=r.summary["energy_balance_error"], cycles=r.summary["cycles"],
                        mass_scale=r.summary["mass_scale"], inertia_bound=r.summary["inertia_bound_fraction"],
                        horizontal=r.summary["horizontal_mass_scale"],
                        horizontal_bound=scaled_bound(r.summary)))
    return out


E_STUCK = 0.01  # [J] a reference loop with less energy than this is fully stuck: its E is compared absolutely


def _rel(a, b, name=""):
    if name == "E" and abs(b) < E_STUCK:
        return f"{a - b:+.3f} J, stuck"
    return f"{a / b - 1:+.1%}"


def run_all(jobs, workers, task="leafspring_loop"):
    """Results of ``task`` (this module's leafspring_loop, or leafspring_chain) for each job tuple, in job order, on
    ``workers`` local processes (the project's executor, :func:`leafspring.executor.run_tasks`)."""
    from leafspring.executor import run_tasks
    from leafspring.progress import Progress

    import accuracy_loops  # this script as a module: workers import the task by that name, not as __main__

    out = [None] * len(jobs)
    bar = Progress(len(jobs), "loops")

    def finished(i, outcome):
        out[i] = outcome()
        bar.update(1)

    try:
        run_tasks([(i, getattr(accuracy_loops, task), job, None) for i, job in enumerate(jobs)], finished,
                  workers=workers)
    finally:
        bar.close()
    return out


def accuracy(a):
    ref = ccx_loops(a.spring)
    keys = sorted(ref)
    jobs = [(mu, A, {"element_size": h}, "cyclic", FREQUENCY, None, a.spring) for (mu, A) in keys for h in a.sizes]
    res = dict(zip([(j[0], j[1], j[2]["element_size"]) for j in jobs], run_all(jobs, a.workers)))
    title = "reference spring" if a.spring is None else f"`{Path(a.spring).name}`, meshed whole in both codes"
    lines = [f"# Cyclic loops about the preload against CalculiX ({title})", "",
             f"`{' '.join(['python', *sys.argv])}`", "",
             f"leafspring: `cyclic_test` at {FREQUENCY:g} Hz, last cycle; CalculiX: quasi-static loop, last cycle "
             f"(`benchmarks/calculix/{ccx_folder(a.spring).relative_to(ROOT / 'benchmarks' / 'calculix')}/`). "
             "kst = stuck stiffness after the top reversal (secant over its first 0.5 mm).",
             "", "| mu | A [mm] | code | S [kN/mm] | E [J] | D | kst [kN/mm] | energy error | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    worst = {}
    for (mu, A) in keys:
        c = ref[(mu, A)]
        lines.append(f"| {mu:g} | {A * 1e3:g} | CalculiX | {c['S'] / 1e6:.4f} | {c['E']:.3f} | {c['D']:.4f} | "
                     f"{c['kst'] / 1e6:.3f} | | |")
        for h in a.sizes:
            r = res[(mu, A, h)]
            lines.append(f"| | | leafspring {h * 1e3:g} mm | {r['S'] / 1e6:.4f} ({_rel(r['S'], c['S'])}) | "
                         f"{r['E']:.3f} ({_rel(r['E'], c['E'], 'E')}) | {r['D']:.4f} | {r['kst'] / 1e6:.3f} "
                         f"({_rel(r['kst'], c['kst'])}) | {r['energy_error']:.1e} | {r['wall']:.1f} |")
            if A >= 1e-3 - 1e-12:
                for name in ("S", "E", "kst"):
                    w = worst.setdefault((h, name), [0.0, None])
                    d = abs(r[name] / c[name] - 1)
                    if d > w[0]:
                        worst[(h, name)] = [d, (mu, A)]
    lines += ["", "Largest deviation over A = 1-15 mm, all mu:", "", "| mesh | S | E | kst |", "|---|---|---|---|"]
    for h in a.sizes:
        cells = [f"{worst[(h, n)][0]:.1%} (mu {worst[(h, n)][1][0]:g}, {worst[(h, n)][1][1] * 1e3:g} mm)"
                 for n in ("S", "E", "kst")]
        lines.append(f"| {h * 1e3:g} mm | " + " | ".join(cells) + " |")
    emit(lines + [""], a.out)
    plot(ref, res, a.sizes, Path(a.out).with_suffix(".png"))


def plot(ref, res, sizes, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    amps = sorted({A for (_, A) in ref})
    mus = sorted({mu for (mu, _) in ref})
    fig, axes = plt.subplots(len(mus), len(amps), figsize=(3.2 * len(amps), 2.9 * len(mus)), squeeze=False)
    for i, mu in enumerate(mus):
        for j, A in enumerate(amps):
            ax = axes[i][j]
            if (mu, A) not in ref:
                ax.set_axis_off()
                continue
            c = ref[(mu, A)]
            ax.plot(np.r_[c["x"], c["x"][:1]] * 1e3, np.r_[c["F"], c["F"][:1]] / 1e3, "k-", lw=2.2, label="CalculiX")
            for h, st in zip(sizes, ("C1--", "C3:")):
                r = res[(mu, A, h)]
                ax.plot(np.r_[r["x"], r["x"][:1]] * 1e3, np.r_[r["F"], r["F"][:1]] / 1e3, st[:2], ls=st[2:], lw=1.3,
                        label=f"leafspring {h * 1e3:g} mm")
            ax.set_title(f"mu {mu:g}, A {A * 1e3:g} mm", fontsize=9)
            ax.tick_params(labelsize=7)
            if i == len(mus) - 1:
                ax.set_xlabel("clamp displacement [mm]", fontsize=8)
            if j == 0:
                ax.set_ylabel("force [kN]", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Loops about the preload: leafspring cyclic test at {FREQUENCY:g} Hz against the CalculiX continuum")
    fig.tight_layout()
    fig.savefig(path, dpi=75)
    plt.close(fig)
    print(f"plot: {path}", file=sys.stderr)


CAUSES = (  # (label, settings)
    ("before issue 10: bare leaf tip under the pad", {"bonded_liners": False}),
    ("  + penalty x ~9 (contact_dt_shrink 0.3)", {"bonded_liners": False, "contact_dt_shrink": 0.3}),
    ("  + penalty x ~80 (contact_dt_shrink 0.1)", {"bonded_liners": False, "contact_dt_shrink": 0.1}),
    ("  + 10 mm elements", {"bonded_liners": False, "element_size": 0.01}),
    ("pad part of its leaf's section (default)", {}),
    ("  + penalty x ~9 (contact_dt_shrink 0.3)", {"contact_dt_shrink": 0.3}),
    ("  + penalty x ~80 (contact_dt_shrink 0.1)", {"contact_dt_shrink": 0.1}),
    ("  + 10 mm elements", {"element_size": 0.01}),
)


def causes(a):
    ref = ccx_loops()
    amps = [A for A in (0.001, 0.0025) if (0.3, A) in ref]
    jobs = [(0.3, A, kw, "quasi-static") for A in amps for _, kw in CAUSES]
    res = run_all(jobs, a.workers)
    lines = ["# What each candidate cause contributes to the stick / micro-slip gap (mu = 0.3)", "",
             f"`{' '.join(['python', *sys.argv])}`", "",
             "leafspring's quasi-static loop (`fem.rig.quasi_static_loop`, dynamic relaxation at each of "
             f"{QS_STEPS} increments per cycle, last of 2 cycles) against the CalculiX loop (same protocol); kst = stuck "
             "stiffness after the top reversal (secant over its first 0.5 mm). Time step: the explicit step these "
             "settings give the dynamic tests.", "",
             "| A [mm] | model | S | E | kst | time step [us] | wall [s] |", "|---|---|---|---|---|---|---|"]
    k = 0
    for A in amps:
        c = ref[(0.3, A)]
        lines.append(f"| {A * 1e3:g} | CalculiX | {c['S'] / 1e6:.4f} kN/mm | {c['E']:.3f} J | {c['kst'] / 1e6:.3f} kN/mm "
                     "| | |")
        for label, _ in CAUSES:
            r = res[k]
            k += 1
            lines.append(f"| | {label} | {_rel(r['S'], c['S'])} | {_rel(r['E'], c['E'], 'E')} | {_rel(r['kst'], c['kst'])} "
                         f"| {r['dt'] * 1e6:.2f} | {r['wall']:.0f} |")
    emit(lines + [""], a.out)


SCALED_FREQUENCIES = (0.5, 1.0)  # [Hz] slow points of the default grid that the sweep mass-scales by 4
BOUNDS = dict(S=0.02, E=0.10, kst=0.05)  # issue 23's accuracy goals against CalculiX (A >= 1 mm)


def scaled(a):
    from leafspring.fem.rig.cyclic import mass_scale
    from leafspring.fem.sweep_commands import DEFAULT_MASS_SCALING_FREQUENCY as SCALING_FREQUENCY
    from leafspring.fem.sweep_commands import (HORIZONTAL_MASS_SCALE, HORIZONTAL_SCALING_FREQUENCY, ROTARY_MASS_SCALE,
                                               TRANSVERSE_MASS_SCALE)

    sweep = {"horizontal_mass_scale": HORIZONTAL_MASS_SCALE, "rotary_mass_scale": ROTARY_MASS_SCALE,
             "transverse_mass_scale": TRANSVERSE_MASS_SCALE,
             "horizontal_scaling_frequency": HORIZONTAL_SCALING_FREQUENCY, "step_bound": "assembled"}

    ref = ccx_loops()
    keys = sorted(k for k in ref if any(abs(k[0] - mu) < 1e-9 for mu in a.mus))
    if not keys:
        sys.exit(f"accuracy_loops: no CalculiX loop at mu {a.mus}")
    # (label, frequency, mass-scaling frequency, options): the plain 2 Hz test, then the sweep's settings
    cases = [("2 Hz", FREQUENCY, None, None)] + [(f"{f:g} Hz, sweep", f, SCALING_FREQUENCY, sweep)
                                                  for f in sorted({*a.frequencies, FREQUENCY,
                                                                   HORIZONTAL_SCALING_FREQUENCY})]
    jobs = [(mu, A, {"element_size": SIZES[0]}, "cyclic", f, fm, None, o) for (mu, A) in keys
            for _, f, fm, o in cases]
    res = dict(zip([(j[0], j[1], j[4], j[7] is not None) for j in jobs], run_all(jobs, a.workers)))
    # the sweep continues each amplitude's points from the one before, from the highest frequency down: the same
    # frequencies as such a chain
    chain_f = sorted((f for _, f, _, o in cases if o is not None), reverse=True)
    from leafspring.fem.sweep_commands import CONTINUED_MASS_SCALE_MAX

    continued = {**sweep, "mass_scale_max": CONTINUED_MASS_SCALE_MAX}
    chains = run_all([(mu, A, {"element_size": SIZES[0]}, chain_f, SCALING_FREQUENCY, continued) for (mu, A) in keys],
                     a.workers, task="leafspring_chain")
    for (mu, A), got in zip(keys, chains):
        for f, r in zip(chain_f[1:], got[1:]):
            res[(mu, A, f, "continued")] = r
    cases += [(f"{f:g} Hz, sweep, continued from {fp:g} Hz", f, SCALING_FREQUENCY, "continued")
              for fp, f in zip(chain_f, chain_f[1:])]
    lines = ["# The sweep's settings against CalculiX (reference spring, 20 mm elements)", "",
             f"`{' '.join(['python', *sys.argv])}`", "",
             f"leafspring: `cyclic_test` at f, last cycle; \"2 Hz\": the rig command's defaults; \"sweep\": as "
             f"`leafspring sweep` runs the point by default: below {SCALING_FREQUENCY:g} Hz every mass x M = "
             f"min(({SCALING_FREQUENCY:g} Hz / f)^2, 4), up to {HORIZONTAL_SCALING_FREQUENCY:g} Hz the horizontal "
             f"(ux) masses x {HORIZONTAL_MASS_SCALE:g} more (column H), the rotary inertias x {ROTARY_MASS_SCALE:g} and "
             f"each element's relative transverse motion x (1 + {TRANSVERSE_MASS_SCALE:g}), the assembled step bound; "
             f"\"continued\": "
             f"started from the top of the stroke of the frequency before it, as the sweep runs an amplitude's "
             f"points one after another, from the highest frequency down, and with the masses of its slow points scaled "
             f"by up to {CONTINUED_MASS_SCALE_MAX:g} (it has no run-in to ring). CalculiX: "
             "quasi-static loop, last cycle (`benchmarks/calculix/`). kst = stuck stiffness after the top reversal "
             "(secant over its first 0.5 mm). Inertia bound: (M - 1) m_c (2 pi f)^2 / S, the stiffness the extra "
             "clamp-side inertia can add at most (with H: plus (H - 1) M m_x (2 pi f)^2 / S of the horizontal inertia; with "
             "the rotary and transverse scales: plus phi.(M_scaled - M).phi (2 pi f)^2 / S of all three).",
             "", "| mu | A [mm] | code | M | H | S [kN/mm] | E [J] | kst [kN/mm] | inertia bound | energy error | "
             "cycles | wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    worst = {}
    for (mu, A) in keys:
        c = ref[(mu, A)]
        lines.append(f"| {mu:g} | {A * 1e3:g} | CalculiX | | | {c['S'] / 1e6:.4f} | {c['E']:.3f} | "
                     f"{c['kst'] / 1e6:.3f} | | | | |")
        for label, f, fm, o in cases:
            r = res[(mu, A, f, o if o == "continued" else o is not None)]
            bound = r["inertia_bound"] + r["horizontal_bound"]
            lines.append(f"| | | leafspring {label} | {r['mass_scale']:g} | {r['horizontal']:g} | {r['S'] / 1e6:.4f} "
                         f"({_rel(r['S'], c['S'])}) | {r['E']:.3f} ({_rel(r['E'], c['E'], 'E')}) | "
                         f"{r['kst'] / 1e6:.3f} ({_rel(r['kst'], c['kst'])}) | {bound:.1e} | {r['energy_error']:.1e} | "
                         f"{r['cycles']} | {r['wall']:.1f} |")
            if A >= 1e-3 - 1e-12:
                for name in BOUNDS:
                    d = abs(r[name] / c[name] - 1)
                    w = worst.setdefault((label, name), [0.0, None])
                    if d > w[0]:
                        worst[(label, name)] = [d, (mu, A)]
    lines += ["", "Largest deviation from CalculiX over A = 1-15 mm (bounds: "
              + ", ".join(f"{n} {b:.0%}" for n, b in BOUNDS.items()) + "):", "",
              "| leafspring | M | S | E | kst | within the bounds |", "|---|---|---|---|---|---|"]
    for label, f, fm, o in cases:
        cells = [f"{worst[(label, n)][0]:.1%} ({worst[(label, n)][1][1] * 1e3:g} mm)" for n in BOUNDS]
        ok = all(worst[(label, n)][0] <= b for n, b in BOUNDS.items())
        cap = CONTINUED_MASS_SCALE_MAX if o == "continued" else None
        lines.append(f"| {label} | {mass_scale(f, fm, cap):g} | " + " | ".join(cells) + f" | {'yes' if ok else 'no'} |")
    emit(lines + [""], a.out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=list(SIZES), help="element sizes [m]")
    ap.add_argument("--workers", type=int, default=2, help="local processes (default 2)")
    ap.add_argument("--causes", action="store_true", help="the candidate-cause table instead of the accuracy table")
    ap.add_argument("--spring", default=None,
                    help="a spring file meshed whole, against its CalculiX loops (results/<tag>/)")
    ap.add_argument("--scaled", action="store_true", help="the mass-scaled slow points against CalculiX")
    ap.add_argument("--mus", type=float, nargs="+", default=[0.3], help="--scaled: friction coefficients")
    ap.add_argument("--frequencies", type=float, nargs="+", default=list(SCALED_FREQUENCIES),
                    help="--scaled: slow frequencies [Hz]")
    ap.add_argument("--out", default=None, help="markdown table (default benchmarks/results/accuracy_loops[_causes].md)")
    a = ap.parse_args()
    summary = ccx_folder(a.spring) / "loops_summary.csv"
    if not summary.is_file():
        sys.exit(f"accuracy_loops: {summary} is missing; make it with python benchmarks/calculix/run.py loops"
                 + (f" --spring {a.spring}" if a.spring else ""))
    if a.spring and (a.causes or a.scaled):
        sys.exit("accuracy_loops: --spring gives the accuracy table only (not --causes or --scaled)")
    if a.out is None:
        name = "accuracy_loops_causes.md" if a.causes else "accuracy_loops_scaled.md" if a.scaled else \
            f"accuracy_loops_{spring_tag(a.spring)}.md" if a.spring else "accuracy_loops.md"
        a.out = str(ROOT / "benchmarks" / "results" / name)
    (causes if a.causes else scaled if a.scaled else accuracy)(a)


if __name__ == "__main__":
    main()
