"""CLI subcommand ``leafspring sweep``: the amplitude x frequency grid of cyclic rig tests.

Only parses arguments, builds the configuration and calls
:func:`leafspring.fem.surfaces.sweep.run_sweep` (with its plots unless ``--no-plots``); prints a progress
bar (stderr) and where the results went (stdout).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from .fast_inertia import HORIZONTAL_MASS_SCALE, ROTARY_MASS_SCALE, TRANSVERSE_MASS_SCALE

# Default grid (issue 10): what the ride tracks and the rig tests. A class-4 ride at 10-40 m/s drives the
# springs at 0.09-1.6 mm (1st-95th percentile of the tracked amplitude) and 0.6-7.4 Hz, where the loop is stick
# and micro-slip; the rig runs 5-15 mm at 2-15 Hz (the paper). So A = 0.05 .. 20 mm, 12 values log-spaced,
# f = 0.5, 1, 1.5 Hz, then 2 .. 15 Hz in 1 Hz steps.
DEFAULT_AMPLITUDES = ["log:0.00005:0.02:12"]  # [m]
DEFAULT_FREQUENCIES = ["0.5:1.5:0.5", "2:15:1"]  # [Hz]
# [Hz] points below it run mass-scaled to its inertia (fem.rig.cyclic.cyclic_test): at 2 Hz the spring's inertia
# changes S by about 0.3 % at gross slip (benchmarks/results/mass_scaling.md measures what it changes)
DEFAULT_MASS_SCALING_FREQUENCY = 2.0
# The points up to 5 Hz run with the inertias that set the explicit step scaled (fem.rig.cyclic.cyclic_test,
# fem.rig.cyclic.selectively_scaled), with the assembled step bound: the horizontal (ux) masses x 8 (the leaves'
# axial modes), the rotary inertias x 4 and each element's relative transverse motion x (1 + 4) (their rotary and
# shear modes, which set the step once the axial ones are slowed), the vertical masses and momentum physical; the
# assembled step is 10.6 us against 5.65 us with the ux masses x 4 alone (the previous default) and 3.75 us
# unscaled (benchmarks/results/step_limits.md). On the default grid the surfaces stay within 0.09 % in S and 0.6 % in
# D of the ux x 4 default at every point (supports channel; actuator: 0.21 %, 0.57 %;
# benchmarks/results/grid_speed_selective.md). Above 5 Hz the scaled inertia moves
# the stuck spring's D (a few 1e-3, viscous only) by more than 2 %, up to 5 Hz by less than 0.5 %
# (benchmarks/results/sweep_speed.md, for the ux scaling); the points up to 5 Hz are three quarters of the default
# grid's cost.
HORIZONTAL_SCALING_FREQUENCY = 5.0  # [Hz]
# The largest mass scale of the slow points when they are continued (the default): 16, so 0.5 Hz runs with the
# inertia of 2 Hz. The cap of 4 (fem.rig.cyclic.MASS_SCALE_MAX) is for points started from the preload, whose run-in
# rings the spring's modes, which a large scale slows and damps less; a continued point has no run-in, and its
# 0.5 Hz loop at M = 16 is within 0.13 % in S and 0.3 % in D of a settled M = 4 run (0.05-20 mm;
# benchmarks/results/sweep_speed.md compares the whole grid).
CONTINUED_MASS_SCALE_MAX = 16.0
_DIGITS = 12  # range values are rounded to 12 significant digits so 0.0025*3 prints as 0.0075
_LOG_DIGITS = 3  # log-spaced values are rounded to 3 significant digits (0.000847, not 0.000846624...)


def parse_grid(tokens, name: str, unit: str) -> list[float]:
    """Grid values from CLI tokens: numbers, inclusive ranges ``START:STOP:STEP``, or ``log:START:STOP:N``
    (N values log-spaced from START to STOP, both included, inner ones rounded to 3 significant digits).

    >>> parse_grid(["0.005:0.015:0.005", "0.02"], "amplitudes", "m")
    [0.005, 0.01, 0.015, 0.02]
    >>> parse_grid(["log:0.0005:0.02:8"], "amplitudes", "m")
    [0.0005, 0.000847, 0.00143, 0.00243, 0.00412, 0.00697, 0.0118, 0.02]
    """
    values = []
    for tok in tokens:
        if tok.startswith("log:"):
            parts = tok.split(":")[1:]
            try:
                if len(parts) != 3:
                    raise ValueError
                a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            except ValueError:
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r} is not log:START:STOP:N "
                                                 "(START, STOP numbers, N a whole number)") from None
            if not (a > 0 and b > a and n >= 2 and math.isfinite(b)):
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r} needs 0 < START < STOP and N >= 2")
            r = (b / a) ** (1.0 / (n - 1))
            values += [a] + [float(f"{a * r ** i:.{_LOG_DIGITS}g}") for i in range(1, n - 1)] + [b]
        elif ":" in tok:
            parts = tok.split(":")
            if len(parts) != 3:
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r} is not START:STOP:STEP")
            try:
                a, b, step = (float(p) for p in parts)
            except ValueError:
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r}: START, STOP, STEP must be numbers") from None
            if not (step > 0 and b >= a):
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r} needs STEP > 0 and STOP >= START")
            n = (b - a) / step
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r}: (STOP - START) is not a whole number of "
                                                 f"STEPs ({n:.6g}); choose STOP = START + k*STEP")
            values += [float(f"{a + i * step:.{_DIGITS}g}") for i in range(int(round(n)) + 1)]
        else:
            try:
                values.append(float(tok))
            except ValueError:
                raise argparse.ArgumentTypeError(f"--{name}: {tok!r} is not a number [{unit}] "
                                                 f"or START:STOP:STEP") from None
    for v in values:
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"--{name}: value {v!r} {unit} must be positive")
    return values


def register(sub) -> None:
    """Add ``sweep`` to the ``leafspring`` parser."""
    p = sub.add_parser(
        "sweep", help="stiffness/damping surfaces: cyclic rig tests over an amplitude x frequency grid",
        description="Run the cyclic rig test (preload, then x = x_pre + A sin(2 pi f t) until steady) at every "
                    "(A, f) of a grid, on all local cores or a Dask cluster. Resumable: rerunning with the same "
                    "arguments recomputes only unfinished points. Writes OUT/surfaces.csv, OUT/surfaces.json, "
                    "OUT/points/*.json and plots like the paper's Figs 10-15.")
    p.add_argument("--spring", metavar="FILE", default=None,
                   help="spring file (TOML); default: the shipped reference spring")
    from leafspring.cli import add_allow_unknown_keys

    add_allow_unknown_keys(p)
    p.add_argument("--amplitudes", nargs="+", metavar="A", default=DEFAULT_AMPLITUDES,
                   help=f"amplitudes [m], values, START:STOP:STEP or log:START:STOP:N (default {' '.join(DEFAULT_AMPLITUDES)})")
    p.add_argument("--frequencies", nargs="+", metavar="F", default=DEFAULT_FREQUENCIES,
                   help=f"frequencies [Hz], values or START:STOP:STEP (default {' '.join(DEFAULT_FREQUENCIES)})")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", default=None,
                       help="local worker processes (default: all cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="Dask distributed scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--element-size", type=float, metavar="M", default=None,
                   help="FE element length [m] (default: the rig's default mesh)")
    p.add_argument("--cycles", type=int, metavar="N", default=None,
                   help="cycle limit per point if the loop does not become steady (default: the rig's)")
    p.add_argument("--mass-scaling-frequency", type=float, metavar="HZ", default=DEFAULT_MASS_SCALING_FREQUENCY,
                   help="points below this frequency run with the masses scaled by (HZ/f)^2, at most 4, so that "
                        "their inertia is the spring's at up to HZ and their time step sqrt of that longer (the "
                        "damping forces stay the real masses'); continued points (the default), which have no "
                        f"run-in to ring, at most {CONTINUED_MASS_SCALE_MAX:g}; each point records the scale and a "
                        "bound on the stiffness it adds "
                        f"(default {DEFAULT_MASS_SCALING_FREQUENCY:g} Hz; 0: off)")
    p.add_argument("--horizontal-mass-scale", type=float, metavar="S", default=HORIZONTAL_MASS_SCALE,
                   help="points up to --horizontal-scaling-frequency run with the horizontal (ux) masses times S, a "
                        "selective mass scaling of the leaves' axial inertia, whose modes set the explicit step "
                        "(the vertical masses, rotary inertias and damping forces stay physical); each point "
                        "records S and a bound on the stiffness it adds "
                        f"(default {HORIZONTAL_MASS_SCALE:g}; 1: off)")
    p.add_argument("--rotary-mass-scale", type=float, metavar="S", default=ROTARY_MASS_SCALE,
                   help="points up to --horizontal-scaling-frequency run with the rotary inertias times S "
                        f"(default {ROTARY_MASS_SCALE:g}; 1: off)")
    p.add_argument("--transverse-mass-scale", type=float, metavar="S", default=TRANSVERSE_MASS_SCALE,
                   help="points up to --horizontal-scaling-frequency run with each element's relative transverse "
                        "motion carrying 1 + S times its inertia, its nodes' common motion (the vertical masses "
                        "and momentum) unchanged: a selective mass scaling of the elements' shear modes "
                        f"(default {TRANSVERSE_MASS_SCALE:g}; 0: off)")
    p.add_argument("--horizontal-scaling-frequency", type=float, metavar="HZ",
                   default=HORIZONTAL_SCALING_FREQUENCY,
                   help=f"the highest frequency the horizontal, rotary and transverse mass scales are used at "
                        f"(default {HORIZONTAL_SCALING_FREQUENCY:g} Hz)")
    p.add_argument("--step-bound", choices=["assembled", "element"], default="assembled",
                   help="the explicit step's stability estimate: assembled (default; the assembled mesh's largest "
                        "frequency with every contact closed) or element (the element-eigenvalue bound plus the "
                        "contact springs' bound, the rig commands' default)")
    p.add_argument("--no-continuation", action="store_true",
                   help="start every point from the preload (default: the points of each amplitude run one after "
                        "another in falling frequency, each started from the top of the stroke of the one before, "
                        "which needs no run-in and about half the cycles; the FE rig's point function only)")
    p.add_argument("--point-function", metavar="MODULE:NAME", default=None,
                   help="the point function (default leafspring.fem.rig:cyclic_point, the FE rig; "
                        "leafspring.fem.surfaces.synthetic:synthetic_point is an analytic stand-in for dry runs)")
    p.add_argument("--force-channel", choices=["actuator", "supports", "compensated"], default="actuator",
                   help="the force the surfaces hold: actuator (default; the clamp force, with the inertia the "
                        "clamp moves), supports (the force into the frame through the tips) or compensated (the "
                        "actuator force less the clamp-side mass times the clamp acceleration); every point "
                        "records all three, so a rerun with another channel reuses the FE runs")
    p.add_argument("--no-plots", action="store_true",
                   help="write only the data files (surfaces.csv, surfaces.json, points/), not the S/D plots")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder (created; reused to resume)")
    p.set_defaults(func=run, check=check)


def check(args) -> None:
    """Input checks (no computation, no output): grids, numbers, spring file, output folder."""
    from leafspring.cli import UserError, check_number, check_out_dir
    from leafspring.fem.spring import load_spring

    try:
        args.grid_amplitudes = parse_grid(args.amplitudes, "amplitudes", "m")
        args.grid_frequencies = parse_grid(args.frequencies, "frequencies", "Hz")
    except argparse.ArgumentTypeError as exc:
        raise UserError(str(exc)) from None
    check_number("--workers", args.workers, minimum=1, integer=True, example=2)
    check_number("--element-size", args.element_size, unit="m", example=0.02)
    check_number("--cycles", args.cycles, minimum=1, integer=True, example=6)
    check_number("--mass-scaling-frequency", getattr(args, "mass_scaling_frequency", 0.0), minimum=0.0, unit="Hz",
                 example=DEFAULT_MASS_SCALING_FREQUENCY)
    check_number("--horizontal-mass-scale", getattr(args, "horizontal_mass_scale", 1.0), minimum=1.0,
                 example=HORIZONTAL_MASS_SCALE)
    check_number("--rotary-mass-scale", getattr(args, "rotary_mass_scale", 1.0), minimum=1.0,
                 example=ROTARY_MASS_SCALE)
    check_number("--transverse-mass-scale", getattr(args, "transverse_mass_scale", 0.0), minimum=0.0,
                 example=TRANSVERSE_MASS_SCALE)
    check_number("--horizontal-scaling-frequency", getattr(args, "horizontal_scaling_frequency", 0.0),
                 minimum=0.0, unit="Hz", example=HORIZONTAL_SCALING_FREQUENCY)
    if args.point_function is not None:
        from leafspring.fem.surfaces import SweepError
        from .surfaces.sweep import resolve_point_function

        if args.point_function.count(":") != 1 or not all(args.point_function.split(":")):
            raise UserError(f"--point-function {args.point_function!r}: write MODULE:NAME, e.g. "
                            f"leafspring.fem.surfaces.synthetic:synthetic_point")
        try:
            _, fn_name = resolve_point_function(args.point_function)
        except (SweepError, TypeError, ValueError) as exc:
            raise UserError(f"--point-function: {exc}") from None
        from .surfaces.sweep import DEFAULT_POINT_FUNCTION

        if getattr(args, "force_channel", "actuator") != "actuator" and fn_name != DEFAULT_POINT_FUNCTION:
            raise UserError(f"--force-channel {args.force_channel}: the point function {fn_name} reports the "
                            f"actuator force only; drop --point-function (the FE rig records every channel) or "
                            f"use --force-channel actuator")
    args.spring_spec = load_spring(args.spring, allow_unknown_keys=args.allow_unknown_keys)
    check_out_dir(args.out)
    if (Path(args.out) / "points").exists() and not (Path(args.out) / "points").is_dir():
        raise UserError(f"--out {args.out}: {Path(args.out) / 'points'} is a file; the sweep keeps its points "
                        f"in that folder; choose another --out")


def run(args) -> int:
    from leafspring.cli import UserError
    from .surfaces.sweep import run_sweep
    from leafspring.progress import Progress

    if getattr(args, "spring_spec", None) is None:
        check(args)
    amps, freqs, spring = args.grid_amplitudes, args.grid_frequencies, args.spring_spec
    point_kwargs = {}
    if args.element_size is not None:
        point_kwargs["element_size"] = args.element_size
    if args.cycles is not None:
        point_kwargs["max_cycles"] = args.cycles
    from .surfaces.sweep import DEFAULT_POINT_FUNCTION, resolve_point_function

    fms = getattr(args, "mass_scaling_frequency", 0.0) or 0.0
    if resolve_point_function(args.point_function)[1] == DEFAULT_POINT_FUNCTION:
        # the FE rig's options (the synthetic stand-in has no masses); off, they stay out of the point keys
        if fms > 0.0:
            point_kwargs["mass_scaling_frequency"] = fms
            if not getattr(args, "no_continuation", False):
                point_kwargs["mass_scale_max"] = CONTINUED_MASS_SCALE_MAX
        hs = getattr(args, "horizontal_mass_scale", 1.0)
        rs = getattr(args, "rotary_mass_scale", 1.0)
        ts = getattr(args, "transverse_mass_scale", 0.0)
        if hs != 1.0 or rs != 1.0 or ts != 0.0:
            point_kwargs["horizontal_scaling_frequency"] = args.horizontal_scaling_frequency
        if hs != 1.0:
            point_kwargs["horizontal_mass_scale"] = hs
        if rs != 1.0:
            point_kwargs["rotary_mass_scale"] = rs
        if ts != 0.0:
            point_kwargs["transverse_mass_scale"] = ts
        if getattr(args, "step_bound", "element") != "element":
            point_kwargs["step_bound"] = args.step_bound

    bar = None

    def progress(done, total):
        nonlocal bar
        if bar is None:
            bar = Progress(total, label="sweep")
            bar.update(done, note=f"({done} reused)" if done else "")
        else:
            bar.update(done - bar.done)

    plots = not getattr(args, "no_plots", False)
    try:
        fe_rig = resolve_point_function(args.point_function)[1] == DEFAULT_POINT_FUNCTION
        surf = run_sweep(spring, amps, freqs, args.out, point_fn=args.point_function, point_kwargs=point_kwargs,
                         workers=args.workers, scheduler=args.scheduler, progress=progress,
                         plots=plots, force_channel=getattr(args, "force_channel", "actuator"),
                         continuation=fe_rig and not getattr(args, "no_continuation", False))
    except (ValueError, TypeError) as exc:
        raise UserError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    run_info = surf.metadata.get("run", {})
    n = len(amps) * len(freqs)
    print(f"sweep: {len(amps)} amplitudes x {len(freqs)} frequencies = {n} points: "
          f"{run_info.get('computed', '?')} computed, {run_info.get('reused', '?')} reused from an earlier run; "
          f"{run_info.get('wall_time_s', float('nan')):.1f} s, {run_info.get('executor', '?')}")
    print(f"grid means: k1 = {surf.mean_k1:.6g} N/m, c1 = {surf.mean_c1:.6g} N s/m; steady points: "
          f"{surf.metadata.get('summary', {}).get('steady_points', '?')}/{n}")
    if getattr(args, "force_channel", "actuator") != "actuator":
        print(f"force channel: {args.force_channel}")
    print(f"results in {args.out}: surfaces.csv, surfaces.json, {'S_D_*.png, ' if plots else ''}points/")
    return 0
