"""The hysteretic spring element (:mod:`leafspring.vehicle.element`) as an FMI 2.0 co-simulation FMU, and the
``leafspring export-fmu`` command.

:func:`export_fmu` writes the slave :mod:`leafspring.vehicle.element._fmu_slave` with the element's values into an FMU
through ``pythonfmu`` (its FMI wrapper library runs the slave in the host's embedded Python), then completes
modelDescription.xml where ``pythonfmu`` leaves it short: the unit definitions (every Real carries its unit),
the force's and slider work's dependencies on the inputs (direct feedthrough) and the initial unknowns. The
FMU's variables:

- inputs ``deflection`` [m] and ``deflection_rate`` [m/s] of one spring about its preload (the rate drives the
  structural damping c_s only; a host knows its bodies' velocities, and a rate differentiated from the sampled
  deflection would lag by half a communication step and break the agreement with the ride kernel, whose
  q' is the state's derivative);
- outputs ``force`` [N] about the preload and ``slider_work`` [J] dissipated in the sliders;
- parameters: the element file's values (``elastic_stiffness``, ``damping``, ``slip_load_gain``, ``preload``,
  ``slider_stiffness[j]``, ``slip_displacement[j]``), ``load_direction`` (+1: compression positive as in the
  element file; -1: extension positive as in ``leafspring ride``), ``start_preloaded`` and ``max_substep``.

The co-simulation semantics (sliders committed at each communication point, the inputs' change taken along the
straight path in sub-steps) are in :mod:`leafspring.vehicle.element._fmu_slave`.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

__all__ = ["export_fmu", "MODEL_IDENTIFIER", "SUBSTEP_FRACTION", "register"]

MODEL_IDENTIFIER = "LeafspringElement"
SUBSTEP_FRACTION = 0.1   # default max_substep: this fraction of the smallest slip displacement

# SI base-unit exponents of the units the slave's Reals carry (FMI 2.0 UnitDefinitions)
UNITS = {"m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2},
         "J": {"kg": 1, "m": 2, "s": -2}, "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "1": {}}


def _slave_source(element, max_substep: float) -> str:
    """The slave module's text with ``element``'s values (floats written with repr: exact round trip)."""
    from . import _fmu_slave

    values = _element_values(element, max_substep)
    text = Path(_fmu_slave.__file__).read_text()
    marker = re.compile(r"^ELEMENT = None\b", re.M)
    if len(marker.findall(text)) != 1:
        raise RuntimeError(f"{_fmu_slave.__file__}: expected one line 'ELEMENT = None'")
    return marker.sub(lambda m: f"ELEMENT = {values!r}", text)


def _element_values(element, max_substep: float) -> dict:
    return {"elastic_stiffness": float(element.elastic_stiffness), "damping": float(element.damping),
            "slip_load_gain": float(element.load_gain), "preload": float(element.preload),
            "slider_stiffness": [float(v) for v in element.stiffness],
            "slip_displacement": [float(v) for v in element.slip], "max_substep": float(max_substep)}


def _complete_model_description(xml: bytes, values: dict) -> bytes:
    """modelDescription.xml with UnitDefinitions, output dependencies and InitialUnknowns added, and the
    parameters' start values written with repr (pythonfmu writes 16 digits; 17 round-trip a double exactly)."""
    root = ET.fromstring(xml)
    for v in root.iter("ScalarVariable"):
        name, real = v.get("name"), v.find("Real")
        base, _, j = name.partition("[")
        if real is None or v.get("causality") != "parameter" or base not in values:
            continue
        real.set("start", repr(values[base][int(j[:-1]) - 1] if j else values[base]))
    used = sorted({r.get("unit") for r in root.iter("Real") if r.get("unit")})
    unknown = [u for u in used if u not in UNITS]
    if unknown:
        raise RuntimeError(f"units {unknown} have no definition in leafspring.vehicle.element.fmu.UNITS")
    defs = ET.Element("UnitDefinitions")
    for u in used:
        ET.SubElement(ET.SubElement(defs, "Unit", name=u), "BaseUnit", {k: str(v) for k, v in UNITS[u].items()})
    cs = root.find("CoSimulation")
    root.insert(list(root).index(cs) + 1, defs)
    variables = list(root.find("ModelVariables"))
    index = {v.get("name"): str(i + 1) for i, v in enumerate(variables)}
    inputs = " ".join(index[n] for n in ("deflection", "deflection_rate"))
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outs = ET.SubElement(structure, "Outputs")
    init = ET.SubElement(structure, "InitialUnknowns")
    for name in ("force", "slider_work"):
        deps = inputs if name == "force" else index["deflection"]
        kinds = " ".join("dependent" for _ in deps.split())
        ET.SubElement(outs, "Unknown", index=index[name], dependencies=deps, dependenciesKind=kinds)
        ET.SubElement(init, "Unknown", index=index[name], dependencies=deps)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_fmu(element, out, *, element_file=None, max_substep: float | None = None) -> Path:
    """Write ``element`` (a :class:`~leafspring.vehicle.element.SpringElement`) as an FMI 2.0 co-simulation
    FMU to ``out`` (atomically: a finished file or none). ``element_file``: copied into the FMU's resources
    (what it was built from; the slave does not read it). ``max_substep`` [m]: the default largest
    deflection increment of a sub-step (default :data:`SUBSTEP_FRACTION` of the smallest slip displacement).
    Needs ``pythonfmu``; returns the path written."""
    from pythonfmu.builder import FmuBuilder

    out = Path(out)
    if max_substep is None:
        max_substep = SUBSTEP_FRACTION * float(min(element.slip)) if len(element.slip) else 1e-4
    src = _slave_source(element, max_substep)
    # a module name of its own per content: the host's Python imports the slave by name once per process, so two
    # FMUs of different springs in one host must not share it
    module = f"leafspring_element_{hashlib.sha256(src.encode()).hexdigest()[:16]}"
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="leafspring_fmu_") as tmp:
        tmp = Path(tmp)
        (tmp / "src").mkdir()
        script = tmp / "src" / f"{module}.py"
        script.write_text(src)
        files = []
        if element_file is not None:
            shutil.copy2(element_file, tmp / "element.toml")
            files.append(tmp / "element.toml")
        try:
            built = FmuBuilder.build_FMU(script, dest=tmp / f"{MODEL_IDENTIFIER}.fmu", project_files=files)
        finally:
            sys.modules.pop(module, None)
            if str(script.parent) in sys.path:
                sys.path.remove(str(script.parent))
        fd, part = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".part")
        os.close(fd)
        try:
            with zipfile.ZipFile(built) as zin, zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zout:
                for info in zin.infolist():
                    data = zin.read(info)
                    if info.filename == "modelDescription.xml":
                        data = _complete_model_description(data, _element_values(element, max_substep))
                    zout.writestr(info.filename, data)
            os.replace(part, out)
        except BaseException:
            Path(part).unlink(missing_ok=True)
            raise
    return out


# -------------------------------------------------------------------------------------------------------------
# CLI: leafspring export-fmu
# -------------------------------------------------------------------------------------------------------------
EPILOG = """the FMU (FMI 2.0 co-simulation, model identifier LeafspringElement):
  inputs      deflection [m], deflection_rate [m/s] of one spring about its preload
  outputs     force [N] about the preload, slider_work [J]
  parameters  the element file's values, load_direction (+1 compression positive as in element.toml,
              -1 extension positive as in `leafspring ride`), start_preloaded, max_substep [m]
It runs in the host's embedded Python (pythonfmu's wrapper; pythonfmu's Python files travel inside the FMU,
the slave needs nothing else but the standard library: no numba, numpy or leafspring)."""


def register(sub) -> None:
    """Add ``export-fmu`` to the ``leafspring`` parser."""
    import argparse

    p = sub.add_parser(
        "export-fmu", help="export the hysteretic spring element as an FMI 2.0 co-simulation FMU",
        description="Write the element of `leafspring element` (element.toml) as an FMI 2.0 co-simulation FMU "
                    "for vehicle-dynamics tools: input the spring's deflection and its rate about the preload, "
                    "output its force; the element's values are FMU parameters with units, the sliders' state "
                    "is kept across steps and doStep takes any step (sub-steps inside).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--element", required=True, metavar="FILE",
                   help="element.toml of `leafspring element` (e.g. leafspring/data/reference-element.toml)")
    p.add_argument("--out", required=True, metavar="FILE", help="the FMU to write (name ending in .fmu)")
    p.add_argument("--max-substep", type=float, default=None, metavar="M",
                   help="default largest deflection increment of one sub-step [m] (an FMU parameter; default "
                        f"{SUBSTEP_FRACTION:g} x the smallest slip displacement)")
    p.set_defaults(func=run, check=check)


def check(args) -> None:
    """Input checks (no computation, no output)."""
    from leafspring.cli import UserError, check_number, check_out_file

    from . import ElementFileError, read_element

    check_number("--max-substep", args.max_substep, unit="m", example=1e-5)
    if not str(args.out).endswith(".fmu"):
        raise UserError(f"--out {args.out}: an FMU's name ends in .fmu (e.g. --out spring.fmu)")
    try:
        args.element_loaded = read_element(args.element)
    except ElementFileError as exc:
        raise UserError(f"--element {exc}") from None
    check_out_file(args.out, "--out")
    try:
        import pythonfmu  # noqa: F401
    except ImportError:
        raise UserError("export-fmu needs pythonfmu: pip install pythonfmu (or pip install leafspring[dev])") \
            from None


def run(args) -> int:
    if getattr(args, "element_loaded", None) is None:
        check(args)
    el = args.element_loaded
    path = export_fmu(el, args.out, element_file=args.element, max_substep=args.max_substep)
    print(f"export-fmu: {el.stiffness.size} sliders, stuck stiffness {el.stuck_stiffness:.4g} N/m, c_s "
          f"{el.damping:.3g} N s/m -> {path} (FMI 2.0 co-simulation, {MODEL_IDENTIFIER})", file=sys.stdout)
    return 0
