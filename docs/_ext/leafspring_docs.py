"""Pages of the user guide that the code writes at build time, so that they cannot drift from it.

On ``builder-inited`` this extension writes, under ``docs/generated/`` (not in git):

* ``spring_keys.rst.inc`` -- every section and key a spring file may hold, taken from the loader's own schema
  (``leafspring.fem.spring._SCHEMA``, ``_OPTIONAL_SECTIONS``, ``leafspring.fem.spring_schema.LEAF_KEYS``)
  with the reference spring's value and the default of each optional key. A key's meaning comes from
  :data:`MEANINGS` below; a key of the schema without a meaning, or a meaning of a key the schema does not
  know, stops the build, so the table follows the loader and never lists a key it ignores.
* ``cli.rst.inc`` -- the ``--help`` text of ``leafspring`` and of every subcommand, from the argparse parsers
  that ``leafspring.cli.build_parser`` builds.
* ``results.md`` -- every table under ``benchmarks/results/`` included (MyST ``include``) in one page,
  grouped by what it measures, each with the figure of the same name where there is one.
"""
from __future__ import annotations

import io
import os
import re
from contextlib import redirect_stdout
from pathlib import Path

from sphinx.errors import ExtensionError

ROOT = Path(__file__).resolve().parents[2]

# Meaning (with unit) of each spring-file key, by (section, key). Checked against the loader's schema.
MEANINGS = {
    ("material", "youngs_modulus"): "Young's modulus of the leaves [Pa]",
    ("material", "poisson_ratio"): "Poisson's ratio [-] (-1 < nu < 0.5)",
    ("material", "density"): "density of the leaves [kg/m^3]",
    ("geometry", "width"): "width of every leaf without a profile ``width`` [m]",
    ("geometry", "clamp_length"): "length of the central zone the U-bolts hold rigid [m]; centred on the "
                                  "spring centre",
    ("geometry", "camber"): "free-state rise of leaf 1's mid-line at the centre above its tips [m]; each leaf "
                            "of the reference geometry is a circular arc concentric with the one below",
    ("contact", "friction"): "Coulomb friction coefficient between leaves [-]",
    ("test", "preload"): "preload of the rig tests [N] (actuator force on the clamp, down positive)",
    ("damping", "ratio"): "structural damping ratio over the band [-], 0 <= ratio < 0.2 (0: off)",
    ("damping", "frequency"): "lower end of the damping band [Hz]",
    ("damping", "upper_frequency"): "upper end of the damping band [Hz] (0: mass-proportional, ratio x "
                                    "frequency / f)",
    ("leaf", "kind"): '``"main"`` (leaf 1 only, its default), ``"graduated"`` (default of leaves 2..), '
                      '``"helper"`` (stacked like a graduated leaf), ``"rebound"`` (below leaf 1, listed after '
                      'the others)',
    ("leaf", "length"): "tip-to-tip arc length of a symmetric leaf [m]",
    ("leaf", "front_length"): "arc length from the spring centre to the front tip (x < 0) [m]; with "
                              "``rear_length`` instead of ``length``",
    ("leaf", "rear_length"): "arc length from the spring centre to the rear tip [m]",
    ("leaf", "center_thickness"): "thickness h0 inside the clamp [m]",
    ("leaf", "tip_thickness"): "thickness at the tip [m]; h = max(h0 sqrt(s_tip / l), h_tip) per half",
    ("leaf", "profile"): "``[leaf.profile]`` table instead of the parabolic law: arrays ``s`` (arc position "
                         "from the spring centre, front tip first, strictly increasing) [m], ``thickness`` [m], "
                         "optional ``width`` [m], interpolated piecewise linearly",
    ("leaf", "free_camber"): "rise of the leaf's free mid-line at the centre above the chord through its own "
                             "tips [m] (default: concentric with the leaf below; leaf 1: ``[geometry] camber``)",
    ("leaf", "eye_diameter"): "main leaf: an eye at each tip [m]; the support acts at the eye centre",
    ("leaf", "liner_length"): "length of the pad under each tip of the leaf [m] (not on leaf 1 or rebound "
                              "leaves; 0: no liner)",
    ("leaf", "liner_thickness"): "pad thickness [m] (default: the free-state gap of the concentric stack)",
    ("leaf", "liner_modulus"): "a polymer pad's Young's modulus [Pa] (default: steel, bonded into the leaf's "
                               "section)",
    ("leaf", "liner_friction"): "friction coefficient on the pad [-] (needs ``[contact] friction`` > 0)",
    ("supports", "front"): '``"roller"`` (default), ``"pin"`` or ``"shackle"`` at the front tip or eye',
    ("supports", "rear"): '``"roller"`` (default), ``"pin"`` or ``"shackle"`` at the rear tip or eye',
    ("supports", "shackle_length"): "pin-to-pin length of a shackle link [m] (required with a shackle)",
    ("supports", "shackle_angle"): "free angle of a shackle from the vertical [deg], the frame pin above and "
                                   "outboard of the eye",
    ("supports", "clamp_x"): '``"held"`` (default: the rig\'s clamp does not move horizontally) or ``"free"`` '
                             '(the pins and shackles locate the spring, as on a wagon)',
}

# benchmarks/results/*.md grouped by what they measure: (title, file-name prefixes). A table that matches no
# group lands under "Other tables", so a new one is never left out.
RESULT_GROUPS = (
    ("Accuracy against CalculiX and closed forms",
     ("accuracy_", "calibration_", "friction_staircase", "loop_ringing", "force_channels", "damping",
      "surface_smoothness")),
    ("Speed", ("kernel", "contact", "sweep", "ride.", "ride_line", "track", "gap_speed")),
    ("Ride coverage of the surfaces", ("ride_coverage",)),
    ("Sim-to-real gap diagnosis", ("gap_",)),
)


def _rst_table(header, rows, widths):
    out = [".. list-table::", "   :header-rows: 1", f"   :widths: {' '.join(map(str, widths))}", ""]
    for row in [header, *rows]:
        out.append(f"   * - {row[0]}")
        out += [f"     - {c}" for c in row[1:]]
    return out


def spring_keys_rst() -> str:
    """The spring-file key table (see the module docstring)."""
    from leafspring.fem import spring as sp
    from leafspring.fem import spring_schema as ss

    schema = [(s, k, "required") for s, keys in sp._SCHEMA.items() for k in sorted(keys)]
    schema += [(s, k, "optional") for s, keys in sp._OPTIONAL_SECTIONS.items() for k in sorted(keys)]
    schema += [("leaf", k, "per leaf") for k in sorted(ss.LEAF_KEYS)]
    known = {(s, k) for s, k, _ in schema}
    missing = sorted(known - set(MEANINGS))
    stale = sorted(set(MEANINGS) - known)
    if missing or stale:
        raise ExtensionError(f"docs/_ext/leafspring_docs.py MEANINGS is out of step with the spring-file schema: "
                             f"keys without a meaning {missing}, meanings of unknown keys {stale}; "
                             f"edit MEANINGS to match leafspring/fem/spring.py and spring_schema.py")
    import tomllib

    ref = tomllib.loads(sp.default_spring_path().read_text(encoding="utf-8"))
    defaults = {("damping", "ratio"): sp.DEFAULT_DAMPING_RATIO, ("damping", "frequency"): sp.DEFAULT_DAMPING_FREQUENCY,
                ("damping", "upper_frequency"): sp.DEFAULT_DAMPING_UPPER_FREQUENCY,
                ("supports", "front"): "roller", ("supports", "rear"): "roller", ("supports", "clamp_x"): "held",
                ("leaf", "kind"): "main / graduated"}
    rows = []
    for sect, key, status in schema:
        if sect == "leaf":
            vals = [t.get(key) for t in ref["leaf"]]
            val = ", ".join("--" if v is None else repr(v) for v in vals) if any(v is not None for v in vals) else ""
        else:
            v = ref.get(sect, {}).get(key)
            val = "" if v is None else repr(v)
        name = f"``[[leaf]] {key}``" if sect == "leaf" else f"``[{sect}] {key}``"
        d = defaults.get((sect, key))
        rows.append([name, status, f"``{val}``" if val else "", "" if d is None else f"``{d}``",
                     MEANINGS[(sect, key)]])
    kinds = ", ".join(f'``"{k}"``' for k in ss.KINDS)
    supports = ", ".join(f'``"{k}"``' for k in ss.SUPPORT_TYPES)
    lines = [
        ".. This file is written by docs/_ext/leafspring_docs.py at build time; do not edit.", "",
        f"Leaf kinds the loader accepts: {kinds}. Support types: {supports}; a shackle's angle is limited to "
        f"+/- {ss.SHACKLE_ANGLE_MAX:g} deg. The column *reference* is the value in the shipped "
        f"``leafspring/data/reference-spring.toml`` (per leaf for ``[[leaf]]``, -- where that leaf leaves the "
        f"key out).", "",
    ]
    lines += _rst_table(["key", "status", "reference", "default", "meaning"], rows, [22, 9, 18, 10, 41])
    return "\n".join(lines) + "\n"


def cli_rst() -> str:
    """The ``--help`` of ``leafspring`` and of each subcommand (see the module docstring)."""
    import argparse

    os.environ["COLUMNS"] = "100"  # argparse wraps its help to this width
    from leafspring.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))

    def block(text):
        return [".. code-block:: text", ""] + ["    " + ln if ln else "" for ln in text.rstrip().splitlines()] + [""]

    lines = [".. This file is written by docs/_ext/leafspring_docs.py at build time; do not edit.", "",
             "``leafspring``", "--------------", "", *block(parser.format_help())]
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name, p in sub.choices.items():
        title = f"``leafspring {name}``"
        lines += [f".. _cli-{name}:", "", title, "~" * len(title), ""]
        if helps.get(name):
            lines += [helps[name].replace("*", r"\*") + ".", ""]
        lines += block(p.format_help())
    return "\n".join(lines) + "\n"


def results_md() -> str:
    """One MyST page including every table of benchmarks/results (see the module docstring)."""
    res = ROOT / "benchmarks" / "results"
    files = sorted(res.glob("*.md"))
    groups = {title: [] for title, _ in RESULT_GROUPS}
    groups["Other tables"] = []
    for f in files:
        for title, prefixes in RESULT_GROUPS:
            if any(f.name.startswith(p) for p in prefixes):
                groups[title].append(f)
                break
        else:
            groups["Other tables"].append(f)
    out = ["<!-- written by docs/_ext/leafspring_docs.py at build time; do not edit -->", "",
           "# Accuracy and speed", "",
           "Every table on this page is a file under `benchmarks/results/`, included as the benchmark script "
           "wrote it; each names the command that reruns it. The scripts live in `benchmarks/` (they are "
           "benchmarks, not tests) and measure against closed forms, the independent CalculiX continuum "
           "(`benchmarks/calculix/`) and baselines timed in the same run.", ""]
    for title, fs in groups.items():
        if not fs:
            continue
        out += [f"## {title}", ""]
        for f in fs:
            out += [f"```{{include}} ../../benchmarks/results/{f.name}", ":heading-offset: 2", "```", ""]
            png = f.with_suffix(".png")
            if png.exists():
                out += [f"```{{image}} ../../benchmarks/results/{png.name}", f":alt: {png.stem}",
                        ":width: 80%", "```", ""]
        out.append("")
    pngs = sorted(p for p in res.glob("*.png") if not p.with_suffix(".md").exists())
    if pngs:
        out += ["## Figures", ""]
        for p in pngs:
            out += [f"`{p.name}`", "", f"```{{image}} ../../benchmarks/results/{p.name}", f":alt: {p.stem}",
                    ":width: 80%", "```", ""]
    return "\n".join(out)


def _write(path: Path, text: str) -> None:
    """Write only on change, so an unchanged page does not make Sphinx rebuild it."""
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def generate(app) -> None:
    gen = Path(app.srcdir) / "generated"
    with redirect_stdout(io.StringIO()):
        _write(gen / "spring_keys.rst.inc", spring_keys_rst())
        _write(gen / "cli.rst.inc", cli_rst())
        _write(gen / "results.md", results_md())


def setup(app):
    app.connect("builder-inited", generate)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
