"""CLI subcommands of the gap diagnosis: make-campaign, simulate-campaign, diagnose."""
from __future__ import annotations

MODEL_HELP = ("virtual rig: 'fe' (leafspring.fem.rig, cached), 'surrogate' (the fast 1-D model alone; for a spring "
              "meshed whole, fitted once to that spring's own cached FE records) or 'auto' (fe when available)")


def register(sub) -> None:
    import argparse

    from .effects import effects_help

    p = sub.add_parser("make-campaign", help="synthetic measured campaign: model + one effect + sensor noise",
                       description="Write a synthetic measured campaign: the model's records of the standard test "
                                   "programme with one effect applied and white sensor noise; the label (effect "
                                   "and parameters) goes outside the campaign folder.",
                       epilog=effects_help(for_make=True) + "\nexample: leafspring make-campaign --effect "
                              "series_compliance --param stiffness=6e7 --noise 0.002 --out camp",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--effect", required=True,
                   help="effect name (listed below), 'none', or 'displacement_drift' (outside the library)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="effect parameter (repeat; names, units and ranges below); a bare VALUE sets a "
                        "one-parameter effect")
    p.add_argument("--noise", type=float, default=0.0,
                   help="sensor noise: std = NOISE x each channel's full scale (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise, default 0")
    p.add_argument("--out", required=True, help="campaign folder to write (created if missing)")
    p.add_argument("--label", help="label file (default <out>.label.json, outside the campaign folder)")
    p.add_argument("--spring", help="spring file (default: the shipped reference spring)")
    p.add_argument("--grid", choices=("full", "small"), default="full",
                   help="test programme: full = static + 12 cyclic + 4 impacts; small = static + 4 cyclic + 2 impacts")
    _model_args(p)
    p.set_defaults(func=_make, check=_check_make)

    p = sub.add_parser("simulate-campaign", help="repeat a campaign's tests on the virtual rig",
                       description="Write a campaign folder (same format and test names) holding what the "
                                   "virtual rig predicts for each test of CAMPAIGN_DIR.")
    p.add_argument("campaign", metavar="CAMPAIGN_DIR", help="campaign folder (campaign.toml + CSVs)")
    p.add_argument("--out", required=True, help="folder for the simulated campaign (created if missing)")
    p.add_argument("--spring", help="spring file to simulate instead of the campaign's")
    _model_args(p)
    p.set_defaults(func=_simulate, check=_check_simulate)

    from .effects import LIBRARY

    p = sub.add_parser("diagnose", help="where the model misses the rig data, which effect explains it, how far",
                       description="Compare a campaign with the virtual rig, fit each candidate effect on "
                                   "training folds of the tests and rank them by the gap left on the held-out "
                                   "tests. Candidate effects: " + ", ".join(LIBRARY) + ".",
                       epilog=DIAGNOSE_EPILOG + "\n\n" + effects_help(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("campaign", metavar="CAMPAIGN_DIR", help="campaign folder (campaign.toml + CSVs)")
    p.add_argument("--out", required=True, help="report folder (created if missing)")
    p.add_argument("--folds", type=int, default=None, help="cross-validation folds over tests (default 4, 3 if <10 tests)")
    p.add_argument("--no-plots", action="store_true", help="write report.md and report.json without the figures")
    p.add_argument("--calibrated-spring", metavar="OUT.toml", default=None,
                   help="write the nominal spring with the fitted spring properties (friction law) here, for "
                        "'sweep --spring OUT.toml'; rig corrections (series compliance, delay, gain, fixture mass, "
                        "...) are listed separately in the report")
    p.add_argument("--workers", type=int, default=None,
                   help="local processes for the FE runs a first campaign of a spring needs (default: all cores)")
    _model_args(p)
    p.set_defaults(func=_diagnose, check=_check_diagnose)


DIAGNOSE_EPILOG = """outputs in OUT:
  report.md          for an engineer: verdict, ranking by held-out gap, gap per test (where), the
                     surrogate and its error, the noise estimated from the data, the figures
  report.json        the same as data: verdict (an effect name, 'none' or 'unexplained'), ranking with
                     fitted parameters, gap before, ties, localisation per test, noise, folds, thresholds
  heatmap.png        per-test, per-feature z-scores before and after the best candidate (grey,
                     hatched: a feature of another test kind)
  loops.png          measured, model and best-candidate cyclic loops, the residual under each
  static_impact.png  the static test and the impact decays, measured and predicted, with residuals
Verdict 'none': model and data agree within the noise estimated from the data (the 'after' panel of
the heat map is then left empty). Exit code 2 for a malformed campaign, 1 if the diagnosis fails."""


def _check_common(args, campaign: bool):
    from leafspring.cli import check_number, check_out_dir

    check_number("--element-size", args.element_size, unit="m", example=0.02)
    check_out_dir(args.cache, option="--cache")
    if campaign:
        from .campaign import read_campaign

        args.campaign_data = read_campaign(args.campaign, allow_unknown_keys=args.allow_unknown_keys)
    check_out_dir(args.out)


def _check_make(args):
    from leafspring.cli import check_number, check_out_file
    from leafspring.fem.spring import load_spring

    from .effects import EFFECTS, OUTSIDE

    if args.effect != "none" and args.effect not in EFFECTS and args.effect not in OUTSIDE \
            and not _combination(args.effect):
        raise _user_error(f"--effect {args.effect!r}: expected none, {', '.join(EFFECTS)} or displacement_drift")
    check_number("--noise", args.noise, positive=False, minimum=0.0, example=0.002)
    params = _parse_params(args.effect, args.param)
    if args.effect != "none":
        from .effects import validate_params

        try:
            params = validate_params(args.effect, params)
        except ValueError as exc:
            raise _user_error(str(exc)) from None
    args.effect_params = params
    args.spring_spec = load_spring(args.spring, allow_unknown_keys=args.allow_unknown_keys)
    check_out_file(args.label, "--label")
    _check_common(args, campaign=False)


def _check_simulate(args):
    from leafspring.fem.spring import load_spring

    args.spring_spec = load_spring(args.spring, allow_unknown_keys=args.allow_unknown_keys) if args.spring else None
    _check_common(args, campaign=True)


def _check_diagnose(args):
    from leafspring.cli import check_number

    check_number("--folds", args.folds, minimum=2, integer=True, example=4)
    check_number("--workers", args.workers, minimum=1, integer=True, example=2)
    if args.calibrated_spring is not None:
        from leafspring.cli import check_out_file

        check_out_file(args.calibrated_spring, "--calibrated-spring")
    _check_common(args, campaign=True)


def _model_args(p):
    from leafspring.cli import add_allow_unknown_keys

    add_allow_unknown_keys(p)
    p.add_argument("--model", choices=("auto", "fe", "surrogate"), default="auto", help=MODEL_HELP)
    p.add_argument("--element-size", type=float, default=None, help="FE element size [m] (SolverSettings)")
    p.add_argument("--cache", default=None, help="FE result cache folder (default ~/.cache/leafspring/gap)")


def _user_error(msg):
    from leafspring.cli import UserError

    return UserError(msg)


def _combination(effect) -> bool:
    """Whether ``--effect`` names several effects (``a+b``); a bad combination is a user error."""
    from .effects import effect_def

    if "+" not in effect:
        return False
    try:
        effect_def(effect)
    except ValueError as exc:
        raise _user_error(f"--effect: {exc}") from None
    return True


def _parse_params(effect, items):
    from .effects import EFFECTS, OUTSIDE, effect_def

    d = EFFECTS.get(effect) or OUTSIDE.get(effect) or (effect_def(effect) if _combination(effect) else None)
    if d is None:
        return {}
    out = {}
    for it in items:
        if "=" in it:
            k, v = it.split("=", 1)
        elif len(d.params) == 1:
            k, v = d.params[0].name, it
        else:
            raise _user_error(f"--param {it!r}: effect {effect} has several parameters; write NAME=VALUE "
                              f"({', '.join(p.name for p in d.params)})")
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise _user_error(f"--param {it!r}: {v!r} is not a number") from None
    return out


def _stage(text) -> None:
    """A one-line status of a long command's current stage, on stderr."""
    import sys

    print(text, file=sys.stderr, flush=True)


def _make(args) -> int:
    from leafspring.progress import Progress

    from .model import fitted_surrogate, make_rig
    from .synth import campaign_grid, friction_of, make_campaign

    if getattr(args, "spring_spec", None) is None:
        _check_make(args)
    spring, params = args.spring_spec, args.effect_params
    try:
        rig = make_rig(spring, args.model, args.element_size, args.cache)
    except ValueError as exc:
        raise _user_error(str(exc)) from None
    conds = campaign_grid(spring, args.grid)
    _stage(f"make-campaign: {len(conds)} tests ({args.grid} grid), effect {args.effect}, {rig.name} model")
    if hasattr(rig, "prefetch"):  # the FE records the surrogate fit and the campaign need, with their own bar
        fr = friction_of(args.effect, params)
        jobs = [(c, None) for c in conds] + [(c, fr) for c in conds if fr is not None]
        todo = rig.missing(jobs)
        if todo:
            _stage(f"make-campaign: {len(todo)} FE records to compute (cached per spring; a first run also "
                   f"compiles the FE kernels)")
            fe_pr = Progress(len(todo), "FE records")
            try:
                rig.prefetch(todo, progress=fe_pr)
            finally:
                fe_pr.close()
    if rig.name != "surrogate":
        _stage("make-campaign: fitting the surrogate (for the impact effects) to the FE records")
    surrogate, _ = fitted_surrogate(rig, conds)
    pr = Progress(len(conds), "make-campaign")
    try:
        label = make_campaign(spring, args.out, rig, surrogate, effect=args.effect, params=params, noise=args.noise,
                              seed=args.seed, grid=args.grid, label_path=args.label, progress=pr)
    except ValueError as exc:
        raise _user_error(str(exc)) from None
    finally:
        pr.close()
    print(f"wrote campaign {args.out} ({len(conds)} tests, {rig.name} model); label: {label}")
    return 0


def _simulate(args) -> int:
    from leafspring.fem.spring import load_spring
    from leafspring.progress import Progress

    from .campaign import read_campaign
    from .model import make_rig
    from .synth import simulate_campaign

    unk = args.allow_unknown_keys
    camp = getattr(args, "campaign_data", None) or read_campaign(args.campaign, allow_unknown_keys=unk)
    spring = getattr(args, "spring_spec", None) or (load_spring(args.spring, allow_unknown_keys=unk) if args.spring
                                                    else camp.spring)
    try:
        rig = make_rig(spring, args.model, args.element_size, args.cache)
    except ValueError as exc:
        raise _user_error(str(exc)) from None
    pr = Progress(len(camp.tests), "simulate-campaign")
    try:
        simulate_campaign(camp, rig, args.out, progress=pr)
    finally:
        pr.close()
    print(f"wrote {args.out}: {len(camp.tests)} tests predicted by the {rig.name} model")
    return 0


def _diagnose(args) -> int:
    from pathlib import Path

    from leafspring.progress import Progress

    from .campaign import read_campaign
    from .diagnose import campaign_jobs, run_diagnosis
    from .effects import LIBRARY
    from .model import make_rig
    from .report import write_report

    camp = getattr(args, "campaign_data", None) or read_campaign(args.campaign,
                                                                 allow_unknown_keys=args.allow_unknown_keys)
    try:
        rig = make_rig(camp.spring, args.model, args.element_size, args.cache)
    except ValueError as exc:
        raise _user_error(str(exc)) from None
    if hasattr(rig, "prefetch"):  # the FE runs a first campaign of a spring needs, with their own bar
        todo = rig.missing(campaign_jobs(camp))
        if todo:
            fe_pr = Progress(len(todo), "FE runs (cached per spring)")
            try:
                rig.prefetch(todo, workers=args.workers, progress=fe_pr)
            finally:
                fe_pr.close()
    pr = Progress(len(LIBRARY) + 1, "diagnose")
    try:
        rep = run_diagnosis(camp, rig=rig, n_folds=args.folds, progress=pr, workers=args.workers)
    except ValueError as exc:
        if type(exc) is ValueError:
            raise _user_error(str(exc)) from None
        raise
    finally:
        pr.close()
    if args.calibrated_spring:
        from leafspring.io import atomic_write

        from .diagnose import calibration

        spec, cal = calibration(rep, camp.spring)
        head = [f"# calibrated by 'leafspring diagnose {args.campaign}': verdict {rep['verdict']}"]
        if cal["solver_settings"]:
            head.append(f"# friction law for SolverSettings: {cal['solver_settings']}")
        if cal["rig_corrections"]:
            head.append(f"# rig corrections (not in this file): {cal['rig_corrections']}")
        Path(args.calibrated_spring).parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(Path(args.calibrated_spring)) as fh:
            fh.write("\n".join(head) + "\n" + spec.to_toml())
        cal["spring_file"] = str(args.calibrated_spring)
        rep["calibration"] = cal
    from .report import budget_origin

    write_report(rep, Path(args.out), figures=not args.no_plots)
    if rig.name == "fe":
        _stage(f"diagnose: {budget_origin(rep.get('model_budget'))}")
    b = rep["ranking"][0]
    print(f"verdict: {rep['verdict']} (gap {rep['gap_before']:.2f} -> {b['gap_after_heldout']:.2f} with "
          f"{b['effect']}, held out); report: {Path(args.out) / 'report.md'}")
    return 0
