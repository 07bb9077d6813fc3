"""CLI subcommand ``leafspring element``: identify the hysteretic spring element of a spring from FE cyclic tests.

The handler runs the FE cyclic tests through the resumable sweep engine into ``OUT/fe`` (a rerun reuses every
finished test), fits the element (:func:`leafspring.vehicle.element.identify_element`) and writes
``element.toml``, ``element_fit.csv`` and ``element_fit.png``. ``leafspring ride --element OUT/element.toml``
rides on it.
"""
from __future__ import annotations

import sys

EPILOG = """outputs in OUT:
  element.toml       the element (version 1): k_inf, the sliders' stiffnesses and slip displacements, c_s,
                     the spring's digest and the fit's errors (read by `leafspring ride --element`)
  element_fit.csv    per amplitude: S and E of the FE and of the element's own loops, relative errors
  element_fit.png    S(A) and E(A), FE and element, and the errors against the goals (2 %, 10 %)
  fe/                the FE cyclic tests (a sweep folder: points/, surfaces.csv), reused on reruns"""


def register(sub) -> None:
    """Add ``element`` to the ``leafspring`` parser."""
    import argparse

    p = sub.add_parser(
        "element", help="identify the hysteretic spring element (Iwan model) of a spring for the ride",
        description="Identify a multi-slider (Iwan / Masing) element of one spring about its preload: N Jenkins "
                    "elements (spring + Coulomb slider) in parallel with a spring and the structural damping, "
                    "fitted by non-negative least squares to the S and E of FE cyclic tests at 2 Hz over 0.05-20 "
                    "mm (or to the lowest frequency of a sweep, --surfaces). The ride uses it with "
                    "`leafspring ride --element OUT/element.toml`.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--spring", metavar="FILE", default=None,
                   help="spring file (TOML); default: the shipped reference spring")
    p.add_argument("--amplitudes", type=float, nargs="+", default=None, metavar="M",
                   help="amplitudes of the FE cyclic tests [m] (default 12 log-spaced 5e-5 .. 0.02)")
    p.add_argument("--frequency", type=float, default=None, metavar="HZ", help="their frequency, default 2")
    p.add_argument("--surfaces", metavar="DIR", default=None,
                   help="fit to this sweep's loops at its lowest frequency instead of running FE tests")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes (default all cores)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.set_defaults(func=run, check=check)


def check(args) -> None:
    """Input checks (no computation, no output)."""
    from pathlib import Path

    from leafspring.cli import UserError, check_number, check_out_dir
    from leafspring.fem.spring import load_spring

    for a in args.amplitudes or []:
        check_number("--amplitudes", a, unit="m", example=0.005)
    if args.amplitudes is not None and len(set(args.amplitudes)) < 2:
        raise UserError("--amplitudes: give at least two distinct amplitudes [m]")
    check_number("--frequency", args.frequency, unit="Hz", example=2)
    check_number("--workers", args.workers, minimum=1, integer=True, example=2)
    if args.surfaces is not None:
        if args.amplitudes is not None or args.frequency is not None:
            raise UserError("--surfaces fits a sweep's loops: drop --amplitudes/--frequency (or drop --surfaces)")
        from leafspring.fem.surfaces import load

        if not Path(args.surfaces).exists():
            raise UserError(f"--surfaces {args.surfaces}: not found; give a sweep folder (leafspring sweep --out DIR)")
        try:
            args.surfaces_loaded = load(args.surfaces)
        except (ValueError, OSError) as exc:
            raise UserError(f"--surfaces {args.surfaces}: {exc}") from None
        if args.surfaces_loaded.amplitudes.size < 2:
            raise UserError(f"--surfaces {args.surfaces}: needs at least two amplitudes")
    args.spring_spec = load_spring(args.spring)
    check_out_dir(args.out)


def run(args) -> int:
    from pathlib import Path

    from leafspring.cli import UserError
    from leafspring.io import write_csv
    from leafspring.progress import Progress

    from . import ID_AMPLITUDES, ID_FREQUENCY, identify_element

    if getattr(args, "spring_spec", None) is None:
        check(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bar = None

    def progress(done, total):
        nonlocal bar
        if bar is None:
            bar = Progress(total, label="FE cyclic tests")
            bar.update(done, note=f"({done} reused)" if done else "")
        else:
            bar.update(done - bar.done)

    try:
        el, table = identify_element(
            args.spring_spec, out, amplitudes=args.amplitudes or ID_AMPLITUDES,
            frequency=args.frequency or ID_FREQUENCY, surfaces=getattr(args, "surfaces_loaded", None),
            workers=args.workers, progress=progress, spring_source=str(args.spring or "reference-spring.toml"))
    except (ValueError, TypeError) as exc:
        raise UserError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    keys = list(table[0])
    write_csv(out / "element_fit.csv", keys, [[r[k] for r in table] for k in keys])
    el.write(out / "element.toml")
    _plot(table, el, out / "element_fit.png")
    s_err = max(abs(r["S_error"]) for r in table)
    e_err = max(abs(r["E_error"]) for r in table if r["E_error"] == r["E_error"])
    print(f"element: {el.stiffness.size} sliders, k_inf {el.elastic_stiffness:.4g} N/m, stuck "
          f"{el.stuck_stiffness:.4g} N/m, c_s {el.damping:.3g} N s/m; worst |S error| {s_err:.2%}, |E error| "
          f"{e_err:.2%} over {len(table)} amplitudes -> {out / 'element.toml'}", file=sys.stdout)
    return 0


def _plot(table, el, path) -> None:
    import numpy as np

    from leafspring.io import save_figure

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    A = np.array([r["amplitude_m"] for r in table])
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    ax[0].semilogx(1e3 * A, [1e-6 * r["S_fe_N_per_m"] for r in table], "o", label="FE cyclic test")
    ax[0].semilogx(1e3 * A, [1e-6 * r["S_element_N_per_m"] for r in table], "-", label="element")
    ax[0].set_ylabel("S = F0/x0 [kN/mm]")
    ax[1].loglog(1e3 * A, [r["E_fe_J"] for r in table], "o", label="FE cyclic test")
    ax[1].loglog(1e3 * A, [r["E_element_J"] for r in table], "-", label="element")
    ax[1].set_ylabel("loop energy E [J]")
    ax[2].semilogx(1e3 * A, [100 * r["S_error"] for r in table], "o-", label="S")
    ax[2].semilogx(1e3 * A, [100 * r["E_error"] for r in table], "s-", label="E")
    for g in (2, -2):
        ax[2].axhline(g, color="C0", ls=":", lw=0.8)
    for g in (10, -10):
        ax[2].axhline(g, color="C1", ls=":", lw=0.8)
    ax[2].set_ylabel("element / FE - 1 [%]")
    for a in ax:
        a.set_xlabel("amplitude [mm]")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    fig.suptitle(f"Element fit: {el.stiffness.size} sliders, stuck stiffness {1e-6 * el.stuck_stiffness:.3f} kN/mm")
    save_figure(fig, path)
