"""CLI subcommands of the vehicle side: ``track``, ``ride``, ``ride-study``.

Handlers parse, build the configuration, call the library and write results; heavy modules
are imported inside the handlers so ``leafspring --help`` stays fast.
"""
from __future__ import annotations

import logging
import sys

log = logging.getLogger(__name__)


def _user_error(msg):
    from leafspring.cli import UserError

    return UserError(msg)


TRACK_EPILOG = """outputs in OUT:
  track.csv          x_m, irregularity_m of the chosen class (0.05 m grid)
  track.json         class, A_v, length, seed, convention, number of lines, band, rms and its expected value
  track.png          the irregularity of all six classes against x (the chosen class drawn in red)
  track_classes.png  the PSD of every class (eq. 4) and its line amplitudes a_k against wavelength"""

RIDE_EPILOG = """outputs in OUT:
  ride.csv           t_s; body, body-pivot and bogie accelerations [m/s^2]; spring deflections [m]
  k1c1.csv           t_s; k1 [N/m] and c1 [N s/m] of each axle's springs over time
  track.csv          x_m, irregularity_m of the rail ridden
  summary.json       body accel RMS / max, Sperling Wz, bogie maxima, deflection max, k1/c1 means,
                     real-time factor, the configuration and the track (nonlinear: the linear
                     companion's RMS, max and Wz on the same rail)
  ride_body.png      body acceleration over time (nonlinear: with the linear companion)
  ride_bogies.png    accelerations above the pivots and of the bogies, each axle's spring deflection
  ride_input.png     the input: rail acceleration under the leading axle
  ride_k1c1.png      k1(t), c1(t) of each axle, one row per axle
A ride without --surfaces is linear (k1 = 2.3e6 N/m, c1 = 1.5e4 N s/m per spring unless --k1/--c1).
With --element FILE every spring is the hysteretic element of `leafspring element`: ride.csv adds the force
of one spring per axle (spring_force_axle*_N), summary.json its RMS and slider work (mode "element"), and
ride_element.png the force against the deflection in place of k1c1.csv and ride_k1c1.png."""

STUDY_EPILOG = """outputs in OUT:
  study.csv          one row per ride: track_class, speed_m_per_s, mode, body accel RMS / max,
                     Sperling Wz (two forms), pivot and bogie maxima, deflection max, k1/c1 means,
                     fraction of the ride outside the surfaces' grid, duration, wall time
  study.json         the rows and the study's settings
  study_rms.png, study_max.png, study_wz.png
                     body accel RMS, max and Wz against speed, one curve per class and mode
Without --surfaces only the linear mode is run."""


def register(sub) -> None:
    """Add ``track``, ``ride`` and ``ride-study`` to the ``leafspring`` parser."""
    import argparse

    raw = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser(
        "track", help="realise a rail irregularity (PSD of paper eq. 4, classes of Table 1)",
        description="Realise a random rail irregularity of the classes of paper Table 1 (the track does not depend "
                    "on a spring, so there is no --spring). The rail is synthesised by FFT (chunked chirp-z "
                    "transform of the equally spaced lines of eqs. 5-8), O(n log n): synthesising 100 km takes under "
                    "a second. The other classes in the plot are the same realisation scaled by sqrt(A_v ratio). "
                    "Class constants: the paper's Table 1 gives A_v = 1.55e-8 and 0.88e-8 for classes 5 and 6, where "
                    "codes citing Fryba use 1.57e-8 and 0.98e-8 (classes 1-4 agree); the default is the paper's, "
                    "--class-constants fryba the latter.",
        epilog=TRACK_EPILOG, formatter_class=raw)
    p.add_argument("--track-class", type=int, default=4, choices=range(1, 7), metavar="C",
                   help="class 1..6 (paper Table 1; 1 roughest), default 4")
    p.add_argument("--length", type=float, default=1000.0, metavar="L", help="track length [m], default 1000")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random-phase seed, default 0")
    p.add_argument("--n-lines", type=int, default=None, metavar="N",
                   help="cosine lines N of eq. 8 (default: enough lines for the track length)")
    p.add_argument("--one-sided", action="store_true",
                   help="amplitudes a_k = sqrt(2 G dOmega) (G one-sided) instead of eq. 6's 2 sqrt(G dOmega)")
    _class_constants_arg(p)
    p.add_argument("--method", choices=("fft", "direct"), default="fft",
                   help="rail synthesis: fft (default, O(n log n)) or direct (the plain sum of cosines, O(n N); "
                        "the same rail to ~1e-11 of its RMS, for checks)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.set_defaults(func=_track, check=_check_track)

    for name in ("ride", "ride-study"):
        if name == "ride":
            q = sub.add_parser(name, help="simulate the 6-DOF wagon over a rail",
                               description=RIDE_DESCRIPTION + " The springs enter through --surfaces (a sweep "
                                           "folder) or --k1/--c1, so there is no --spring.",
                               epilog=RIDE_EPILOG, formatter_class=raw)
        else:
            q = sub.add_parser(name, help="speeds x classes x {linear, nonlinear} ride study",
                               description=STUDY_DESCRIPTION, epilog=STUDY_EPILOG, formatter_class=raw)
        q.add_argument("--surfaces", metavar="DIR", default=None,
                       help="sweep folder (or its surfaces.csv) with k1, c1 over amplitude x frequency; "
                            "without it the ride is linear with the default (or --k1/--c1) values")
        q.add_argument("--linear", action="store_true",
                       help="constant k1, c1 (the surfaces' means, or --k1/--c1, or the defaults)")
        q.add_argument("--k1", type=float, default=None, metavar="N/m",
                       help="per-spring stiffness for the linear mode (default: surfaces' mean, else 2.3e6)")
        q.add_argument("--c1", type=float, default=None, metavar="Ns/m",
                       help="per-spring damping for the linear mode (default: surfaces' mean, else 1.5e4)")
        q.add_argument("--length", type=float, default=None, metavar="L",
                       help="track length [m] (default 1000; 120 with --bump)")
        q.add_argument("--seed", type=int, default=0, metavar="S", help="random-phase seed of the rail, default 0")
        q.add_argument("--dt", type=float, default=1e-3, metavar="S", help="RK4 step [s], default 1e-3")
        _class_constants_arg(q)
        q.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    ride, study = sub.choices["ride"], sub.choices["ride-study"]
    ride.add_argument("--speed", type=float, default=10.0, metavar="V", help="speed [m/s], default 10")
    ride.add_argument("--track-class", type=int, default=4, choices=range(1, 7), metavar="C",
                      help="track class 1..6 of the random rail (paper Table 1; 1 roughest), default 4")
    ride.add_argument("--bump", action="store_true", help="isolated 1-cos bump, H = 20 mm, L = 1 m (Fig. 20)")
    ride.add_argument("--fixed-point", action="store_true",
                      help="nonlinear: iterate offline (centred STFT windows) until k1(t), c1(t) settle")
    ride.add_argument("--element", metavar="FILE", default=None,
                      help="element.toml of `leafspring element`: every spring is that hysteretic element (mode "
                           "'element'; exclusive with --surfaces, --linear, --k1, --c1, --fixed-point)")
    rate = ride.add_mutually_exclusive_group()
    rate.add_argument("--output-rate", type=float, default=None, metavar="HZ",
                      help="samples per second written to ride.csv and plotted (default 50, or the nearest rate "
                           "dividing 1/dt; must divide 1/dt, e.g. 10, 50, 100, 200, 500, 1000 at dt = 1 ms); the "
                           "summary uses every step")
    rate.add_argument("--full-rate", action="store_true",
                      help="write every integration step (ride.csv grows by ~170 bytes a step)")
    ride.set_defaults(func=_ride, check=_check_ride)
    from .fe.commands import add_fe_arguments

    add_fe_arguments(ride)
    study.add_argument("--speeds", type=float, nargs="+", default=None, metavar="V",
                       help="speeds [m/s], default 5 10 ... 40")
    study.add_argument("--classes", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6], metavar="C",
                       help="track classes 1..6 to ride (paper Table 1), default all six")
    where = study.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local worker processes (default: all cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="Dask distributed scheduler address, e.g. tcp://10.0.0.5:8786 (its workers must "
                            "read --surfaces at the same path)")
    study.set_defaults(func=_study, check=_check_study)


def _check_track(args):
    from leafspring.cli import check_number, check_out_dir

    check_number("--length", args.length, unit="m", example=1000)
    check_number("--n-lines", args.n_lines, minimum=1, integer=True, example=2000)
    check_out_dir(args.out)


def _check_ride_common(args):
    from leafspring.cli import check_number, check_out_dir

    check_number("--k1", args.k1, unit="N/m", example=2.3e6)
    check_number("--c1", args.c1, unit="N s/m", example=1.5e4)
    check_number("--length", args.length, unit="m", example=1000)
    check_number("--dt", args.dt, unit="s", example=1e-3)
    if args.dt > 0.05:
        raise _user_error(f"--dt {args.dt!r} s: the RK4 step must resolve the wagon's modes; give at most 0.05 "
                          f"(default 1e-3)")
    if args.surfaces is not None:
        from pathlib import Path

        if not Path(args.surfaces).exists():
            raise _user_error(f"--surfaces {args.surfaces}: not found; give a sweep folder (leafspring sweep "
                              f"--out DIR) or its surfaces.csv")
    _check_ride_options(args)
    args.surfaces_loaded = _load_surfaces(args)
    check_out_dir(args.out)


def _check_ride(args):
    from leafspring.cli import check_number

    from .fe.commands import check_fe, check_not_fe, spring_options_given

    if getattr(args, "fe_spring", None) is not None:
        return check_fe(args)
    check_not_fe(args)
    check_number("--speed", args.speed, unit="m/s", example=10)
    if args.element is not None:
        from .element import ElementFileError, read_element

        clash = spring_options_given(args)
        if clash:
            raise _user_error(f"--element sets every spring; drop {', '.join(clash)}")
        try:
            args.element_loaded = read_element(args.element)
        except ElementFileError as exc:
            raise _user_error(f"--element {exc}") from None
    mode = "linear" if (args.linear or args.surfaces is None) else "nonlinear"
    if mode == "nonlinear" and (args.k1 is not None or args.c1 is not None):
        raise _user_error("--k1/--c1 set the linear mode's constants; add --linear (or drop --surfaces)")
    _check_ride_common(args)


def _check_study(args):
    from leafspring.cli import check_number

    for v in args.speeds or ():
        check_number("--speeds", v, unit="m/s", example=10)
    for c in args.classes:
        if c not in range(1, 7):
            raise _user_error(f"--classes {c}: track classes are 1..6 (paper Table 1)")
    check_number("--workers", args.workers, minimum=1, integer=True, example=2)
    _check_ride_common(args)


RIDE_DESCRIPTION = (
    "Simulate the 6-DOF wagon (RK4) over a random rail of class C (or the Fig. 20 bump). With --surfaces each "
    "axle's k1, c1 follow the surfaces at the amplitude and frequency an STFT tracker finds in its spring "
    "deflection; the linear companion ride on the same rail is run too. The ride streams: memory and output grow "
    "only linearly with the length (a 100 km ride at 30 m/s takes seconds). Writes ride.csv (accelerations and "
    "spring extensions at --output-rate), k1c1.csv (one row per k1/c1 update, 5 a second), track.csv (the rail "
    "at the output spacing V/rate, at least 0.05 m), summary.json (RMS, maxima and Sperling's Wz over every "
    "step) and the plots.")
STUDY_DESCRIPTION = (
    "Run rides over speeds x classes x {linear, nonlinear} (one rail per class) on local worker processes or a "
    "Dask cluster (as sweep does); writes study.csv, study.json and the plots.")


def _check_ride_options(args) -> None:
    """One-line errors naming the option, before any work."""
    import math

    def positive(value, option, unit, hint=""):
        if value is not None and not (value > 0 and math.isfinite(value)):
            raise _user_error(f"{option} {value!r}: give a positive value in {unit}{hint}")

    positive(args.length, "--length", "m")
    positive(args.dt, "--dt", "s", " (default 1e-3)")
    positive(getattr(args, "speed", None), "--speed", "m/s")
    for v in getattr(args, "speeds", None) or []:
        positive(v, "--speeds", "m/s")
    if getattr(args, "workers", None) is not None and args.workers < 1:
        raise _user_error(f"--workers {args.workers}: give at least 1")
    for c in getattr(args, "classes", None) or []:
        if c not in range(1, 7):
            raise _user_error(f"--classes {c}: classes are 1..6 (paper Table 1)")
    rate = getattr(args, "output_rate", None)
    if rate is not None:
        from .ride import output_stride

        full = 1.0 / args.dt
        if not (rate > 0 and math.isfinite(rate)):
            raise _user_error(f"--output-rate {rate!r}: give a positive rate in Hz (at most 1/dt = {full:g} Hz), "
                              "or --full-rate for every step")
        if rate > full * (1 + 1e-9):
            raise _user_error(f"--output-rate {rate:g} Hz is above the integration rate 1/dt = {full:g} Hz: give "
                              f"at most {full:g}, or --full-rate (or a smaller --dt)")
        try:
            output_stride(rate, args.dt)
        except ValueError:
            from .ride import nearest_output_rates

            eg = " or ".join(f"--output-rate {r:.12g}" for r in nearest_output_rates(rate, args.dt))
            raise _user_error(f"--output-rate {rate:g} Hz must divide the integration rate 1/dt = {full:g} Hz "
                              f"by a whole number (e.g. {eg})") from None


def _class_constants_arg(p):
    p.add_argument("--class-constants", choices=("paper", "fryba"), default="paper",
                   help="A_v of the classes: paper (Table 1, default) or fryba (classes 5, 6 = 1.57e-8, 0.98e-8 "
                        "as in codes citing Fryba, instead of the paper's 1.55e-8, 0.88e-8)")


def _load_surfaces(args):
    if getattr(args, "surfaces_loaded", None) is not None:
        return args.surfaces_loaded
    if not args.surfaces:
        return None
    from leafspring.fem.surfaces import load

    try:
        return load(args.surfaces)
    except (ValueError, OSError) as exc:
        raise _user_error(f"--surfaces {args.surfaces}: {exc}") from None


def _warn_force_channel(surf, where) -> None:
    """One warning line if the surfaces hold another force than the wagon model's (``model.SPRING_FORCE_CHANNEL``);
    surfaces without a recorded channel come from sweeps that knew only the actuator force."""
    import warnings

    from .model import SPRING_FORCE_CHANNEL

    channel = (surf.metadata or {}).get("force_channel", "actuator")
    if channel != SPRING_FORCE_CHANNEL:
        warnings.warn(f"--surfaces {where}: k1, c1 of the {channel} force; the wagon's bogie receives the "
                      f"{SPRING_FORCE_CHANNEL} force (rerun the sweep with --force-channel {SPRING_FORCE_CHANNEL}: "
                      f"its FE points are reused)", stacklevel=2)


def _track(args) -> int:
    from pathlib import Path

    import numpy as np

    from leafspring.io import write_csv, write_json

    import math

    from .plots import track_classes_figure, track_profile_figure
    from .track import GRID_SPACING, class_av, random_track, variance_integral

    conv = "one-sided" if args.one_sided else "paper"
    if args.n_lines is not None and args.n_lines < 1:
        raise _user_error(f"--n-lines {args.n_lines}: give a positive number of lines (or leave it out)")
    try:
        tr = random_track(args.track_class, args.length, args.seed, n_lines=args.n_lines, convention=conv,
                          method=args.method, constants=args.class_constants)
    except ValueError as exc:
        raise _user_error(f"--length/--n-lines: {exc}") from None
    out = Path(args.out)
    x = np.arange(0.0, args.length + 1e-9, GRID_SPACING)
    av = class_av(args.track_class, args.class_constants)

    def rail_and_csv():
        r = tr.profile(x)
        write_csv(out / "track.csv", ["x_m", "irregularity_m"], [x, r])
        return r

    # the rail synthesis (FFT) and the CSV formatting release the GIL: they run on a second thread
    # while the amplitude figure is drawn
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1) as pool:
        fut = pool.submit(rail_and_csv)
        track_classes_figure({c: tr.scaled_to(c, samples=False) for c in range(1, 7)}, out)
        r = fut.result()
    # the other classes: the same lines and phases, so the same rail scaled by sqrt(A_v ratio) (eq. 6)
    track_profile_figure({c: (x, r * math.sqrt(class_av(c, args.class_constants) / av)) for c in range(1, 7)},
                         out, highlight=args.track_class)
    write_json(out / "track.json", {
        "track_class": args.track_class, "A_v": av, "class_constants": args.class_constants,
        "method": args.method, "length_m": args.length,
        "seed": args.seed, "convention": conv, "n_lines": int(tr.amplitudes.size),
        "omega1_cycles_per_m": 0.0233, "omega2_cycles_per_m": 0.131,
        "band_cycles_per_m": [float(tr.frequencies[0]), float(tr.frequencies[-1])],
        "rms_m": float(np.sqrt(np.mean(r**2))), "rms_expected_m": float(np.sqrt(variance_integral(
            av, convention=conv)))})
    print(f"track class {args.track_class}: {x.size} samples, rms {1e3 * np.sqrt(np.mean(r**2)):.2f} mm -> {out}")
    return 0



def _ride(args) -> int:
    if getattr(args, "fe_spring", None) is not None:
        from .fe.commands import run_fe

        return run_fe(args)
    from .outputs import write_ride
    from .ride import DEFAULT_OUTPUT_RATE, RideConfig, simulate_with_companion
    from .track import BumpTrack, random_track

    surf = _load_surfaces(args)
    if surf is not None:
        _warn_force_channel(surf, args.surfaces)
    mode = "linear" if (args.linear or surf is None) else "nonlinear"
    if surf is None and not args.linear:
        log.info("no --surfaces: linear ride with k1, c1 = %s, %s", args.k1, args.c1)
    if args.full_rate:
        rate = None
    elif args.output_rate is not None:
        rate = args.output_rate
    else:   # the default: the rate nearest DEFAULT_OUTPUT_RATE that divides 1/dt (every step if dt is coarser)
        rate = 1.0 / (args.dt * max(1, round(1.0 / (DEFAULT_OUTPUT_RATE * args.dt))))
    try:
        if args.bump:
            track = BumpTrack(length=args.length or 120.0)
        else:
            track = random_track(args.track_class, args.length or 1000.0, args.seed, constants=args.class_constants)
        if getattr(args, "element", None) is not None:
            return _ride_element(args, track, rate)
        cfg = RideConfig(speed=args.speed, mode=mode, k1=args.k1, c1=args.c1, dt=args.dt,
                         fixed_point=args.fixed_point, output_rate=rate)
        res, comp = simulate_with_companion(track, cfg, surf)
        write_ride(res, track, args.out, companion=comp)
    except ValueError as exc:
        raise _user_error(str(exc)) from None
    s = res.summary
    if s.get("tracker_grid_advice"):
        print(f"warning: {s['tracker_grid_advice']}", file=sys.stderr)
    print(f"ride {mode} V={args.speed:g} m/s {'bump' if args.bump else f'class {args.track_class}'}: "
          f"body rms {s['body_accel_rms_m_per_s2']:.4f} max {s['body_accel_max_m_per_s2']:.4f} m/s^2, "
          f"Wz {s['sperling_wz']:.3f}, bogie max {max(s['bogie1_accel_max_m_per_s2'], s['bogie2_accel_max_m_per_s2']):.3f}"
          f" m/s^2 ({s['real_time_factor']:.0f}x real time; kernel {s['kernel_real_time_factor']:.0f}x) -> {args.out}")
    return 0


def _ride_element(args, track, rate) -> int:
    from .element import read_element
    from .element.ride import ElementRideConfig, simulate_element, write_element_ride

    el = getattr(args, "element_loaded", None) or read_element(args.element)
    cfg = ElementRideConfig(speed=args.speed, dt=args.dt, output_rate=rate, element=str(args.element))
    res = simulate_element(track, cfg, el)
    write_element_ride(res, track, args.out)
    s = res.summary
    print(f"ride element V={args.speed:g} m/s {'bump' if args.bump else f'class {args.track_class}'}: "
          f"body rms {s['body_accel_rms_m_per_s2']:.4f} max {s['body_accel_max_m_per_s2']:.4f} m/s^2, "
          f"Wz {s['sperling_wz']:.3f}, spring force rms {s['spring_force_rms_mean_N']:.0f} N "
          f"({s['real_time_factor']:.0f}x real time; kernel {s['kernel_real_time_factor']:.0f}x) -> {args.out}")
    return 0


def _study(args) -> int:
    from leafspring.progress import Progress

    from .study import DEFAULT_SPEEDS, run_study, write_study

    modes = ("linear",) if (args.linear or not args.surfaces) else ("linear", "nonlinear")
    if args.surfaces:
        _warn_force_channel(_load_surfaces(args), args.surfaces)
    speeds = tuple(args.speeds) if args.speeds else DEFAULT_SPEEDS
    bar = None

    def progress(done, total):
        nonlocal bar
        if bar is None:
            bar = Progress(total, "ride-study")
        else:
            bar.update(done - bar.done)

    try:
        rows = run_study(args.classes, speeds, modes, length=args.length or 1000.0, seed=args.seed,
                         surfaces=args.surfaces, k1=args.k1, c1=args.c1, dt=args.dt, workers=args.workers,
                         scheduler=args.scheduler, class_constants=args.class_constants, progress=progress)
    except ValueError as exc:
        raise _user_error(str(exc)) from None
    except (OSError, TimeoutError, RuntimeError) as exc:
        if args.scheduler is None:
            raise
        raise _user_error(f"--scheduler {args.scheduler}: {type(exc).__name__}: {exc}") from None
    finally:
        if bar is not None:
            bar.close()
    write_study(rows, args.out, {"classes": args.classes, "speeds": speeds, "modes": modes,
                                 "length_m": args.length or 1000.0, "seed": args.seed, "surfaces": args.surfaces,
                                 "k1": args.k1, "c1": args.c1, "dt": args.dt,
                                 "class_constants": args.class_constants})
    from .study import coverage_advice

    if args.surfaces and (advice := coverage_advice(rows, args.surfaces)):
        print(f"warning: {advice}", file=sys.stderr)
    print(f"ride-study: {len(rows)} rides -> {args.out}/study.csv")
    return 0
