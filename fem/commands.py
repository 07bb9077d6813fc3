"""CLI subcommands of the FE side: mesh, static, cyclic, impact (the sweep lives in sweep_commands)."""
from __future__ import annotations

from pathlib import Path


def _spring_arg(p):
    p.add_argument("--spring", metavar="FILE", default=None,
                   help="spring file (TOML); default: the shipped reference spring")
    p.add_argument("--element-size", type=float, metavar="M", default=None,
                   help="beam element length [m] (default 0.02)")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder (created if missing)")
    from leafspring.cli import add_allow_unknown_keys

    add_allow_unknown_keys(p)


def _check_common(args):
    """Input checks of every FE command: element size, spring file, output folder (no computation)."""
    from leafspring.cli import check_number, check_out_dir

    check_number("--element-size", args.element_size, unit="m", example=0.02)
    args.spring_spec = _load(args)
    if args.spring_spec.needs_full_model:  # its geometry (free shapes, liners, supports) is checked by meshing it
        from leafspring.cli import UserError

        from .assembly.fullmesh import build_full_mesh
        from .spring import SpringFileError

        try:
            build_full_mesh(args.spring_spec, args.element_size)
        except SpringFileError:
            raise
        except ValueError as exc:
            raise UserError(f"--element-size / spring file {args.spring_spec.source}: {exc}") from None
    check_out_dir(args.out)


def _check_cyclic(args):
    from leafspring.cli import check_number

    check_number("--amplitude", args.amplitude, unit="m", example=0.01)
    check_number("--frequency", args.frequency, unit="Hz", example=5)
    check_number("--cycles", args.cycles, minimum=1, integer=True, example=6)
    check_number("--preload", args.preload, unit="N", example=29420)
    _check_common(args)


def _check_impact(args):
    from leafspring.cli import check_number

    from leafspring.cli import UserError

    for P in args.preload or ():
        check_number("--preload", P, unit="N", example=29420)
    if args.write_spring is not None and args.identify is None:
        raise UserError("--write-spring needs --identify RECORD.csv (the record to identify the damping from)")
    if args.identify is not None and not Path(args.identify).is_file():
        raise UserError(f"--identify: {args.identify} is not a file; give a measured impact record (CSV: "
                        "time_s,acceleration_m_per_s2)")
    _check_common(args)


def register(sub) -> None:
    """Add this module's subcommands to the ``leafspring`` parser."""
    p = sub.add_parser("mesh", help="write the spring's beam mesh (VTU or XDMF) for ParaView")
    _spring_arg(p)
    p.add_argument("--format", choices=["vtu", "xdmf"], default="vtu",
                   help="mesh file format: vtu (VTK unstructured grid) or xdmf; default vtu")
    p.set_defaults(func=_mesh, check=_check_common)

    p = sub.add_parser("static", help="quasi-static load/unload/reload test (static.csv, summary.json, static.png)")
    _spring_arg(p)
    p.set_defaults(func=_static, check=_check_common)

    p = sub.add_parser("cyclic", help="preloaded harmonic test until the loop is steady (cyclic.csv, loop.png)")
    _spring_arg(p)
    p.add_argument("--amplitude", type=float, required=True, help="displacement amplitude A [m]")
    p.add_argument("--frequency", type=float, required=True, help="frequency f [Hz]")
    p.add_argument("--preload", type=float, default=None, help="preload [N] (default: the spring file's)")
    p.add_argument("--cycles", type=int, default=6, help="most cycles to run (stops earlier once steady)")
    p.add_argument("--export-vtk", action="store_true", help="write the deformed mesh over time (XDMF)")
    p.add_argument("--force-channel", choices=["actuator", "supports", "compensated"], default="actuator",
                   help="the force the loop is evaluated on: actuator (default; the clamp force), supports (the "
                        "force into the frame through the tips) or compensated (actuator less the clamp-side "
                        "mass times the clamp acceleration); summary.json gives S, D of all three")
    p.set_defaults(func=_cyclic, check=_check_cyclic)

    p = sub.add_parser("impact", help="hammer blow on the preloaded clamp: acceleration decay, f_n and damping")
    _spring_arg(p)
    p.add_argument("--preload", type=float, nargs="+", default=None,
                   help="one or more preloads [N] (the paper: 2, 3, 4, 5 t = 19613 29420 39227 49033)")
    p.add_argument("--export-vtk", action="store_true", help="write the deformed mesh over time (XDMF)")
    p.add_argument("--identify", metavar="RECORD.csv", default=None,
                   help="no FE run: identify f_n and the damping ratio of a measured impact record (campaign "
                        "format: time_s,acceleration_m_per_s2[,hammer_force_N]) -> identify.json")
    p.add_argument("--write-spring", metavar="OUT.toml", default=None,
                   help="with --identify: write the spring (--spring) with [damping] ratio/frequency identified")
    p.set_defaults(func=_impact, check=_check_impact)


def _load(args):
    spec = getattr(args, "spring_spec", None)  # read once by the checks
    if spec is not None:
        return spec
    from .spring import load_spring

    return load_spring(args.spring, allow_unknown_keys=args.allow_unknown_keys)


def _settings(args):
    from .assembly.assemble import SolverSettings

    return SolverSettings() if args.element_size is None else SolverSettings(element_size=args.element_size)


def _mesh(args):
    from .assembly.assemble import SolverSettings, assemble
    from .assembly.mesh import write_mesh

    spec = _load(args)
    m = assemble(spec, SolverSettings() if args.element_size is None else
                 SolverSettings(element_size=args.element_size), contact=False).mesh
    out = Path(args.out)
    path = write_mesh(m, out / f"mesh.{args.format}")
    what = "whole spring" if m.full is not None else "half model, written mirrored"
    print(f"{path}: {m.n_elem} elements, {m.n_nodes} nodes ({what})")
    return 0


def _static(args):
    from leafspring.cli import RunError
    from leafspring.io import write_csv, write_json

    from .solver.explicit import SimulationError
    from leafspring.progress import LazyProgress

    from .rig.plots import plot_assembly, plot_static
    from .rig import static_test

    spec = _load(args)
    out = Path(args.out)
    bar = LazyProgress(3, "static")
    try:
        r = static_test(spec, _settings(args), progress=bar)
    except SimulationError as exc:
        raise RunError(f"{exc}; nothing was written") from None
    finally:
        bar.close()
    write_csv(out / "static.csv", ["displacement_m", "force_N", "branch"], [r.displacement, r.force, r.branch])
    write_json(out / "summary.json", {"spring": str(spec.source), "spring_hash": spec.content_hash(),
                                      "settings": r.settings.as_dict(), **r.summary})
    plot_static(r, out / "static.png")
    plot_assembly(r.assembly, out / "assembly.png")
    s = r.summary
    print(f"secant stiffness {s['secant_stiffness_N_per_m'] / 1e6:.4f} kN/mm, deflection at preload "
          f"{s['deflection_at_preload_m'] * 1e3:.2f} mm, hysteresis width {s['hysteresis_width_N']:.0f} N, "
          f"energy balance error {s['energy_balance_error']:.2e} -> {out}")
    return 0


class _Frames:
    """Collect deformed meshes for an XDMF time series (written once at the end, atomically)."""

    def __init__(self):
        self.times, self.qs = [], []

    def __call__(self, t, q):
        self.times.append(float(t))
        self.qs.append(q.copy())

    def write(self, mesh, path):
        import meshio
        import numpy as np

        from .assembly.mesh import full_geometry, write_xdmf_atomic

        pts, cells, thick, leaf = full_geometry(mesh)
        pts3 = np.column_stack([pts, np.zeros(len(pts))])

        def write(tmp):
            with meshio.xdmf.TimeSeriesWriter(str(tmp)) as w:
                w.write_points_cells(pts3, [("line", cells)])
                for t, q in zip(self.times, self.qs):
                    u = q.reshape(-1, 3)[:, :2]
                    disp = u if mesh.full is not None else np.vstack([u, u * np.array([-1.0, 1.0])])
                    w.write_data(t, point_data={"displacement": np.column_stack([disp, np.zeros(len(disp))])},
                                 cell_data={"thickness": [thick], "leaf": [leaf.astype(float)]})

        write_xdmf_atomic(path, write)


def _cyclic(args):
    from leafspring.io import write_csv, write_json
    from leafspring.progress import LazyProgress

    from .assembly.assemble import assemble
    from .rig.plots import plot_assembly, plot_loop
    from .rig import CyclicRunError, cyclic_test

    from leafspring.cli import RunError, UserError

    from .solver.explicit import SimulationError

    spec = _load(args)
    out = Path(args.out)
    channel = getattr(args, "force_channel", "actuator")
    bar = LazyProgress(args.cycles, "cyclic (cycles)")
    frames = _Frames() if args.export_vtk else None
    try:
        r = cyclic_test(spec, args.amplitude, args.frequency, preload=args.preload, max_cycles=args.cycles,
                        settings=_settings(args), progress=bar, frames=frames, force_channel=channel)
    except ValueError as exc:  # found once the preload is known: an amplitude the clamp would lift off at
        msg = str(exc)
        raise UserError(f"--{msg}" if msg.startswith("amplitude ") else msg) from None
    except CyclicRunError as exc:  # keep the cycles that finished
        r, failure = exc.partial, exc
        if frames is not None:  # and only their frames
            keep = [i for i, t in enumerate(frames.times) if t <= r.time[-1] + 1e-12]
            frames.times, frames.qs = [frames.times[i] for i in keep], [frames.qs[i] for i in keep]
    except SimulationError as exc:
        raise RunError(f"{exc}; nothing was written") from None
    else:
        failure = None
    finally:
        bar.close()
    if channel == "actuator":  # the columns as they always were
        write_csv(out / "cyclic.csv", ["time_s", "displacement_m", "force_N"], [r.time, r.displacement, r.force])
    else:  # force_N is the channel asked for; the raw channels beside it
        cf = r.channel_forces
        write_csv(out / "cyclic.csv", ["time_s", "displacement_m", "force_N", "actuator_force_N", "support_force_N",
                                       "clamp_acceleration_m_per_s2"],
                  [r.time, r.displacement, r.force, cf["actuator"], cf["supports"], r.clamp_acceleration])
    write_json(out / "summary.json", {"spring": str(spec.source), "spring_hash": spec.content_hash(),
                                      **r.summary, "per_cycle": r.cycles})
    plot_loop(r, out / "loop.png")
    if r.assembly is not None:
        plot_assembly(r.assembly, out / "assembly.png")
    if frames is not None:
        frames.write(assemble(spec, _settings(args)).mesh, out / "cyclic.xdmf")
    if failure is not None:
        raise RunError(f"{failure}; the {r.summary['cycles']} finished cycle(s) are kept in {out} (cyclic.csv, "
                       f"summary.json, loop.png; not steady)")
    s = r.summary
    print(f"S = {s['stiffness_N_per_m'] / 1e6:.4f} kN/mm, D = {s['damping_D']:.4f}, E = {s['loop_energy_J']:.2f} J"
          f"{'' if channel == 'actuator' else f' ({channel} force)'}, "
          f"cycles {s['cycles']} (steady: {s['steady']}), energy balance error {s['energy_balance_error']:.2e} -> {out}")
    return 0


def _impact(args):
    from leafspring.io import write_csv, write_json
    from leafspring.progress import LazyProgress

    from .assembly.assemble import assemble
    from .rig.plots import plot_assembly, plot_impact
    from .rig import impact_test

    from leafspring.cli import RunError

    from .solver.explicit import SimulationError

    spec = _load(args)
    out = Path(args.out)
    if args.identify is not None:
        return _impact_identify(args, spec, out)
    if args.write_spring is not None:
        from leafspring.cli import UserError

        raise UserError("--write-spring needs --identify RECORD.csv (the record to identify the damping from)")
    preloads = args.preload or [spec.preload]
    bar = LazyProgress(len(preloads), "impact")
    results, failure = [], None
    try:
        for P in preloads:
            frames = _Frames() if args.export_vtk else None
            try:
                r = impact_test(spec, P, settings=_settings(args), frames=frames)
            except SimulationError as exc:  # keep the preloads that finished
                failure = (P, exc)
                break
            tag = f"{P:.0f}N"
            write_csv(out / f"impact_{tag}.csv", ["time_s", "acceleration_m_per_s2", "hammer_force_N"],
                      [r.time, r.acceleration, r.hammer_force])
            if frames is not None:
                frames.write(assemble(spec, _settings(args)).mesh, out / f"impact_{tag}.xdmf")
            results.append(r)
            bar.update(1)
    finally:
        bar.close()
    if results:
        write_json(out / "summary.json", {"spring": str(spec.source), "spring_hash": spec.content_hash(),
                                          "tests": [r.summary for r in results]})
        plot_impact(results, out / "impact.png")
        plot_assembly(results[0].assembly, out / "assembly.png")
    if failure is not None:
        P, exc = failure
        done = ", ".join(f"{r.summary['preload_N']:.0f}" for r in results)
        kept = (f"the finished preload(s) {done} N are kept in {out} (impact_*.csv, summary.json, impact.png)"
                if results else "nothing was written")
        raise RunError(f"preload {P:g} N: {exc}; {kept}")
    for r in results:
        s = r.summary
        print(f"preload {s['preload_N']:.0f} N: f_n = {s['natural_frequency_Hz']:.1f} Hz, "
              f"damping ratio {s['damping_ratio']:.4f}")
    return 0


def _impact_identify(args, spec, out):
    """``impact --identify``: f_n and damping ratio of a record; optionally the spring with that damping.

    The ratio written is the record's total. The FE adds its own inter-leaf friction share on top under the
    hammer (0.0000-0.0007 for the reference spring at 2-5 t, ``benchmarks/results/damping.md``), so an FE
    impact test of the written spring identifies that much more than the record.
    """
    from leafspring.cli import UserError
    from leafspring.gap.campaign import identify_record
    from leafspring.io import atomic_write, write_json

    from .spring import DAMPING_FREQUENCY_MAX, DAMPING_RATIO_MAX, loads_spring

    r = identify_record(args.identify)
    fn, xi = r["natural_frequency_Hz"], r["damping_ratio"]
    if args.write_spring is not None:
        if not (0.0 <= xi < DAMPING_RATIO_MAX and 0.0 < fn < DAMPING_FREQUENCY_MAX):
            raise UserError(f"{args.identify}: identified damping ratio {xi:.4g} at {fn:.4g} Hz is outside the "
                            f"spring file's range (0 <= ratio < {DAMPING_RATIO_MAX}, 0 < frequency < "
                            f"{DAMPING_FREQUENCY_MAX} Hz); {args.write_spring} not written")
        damped = spec.with_damping(xi, fn)
        text = damped.to_toml()
        loads_spring(text, source=str(args.write_spring))  # what is written must load
        with atomic_write(args.write_spring) as fh:
            fh.write(f"# {spec.source} with [damping] identified from the impact record {args.identify}\n")
            fh.write(text)
        r["spring_written"] = str(args.write_spring)
    write_json(out / "identify.json", {"spring": str(spec.source), **r})
    print(f"{args.identify}: f_n = {fn:.2f} Hz, damping ratio {xi:.5f}"
          + (f" -> {args.write_spring}" if args.write_spring else "") + f" ({out / 'identify.json'})")
    return 0
