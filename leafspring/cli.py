"""The ``leafspring`` command: a thin layer that parses arguments and calls the library.

Subcommands are registered by small modules, one per part of the project, each
exposing ``register(subparsers)``; their handlers import the heavy library code
lazily so ``leafspring --help`` stays fast.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import math
import sys
import traceback
import warnings
from pathlib import Path

# Modules that add subcommands (each has register(subparsers)).
COMMAND_MODULES = (
    "leafspring.fem.commands",
    "leafspring.fem.sweep_commands",
    "leafspring.vehicle.commands",
    "leafspring.vehicle.element.commands",
    "leafspring.vehicle.element.fmu",
    "leafspring.gap.commands",
)


#: What the user guide's command table shows of each subcommand beside its own one-line help (the table is
#: written from the parsers by ``docs/_ext/leafspring_docs.py``; a subcommand missing here, or an option
#: named here that its parser lacks, stops the docs build). Per subcommand: ``options``, the optional
#: options its synopsis shows beside the required ones; ``outputs``, the main files it writes into ``--out``;
#: ``modes``, further rows for an option that changes what the command does (the row's description is that
#: option's own help): option -> (options shown with it, outputs).
COMMAND_DOCS = {
    "mesh": {"options": ("--spring", "--format"), "outputs": "`mesh.vtu` or `mesh.xdmf`"},
    "static": {"options": ("--spring",),
               "outputs": "`static.csv`, `summary.json`, `static.png`, `assembly.png`"},
    "cyclic": {"options": ("--spring", "--force-channel"),
               "outputs": "`cyclic.csv`, `summary.json`, `loop.png`, `assembly.png` (`--export-vtk`: "
                          "`cyclic.xdmf`)"},
    "impact": {"options": ("--spring", "--preload"),
               "outputs": "`impact_<P>N.csv` per preload, `summary.json`, `impact.png`, `assembly.png`",
               "modes": {"--identify": (("--write-spring",),
                                        "`identify.json`; `--write-spring`: the spring file with that "
                                        "`[damping]`")}},
    "sweep": {"options": ("--spring", "--amplitudes", "--frequencies", "--workers", "--force-channel"),
              "outputs": "`surfaces.csv`, `surfaces.json`, `points/` (one file a grid point, resumable), "
                         "`S_D_*.png`"},
    "track": {"options": ("--track-class", "--length"),
              "outputs": "`track.csv`, `track.json`, `track.png`, `track_classes.png`"},
    "ride": {"options": ("--surfaces", "--speed", "--track-class", "--length"),
             "outputs": "`ride.csv`, `k1c1.csv`, `track.csv`, `summary.json`, `ride_*.png`",
             "modes": {"--element": ((), "as `ride`, with each axle's spring force in `ride.csv`"),
                       "--fe-spring": (("--duration",),
                                       "as `ride`, with bogie and spring-force RMS and each spring's FE energy "
                                       "balance in `summary.json`; `fe_ride.checkpoint` (resumable)")}},
    "ride-study": {"options": ("--surfaces", "--speeds", "--classes", "--workers"),
                   "outputs": "`study.csv`, `study.json`, `study_rms.png`, `study_max.png`, `study_wz.png`"},
    "element": {"options": ("--spring", "--surfaces"),
                "outputs": "`element.toml` (for `ride --element`), `element_fit.csv`, `element_fit.png`, "
                           "`fe/` (the FE cyclic tests, resumable)"},
    "export-fmu": {"options": (), "outputs": "the `.fmu` file `--out` names"},
    "make-campaign": {"options": ("--param", "--noise", "--spring"),
                      "outputs": "a campaign folder (`campaign.toml`, `spring.toml`, one CSV a test); the "
                                 "label beside it (`<out>.label.json`)"},
    "simulate-campaign": {"options": ("--spring",),
                          "outputs": "a campaign folder of the same tests, the virtual rig's records"},
    "diagnose": {"options": ("--calibrated-spring", "--workers"),
                 "outputs": "`report.md`, `report.json`, `heatmap.png`, `loops.png`, `static_impact.png`; "
                            "`--calibrated-spring`: the spring file with the fitted friction"},
}


class UserError(Exception):
    """An error caused by the user's input; printed without a traceback, exit code 2."""


class RunError(Exception):
    """A run failed part-way; the message says what failed and what was kept. Exit code 1."""


EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


# ---------------------------------------------------------------------------------------------
# argument checks shared by the command modules (cheap: no computation, no output)
# ---------------------------------------------------------------------------------------------

def check_number(option: str, value, *, unit: str = "", positive: bool = True, minimum=None,
                 integer: bool = False, example=None):
    """``value`` of ``option`` (None = not given, passes); raises :class:`UserError` unless it is a
    finite number, > 0 when ``positive``, >= ``minimum`` when given."""
    if value is None:
        return None
    u = f" {unit}" if unit else ""
    eg = f" (e.g. {option} {example})" if example is not None else ""
    if not math.isfinite(value):
        raise UserError(f"{option} {value!r}{u}: give a finite number{eg}")
    if minimum is not None and value < minimum:
        raise UserError(f"{option} {value!r}{u}: give {'an integer' if integer else 'a number'} "
                        f">= {minimum}{eg}")
    if positive and minimum is None and not value > 0:
        raise UserError(f"{option} {value!r}{u}: give a positive {'integer' if integer else 'number'}{eg}")
    return value


def add_allow_unknown_keys(p) -> None:
    """``--allow-unknown-keys`` for a command that reads a spring file."""
    p.add_argument("--allow-unknown-keys", action="store_true",
                   help="ignore keys the spring file format does not know, with a warning (default: an unknown "
                        "key, e.g. a typo such as liner_lenght, is an error naming the nearest known key)")


def check_out_dir(path, option: str = "--out") -> None:
    """Refuse an output folder that cannot be created or written, before any computation: an
    existing file of that name, a file on the way to it, a read-only or forbidden place. Writes
    nothing (a probe file in the nearest existing folder is created and removed at once)."""
    import tempfile

    if path is None:
        return
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{option} {path}: a file of that name exists; give a folder name (new or existing)")
    q = p
    while not q.exists():
        if q.is_symlink():
            raise UserError(f"{option} {path}: {q} is a dangling symbolic link; remove it or choose another folder")
        q = q.parent
    if not q.is_dir():
        raise UserError(f"{option} {path}: {q} is a file, so the folder cannot be created; choose another folder")
    try:
        with tempfile.TemporaryFile(dir=q):
            pass
    except OSError as exc:
        raise UserError(f"{option} {path}: cannot write in {q} ({exc.strerror or exc}); "
                        f"choose a writable folder") from None


def check_out_file(path, option: str) -> None:
    """Like :func:`check_out_dir` for an output *file*: not a folder, its folder writable."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{option} {path}: is a folder; give a file name")
    check_out_dir(p.parent if str(p.parent) else ".", option=f"{option} {path}: its folder")


def build_parser() -> argparse.ArgumentParser:
    from leafspring import __version__

    parser = argparse.ArgumentParser(
        prog="leafspring",
        description="Parabolic leaf springs: beam FE with frictional contact, rig tests, stiffness/damping "
                    "surfaces, 6-DOF wagon ride, sim-to-real gap diagnosis.",
        epilog="Exit codes: 0 success, 1 a run failed (what finished is kept and named), 2 bad input "
               "(options, spring file, campaign data), 130 interrupted.")
    parser.add_argument("--version", action="version", version=f"leafspring {__version__}")
    _global_options(parser, False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        mod.register(sub)
    for p in sub.choices.values():  # 'leafspring static --debug' as well as 'leafspring --debug static'
        _global_options(p, argparse.SUPPRESS)
    return parser


def _global_options(parser, default) -> None:
    """-v/--verbose and --debug, on the top-level parser (default False) and on every subcommand
    (default SUPPRESS, so that an option given before the subcommand is not reset by its parser)."""
    parser.add_argument("-v", "--verbose", action="store_true", default=default, help="log progress details")
    parser.add_argument("--debug", action="store_true", default=default,
                        help="on an error, also print the Python traceback (for bug reports)")


def parse_and_check(argv, parser=None) -> argparse.Namespace:
    """Parse ``argv`` and run the command's input checks (no computation, no output).

    Raises ``SystemExit(2)`` for what argparse rejects and :class:`UserError` (or a spring/campaign
    reader error) for the rest.
    """
    parser = parser or build_parser()
    args = parser.parse_args(argv)
    check = getattr(args, "check", None)
    if check is not None:
        check(args)
    return args


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"leafspring: warning: {message}", file=sys.stderr)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "command", None):
        parser.print_help()
        return 0
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _run(args)


def _run(args) -> int:
    from leafspring.io import record_writes

    name = f"leafspring {args.command}"
    with record_writes() as written:
        try:
            return _call(args)
        except KeyboardInterrupt:
            print(f"\n{name}: interrupted; {kept_text(written)}", file=sys.stderr)
            return EXIT_INTERRUPTED
        except Exception as exc:  # noqa: BLE001 - never a bare traceback for a user
            bad_input, failed = _error_types()
            if isinstance(exc, bad_input):
                _report(args, name, exc)
                return EXIT_BAD_INPUT
            if isinstance(exc, failed):
                _report(args, name, exc)
                return EXIT_FAILED
            if isinstance(exc, OSError):  # e.g. the disk filled up while writing results
                where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
                _report(args, name, f"{where}{exc.strerror or exc}; {kept_text(written)}", exc)
                return EXIT_FAILED
            _report(args, name, f"internal error ({type(exc).__name__}: {exc}); please report it with the "
                                f"output of 'leafspring --debug {args.command} ...'", exc)
            return EXIT_FAILED


def _call(args) -> int:
    check = getattr(args, "check", None)
    if check is not None:
        check(args)
    return int(args.func(args) or 0)


def kept_text(paths) -> str:
    """What a stopped run kept: 'nothing was written', the files (up to 4), or a count per folder."""
    files = list(dict.fromkeys(Path(p) for p in paths))
    if not files:
        return "nothing was written"
    if len(files) <= 4:
        return "kept " + ", ".join(str(p) for p in files)
    per_dir = {}
    for p in files:
        per_dir[p.parent] = per_dir.get(p.parent, 0) + 1
    return f"kept {len(files)} finished files (" + ", ".join(f"{n} in {d}" for d, n in per_dir.items()) + ")"


def _report(args, name, msg, exc=None):
    exc = exc if exc is not None else msg
    if getattr(args, "debug", False):
        traceback.print_exception(exc, file=sys.stderr)
    text = " ".join(str(msg).split("\n")) if not getattr(args, "debug", False) else str(msg)
    print(f"{name}: error: {text}", file=sys.stderr)


def _error_types():
    """(bad input, failed run): library error types whose message is complete and user-facing.

    Looked up among the modules already imported, after an error: a class whose module the command never
    imported cannot have been raised, and a command's start does not pay for importing them all.
    """
    bad, failed = [UserError], [RunError]
    for mod, cls, into in (("leafspring.fem.spring", "SpringFileError", bad),
                           ("leafspring.gap.campaign", "CampaignError", bad),
                           ("leafspring.fem.solver.explicit", "SimulationError", failed),
                           ("leafspring.fem.surfaces", "SweepError", failed),
                           ("leafspring.parallel", "WorkerError", failed)):
        found = getattr(sys.modules.get(mod), cls, None)
        if found is not None:
            into.append(found)
    return tuple(bad), tuple(failed)


if __name__ == "__main__":
    sys.exit(main())
