"""``leafspring ride --fe-spring [FILE]``: the options, checks and handler of the FE-in-the-loop ride
(:mod:`leafspring.vehicle.fe.loop`); :mod:`leafspring.vehicle.commands` hands the ride over to them when
``--fe-spring`` is given. Light at import: the library is imported inside the handler."""
from __future__ import annotations

FE_EPILOG = """with --fe-spring (the FE spring in the loop, one FE spring per axle, its force doubled for the pair):
  ride.csv           as above, plus spring_force_axle1..4_N: one spring's force about its preload
                     (compression positive; the support reactions, or the actuator force with --fe-force actuator)
  track.csv          the rail ridden
  summary.json       body accel RMS / max, Sperling Wz, bogie RMS / max, spring-force RMS, the FE energy-balance
                     error of each spring, FE step and mesh, wall and CPU time per process
  fe_ride.checkpoint while running: the ride so far; rerunning the same command resumes from it"""


def add_fe_arguments(ride) -> None:
    """Add the FE-in-the-loop options to the ``ride`` parser."""
    g = ride.add_argument_group("FE spring in the loop")
    g.add_argument("--fe-spring", nargs="?", const="", default=None, metavar="SPRING_FILE",
                   help="ride with the FE model of the spring on every axle (co-simulation; --dt is the exchange "
                        "step, the FE sub-cycles at its own stable step); SPRING_FILE: a spring file (TOML), "
                        "default the shipped reference spring. The clamp is driven by the axle's deflection about "
                        "the preload, the tips sit on the bogie frame; slow: ~5-10 s per ride second on 2 cores")
    g.add_argument("--fe-element-size", type=float, default=None, metavar="M",
                   help="FE element size [m], default 0.020 (the rig tests' default)")
    g.add_argument("--fe-fast", action="store_true", default=None,
                   help="the FE springs with the assembled mesh's stable step and the inertias that set it scaled "
                        "(horizontal x 8, rotary x 4, the elements' relative transverse motion x 5; about 3x faster, "
                        "the force within 0.2 %% RMS of the default on a class-4 ride, "
                        "benchmarks/results/fe_spring.md)")
    g.add_argument("--fe-force", choices=("supports", "actuator"), default=None,
                   help="force returned to the wagon: supports (default: the reaction at the spring's tips, the "
                        "force it puts into the bogie frame) or actuator (the clamp force, clamp-side inertia in it)")
    g.add_argument("--fe-workers", type=int, default=None, metavar="N",
                   help="processes for the four FE springs, this one included (default: all cores, at most 4)")
    g.add_argument("--duration", type=float, default=None, metavar="S",
                   help="with --fe-spring: ride time [s] (default: until the leading axle reaches the end of the "
                        "track)")
    ride.epilog = (ride.epilog or "") + "\n" + FE_EPILOG


FE_ONLY = ("--fe-element-size", "--fe-fast", "--fe-force", "--fe-workers", "--duration")


def spring_options_given(args) -> list[str]:
    """The options that set the ride's spring the surface way (surfaces, linear k1/c1, fixed point) given on
    the command line: what ``--fe-spring`` and ``--element`` each replace, so either refuses them."""
    given = (("--surfaces", args.surfaces is not None), ("--linear", bool(args.linear)),
             ("--k1", args.k1 is not None), ("--c1", args.c1 is not None), ("--fixed-point", bool(args.fixed_point)))
    return [opt for opt, on in given if on]


def check_not_fe(args) -> None:
    """A ride without --fe-spring refuses the FE-in-the-loop options (one line, exit 2)."""
    from leafspring.cli import UserError

    for opt in FE_ONLY:
        if getattr(args, opt[2:].replace("-", "_"), None) is not None:
            raise UserError(f"{opt} goes with --fe-spring (the FE spring in the loop); add --fe-spring or drop {opt}")


def check_fe(args) -> None:
    """One-line errors (exit 2) before any work; loads the spring file."""
    from leafspring.cli import UserError, check_number, check_out_dir
    from leafspring.fem.spring import SpringFileError, load_spring

    clash = spring_options_given(args) + (["--element"] if getattr(args, "element", None) is not None else [])
    if clash:
        raise UserError(f"{clash[0]} does not go with --fe-spring (the FE spring replaces k1, c1 and the surfaces); "
                        f"drop one of the two")
    check_number("--speed", args.speed, unit="m/s", example=20)
    check_number("--length", args.length, unit="m", example=1300)
    check_number("--dt", args.dt, unit="s", example=1e-3)
    check_number("--fe-element-size", args.fe_element_size, unit="m", example=0.02)
    check_number("--fe-workers", args.fe_workers, minimum=1, integer=True, example=2)
    check_number("--duration", args.duration, unit="s", example=60)
    from .loop import MAX_EXCHANGE_STEP

    if args.dt > MAX_EXCHANGE_STEP:
        raise UserError(f"--dt {args.dt!r} s: the exchange step must resolve the wagon's 25 Hz modes; give at most "
                        f"{MAX_EXCHANGE_STEP} (default 1e-3)")
    try:
        args.fe_spec = load_spring(args.fe_spring or None)
    except SpringFileError as exc:
        raise UserError(f"--fe-spring: {exc}") from None
    if args.fe_spec.needs_full_model:
        raise UserError(f"--fe-spring {args.fe_spring}: a whole-spring model (eyes, shackles, asymmetric leaves) is "
                        f"not supported in the loop yet; give a spring of the reference idealisation")
    if args.output_rate is not None:
        from leafspring.vehicle.ride import output_stride

        try:
            output_stride(args.output_rate, args.dt)
        except ValueError as exc:
            raise UserError(f"--output-rate: {exc}") from None
    check_out_dir(args.out)


def run_fe(args) -> int:
    """The handler of ``ride --fe-spring``."""
    from pathlib import Path

    from leafspring.cli import UserError
    from leafspring.parallel import default_workers
    from leafspring.progress import Progress

    from .loop import FERideConfig, ride_fe, write_fe_ride
    from leafspring.vehicle.ride import DEFAULT_OUTPUT_RATE
    from leafspring.vehicle.track import BumpTrack, random_track

    if args.full_rate:
        rate = None
    elif args.output_rate is not None:
        rate = args.output_rate
    else:
        rate = 1.0 / (args.dt * max(1, round(1.0 / (DEFAULT_OUTPUT_RATE * args.dt))))
    workers = args.fe_workers or min(4, default_workers())
    bar = None

    def progress(done, total):
        nonlocal bar
        if bar is None:
            bar = Progress(total, "ride --fe-spring")
        bar.update(done - bar.done)

    try:
        if args.bump:
            track = BumpTrack(length=args.length or 120.0)
        else:
            track = random_track(args.track_class, args.length or 1000.0, args.seed, constants=args.class_constants)
        cfg = FERideConfig(speed=args.speed, dt=args.dt, spring=args.fe_spring or None,
                           element_size=args.fe_element_size or 0.020, channel=args.fe_force or "supports",
                           workers=workers, output_rate=rate, fast=bool(args.fe_fast))
        Path(args.out).mkdir(parents=True, exist_ok=True)
        res = ride_fe(track, cfg, duration=args.duration, out_dir=args.out, progress=progress)
        s = write_fe_ride(res, track, args.out)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    where = "bump" if args.bump else f"class {args.track_class}"
    print(f"ride fe V={args.speed:g} m/s {where}: body rms {s['body_accel_rms_m_per_s2']:.4f} max "
          f"{s['body_accel_max_m_per_s2']:.4f} m/s^2, Wz {s['sperling_wz']:.3f}, bogie rms "
          f"{s['bogie_accel_rms_m_per_s2']:.3f} m/s^2, spring force rms {s['spring_force_rms_N']:.0f} N, FE energy "
          f"balance {s['energy_balance_error_max']:.1e} ({s['duration_s']:.1f} s ride in {s['wall_time_s']:.0f} s"
          f") -> {args.out}")
    return 0
