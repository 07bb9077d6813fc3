"""Pages of the user guide that the code writes at build time, so that they cannot drift from it.

On ``builder-inited`` this extension writes, under ``docs/generated/`` (not in git):

* ``spring_keys.rst.inc`` -- every section and key a spring file may hold, taken from the loader's own schema
  (``leafspring.fem.spring._SCHEMA``, ``_OPTIONAL_SECTIONS``, ``leafspring.fem.spring.schema.LEAF_KEYS``)
  with the reference spring's value and the default of each optional key. A key's meaning comes from
  :data:`MEANINGS` below; a key of the schema without a meaning, or a meaning of a key the schema does not
  know, stops the build, so the table follows the loader and never lists a key it ignores.
* ``cli.rst.inc`` -- the ``--help`` text of ``leafspring`` and of every subcommand, from the argparse parsers
  that ``leafspring.cli.build_parser`` builds.
* ``results.md`` -- every table under ``benchmarks/results/`` included (MyST ``include``) in one page,
  grouped by what it measures, each with the figure of the same name where there is one.
* ``commands.md.inc`` -- the table of commands (synopsis, what it does, main outputs): the synopsis and the
  description from the parsers (each subcommand's one-line help; a mode's row: its option's help), the
  outputs from ``leafspring.cli.COMMAND_DOCS``. A subcommand without a help or without an entry there, an
  entry for no subcommand, or an option there its parser lacks stops the build.
* ``benchmarks.md.inc`` -- the list of benchmark scripts: each ``benchmarks/*.py``'s docstring's first line
  and the files its module-level ``RESULTS`` names under ``benchmarks/results/`` (read with :mod:`ast`, the
  scripts are not imported). A script without either, a name that matches no file, or a file under
  ``benchmarks/results/`` that no script claims stops the build.

It also adds the role ``result``, which quotes one cell of a committed table, so that prose states a
measured number without retyping it: ``{result}`FILE|ROW|COLUMN``` (MyST) or ``:result:`FILE|ROW|COLUMN```
(reST), with ``FILE#SECTION`` to pick the table under the heading that contains SECTION. ROW is the text of
the row's first cell (``A & B``: its first two cells; with ``*``, a pattern: several rows give the range
``LO … HI`` of their numbers), COLUMN the header's text. ``FILE~REGEX`` quotes what the
regular expression (its first group, if it has one) matches in the file's text (whitespace runs as one space),
for a figure the script writes in a sentence. A cell or match that is not there, or more than one, stops the
build. The role ``code-value`` quotes a constant of the code the same way: ``:code-value:`leafspring.MODULE.NAME```
(``|%``: as a percentage).
"""
from __future__ import annotations

import ast
import copy
import fnmatch
import io
import os
import re
from contextlib import redirect_stdout
from pathlib import Path

from docutils import nodes, utils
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
                      'the others; each one below the previous)',
    ("leaf", "length"): "tip-to-tip arc length of a symmetric leaf [m]",
    ("leaf", "front_length"): "arc length from the spring centre to the front tip (x < 0) [m]; with "
                              "``rear_length`` instead of ``length``; the clamp (``[geometry] clamp_length``) "
                              "stays centred on the spring centre",
    ("leaf", "rear_length"): "arc length from the spring centre to the rear tip [m]",
    ("leaf", "center_thickness"): "thickness h0 inside the clamp [m]",
    ("leaf", "tip_thickness"): "thickness at the tip [m]; h = max(h0 sqrt(s_tip / l), h_tip) per half, with that "
                               "half's l = half length - clamp_length / 2",
    ("leaf", "profile"): "``[leaf.profile]`` table instead of the parabolic law: arrays ``s`` (arc position "
                         "from the spring centre, front tip first, strictly increasing; its ends are the leaf's "
                         "tips and it must reach past both clamp edges) [m], ``thickness`` > 0 [m], optional "
                         "``width`` > 0 [m] (default ``[geometry] width``), interpolated piecewise linearly",
    ("leaf", "free_camber"): "rise of the leaf's free mid-line at the centre above the chord through its own "
                             "tips, at right angles to that chord [m]. The free shape is the circular arc with "
                             "that rise and the leaf's two half lengths a, b: f = (2/kappa) sin(a kappa/2) "
                             "sin(b kappa/2) (``fem/spring/shapes.py``). Default: concentric with the leaf it lies on, "
                             "radius larger by (h0_k + h0_k+1)/2 (the reference geometry); leaf 1: "
                             "``[geometry] camber``",
    ("leaf", "eye_diameter"): "main leaf: an eye at each tip [m]; the support acts at the eye centre, "
                              "(eye_diameter + h_tip)/2 above the tip's mid-line along its upward normal, joined "
                              "to the tip by a rigid-like offset element",
    ("leaf", "liner_length"): "length of the pad under each tip of the leaf [m] (not on leaf 1 or rebound "
                              "leaves; 0: no liner)",
    ("leaf", "liner_thickness"): "pad thickness [m] (default: the free-state gap of the concentric stack)",
    ("leaf", "liner_modulus"): "a polymer pad's Young's modulus [Pa]: a polymer layer whose normal and shear "
                               "stiffness (E A / t, G A / t, nu = {POLYMER_POISSON:g}, A the pad area of each "
                               "contact point) "
                               "replace the steel penalty (default: steel, bonded into the leaf's section as in "
                               "the reference spring)",
    ("leaf", "liner_friction"): "friction coefficient on the pad [-]: a factor liner_friction / ``[contact] "
                                "friction`` on the contact's friction law at the pad's points (needs ``[contact] "
                                "friction`` > 0)",
    ("supports", "front"): 'at the front tip or eye: ``"roller"`` (vertical support, horizontally free, rotation '
                           'free: the default), ``"pin"`` (x and y fixed, rotation free) or ``"shackle"`` (a '
                           'pin-ended link from a frame pin to the eye or tip)',
    ("supports", "rear"): 'at the rear tip or eye: ``"roller"`` (default), ``"pin"`` or ``"shackle"``, as '
                          '``front``',
    ("supports", "shackle_length"): "pin-to-pin length of a shackle link [m] (required with a shackle)",
    ("supports", "shackle_angle"): "free angle of a shackle from the vertical [deg], the frame pin above and "
                                   "outboard of the eye (the link carries the upward support force in tension)",
    ("supports", "clamp_x"): '``"held"`` (default: the rig\'s clamp does not move horizontally) or ``"free"`` '
                             '(the pins and shackles locate the spring, as on a wagon: modelled as the frame, '
                             'i.e. pins and shackle frame pins, translating horizontally as one body, a pin-ended '
                             'link {FRAME_STIFFNESS:g}x as stiff as leaf 1\'s tip between them; needs a pin or a '
                             'shackle)',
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
    from leafspring.fem.spring import schema as ss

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
    from leafspring.fem.assembly import fullmesh

    # numbers the meanings quote from the code ({NAME} in MEANINGS)
    consts = {"FRAME_STIFFNESS": fullmesh.FRAME_STIFFNESS, "POLYMER_POISSON": fullmesh.POLYMER_POISSON}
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
                     MEANINGS[(sect, key)].format(**consts)])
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


def _md_cell(text) -> str:
    """``text`` as one cell of a markdown table (pipes escaped, one line)."""
    return " ".join(str(text).split()).replace("|", r"\|")


def _subcommands():
    """(top-level parser, {name: subparser}, {name: its one-line help}) of ``leafspring``."""
    import argparse

    from leafspring.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, dict(sub.choices), {a.dest: a.help for a in sub._choices_actions}


def _synopsis(p, name, shown, mode=None) -> str:
    """``leafspring NAME`` with its required arguments, the option ``mode`` (a row for that mode of the command)
    and the options ``shown`` (optional, in brackets)."""
    fmt = p._get_formatter()
    by_opt = {o: a for a in p._actions for o in a.option_strings}
    missing = [o for o in (*shown, *([mode] if mode else [])) if o not in by_opt]
    if missing:
        raise ExtensionError(f"leafspring.cli.COMMAND_DOCS[{name!r}] names options {missing} that "
                             f"'leafspring {name}' does not have")

    def arg(a):
        opt = max(a.option_strings, key=len) if a.option_strings else ""
        if a.nargs == 0:
            return opt
        default = a.dest.upper() if a.option_strings else a.dest
        if a.choices is not None and a.metavar is None:  # the table names the option; --help lists the choices
            a = copy.copy(a)
            a.metavar = default.rsplit("_", 1)[-1]
        meta = fmt._format_args(a, default)
        return f"{opt} {meta}".strip()

    required = [arg(a) for a in p._actions if a.required or not a.option_strings]
    optional = [f"[{arg(by_opt[o])}]" for o in shown if not by_opt[o].required]
    return " ".join([f"leafspring {name}", *([arg(by_opt[mode])] if mode else []), *optional, *required])


def commands_md() -> str:
    """The command table of the reference page (see the module docstring)."""
    from leafspring.cli import COMMAND_DOCS

    os.environ["COLUMNS"] = "100"
    _, subs, helps = _subcommands()
    no_help = sorted(n for n in subs if not helps.get(n))
    undocumented = sorted(set(subs) - set(COMMAND_DOCS))
    stale = sorted(set(COMMAND_DOCS) - set(subs))
    if no_help or undocumented or stale:
        raise ExtensionError(f"the command table is out of step with the parsers: subcommands without a one-line "
                             f"help {no_help}, without an entry in leafspring.cli.COMMAND_DOCS {undocumented}; "
                             f"entries for no subcommand {stale}")
    rows = []
    for name, p in subs.items():
        doc = COMMAND_DOCS[name]
        rows.append((_synopsis(p, name, doc.get("options", ())), helps[name], doc["outputs"]))
        by_opt = {o: a for a in p._actions for o in a.option_strings}
        for opt, (shown, outputs) in doc.get("modes", {}).items():
            if opt not in by_opt or not by_opt[opt].help:
                raise ExtensionError(f"leafspring.cli.COMMAND_DOCS[{name!r}] names the mode {opt!r}, which "
                                     f"'leafspring {name}' does not have (or has without a help)")
            synopsis = _synopsis(p, name, shown, mode=opt)
            rows.append((synopsis, p._get_formatter()._expand_help(by_opt[opt]), outputs))
    out = ["<!-- written by docs/_ext/leafspring_docs.py from the argparse parsers and leafspring.cli.COMMAND_DOCS "
           "at build time; do not edit -->", "",
           "| command | what it does | main outputs |", "|---|---|---|"]
    out += [f"| `{_md_cell(s)}` | {_md_cell(h)} | {_md_cell(o)} |" for s, h, o in rows]
    return "\n".join(out) + "\n"


BENCHMARKS = ROOT / "benchmarks"


def _module_facts(path: Path):
    """(first line of the module docstring, its ``RESULTS`` tuple) of a benchmark script, without importing it."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    doc = ast.get_docstring(tree)
    results = None
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "RESULTS" for t in node.targets):
            results = ast.literal_eval(node.value)
    first = doc.strip().splitlines()[0].strip() if doc and doc.strip() else None
    return first, results


def benchmark_rows():
    """[(script, what, [result names])] of every ``benchmarks/*.py`` (not ``_*``) and of every sub-folder with
    a README (its first heading; its own ``results/`` folder); checked both ways against benchmarks/results."""
    res = BENCHMARKS / "results"
    entries = sorted(p.name + ("/" if p.is_dir() else "") for p in res.iterdir() if not p.name.startswith("."))
    rows, problems, claimed = [], [], set()
    for path in sorted(BENCHMARKS.glob("*.py")):
        if path.name.startswith("_"):
            continue
        what, results = _module_facts(path)
        if not what:
            problems.append(f"{path.name}: no module docstring")
        if not results or not isinstance(results, tuple) or not all(isinstance(r, str) for r in results):
            problems.append(f"{path.name}: no RESULTS tuple of file names")
            results = ()
        for pat in results:
            hits = [e for e in entries if fnmatch.fnmatchcase(e, pat)]
            if not hits:
                problems.append(f"{path.name}: RESULTS names {pat!r}, which matches nothing in benchmarks/results/")
            claimed.update(hits)
        rows.append((path.name, what or "", list(results)))
    for d in sorted(p for p in BENCHMARKS.iterdir() if p.is_dir() and (p / "README.md").exists()):
        heading = next((ln.lstrip("# ").strip() for ln in (d / "README.md").read_text(encoding="utf-8").splitlines()
                        if ln.startswith("#")), "")
        rows.append((f"{d.name}/", heading, [f"{d.name}/results/"] if (d / "results").is_dir() else []))
    unclaimed = [e for e in entries if e not in claimed]
    if unclaimed:
        problems.append(f"benchmarks/results/ holds {unclaimed}, which no script's RESULTS names")
    if problems:
        raise ExtensionError("the benchmark list is out of step with benchmarks/: " + "; ".join(problems))
    return rows


def benchmarks_md() -> str:
    """The benchmark-script list of the reference page (see the module docstring)."""
    out = ["<!-- written by docs/_ext/leafspring_docs.py from benchmarks/*.py (docstring, RESULTS) at build time; "
           "do not edit -->", "",
           "| script | what | writes (under `benchmarks/results/`, or the folder named) |", "|---|---|---|"]
    for script, what, results in benchmark_rows():
        out.append(f"| `{script}` | {_md_cell(what)} | {', '.join(f'`{r}`' for r in results)} |")
    return "\n".join(out) + "\n"


# --- the ``result`` role: one cell of a committed table ---------------------------------------------------------

def _md_tables(text):
    """[(heading, header cells, rows of cells)] of every pipe table in a markdown text."""
    tables, heading, lines = [], "", text.splitlines()
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#"):
            heading = ln.lstrip("#").strip()
        if ln.startswith("|") and i + 1 < len(lines) and re.match(r"^\|\s*:?-{3,}", lines[i + 1]):
            header = _cells(ln)
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            tables.append((heading, header, rows))
            continue
        i += 1
    return tables


def _cells(line):
    parts = re.split(r"(?<!\\)\|", line.strip())
    return [c.strip().replace(r"\|", "|") for c in parts[1:-1]]


def _is_pattern(row) -> bool:
    return "*" in row.replace("**", "")


def _row_matches(cells, row) -> bool:
    """Whether a table row's leading cells are ``row`` (``A & B``; a part with ``*`` is a pattern)."""
    lead = [c.strip(" `") for c in row.split(" & ")]
    if len(cells) < len(lead):
        return False
    for cell, pat in zip(cells, lead):
        cell = cell.strip(" `")
        if _is_pattern(pat):
            if not fnmatch.fnmatchcase(cell.strip("*"), pat):
                return False
        elif cell.strip("*") != pat.strip("*"):
            return False
    return True


def quote_result(spec: str) -> str:
    """The cell ``FILE[#SECTION]|ROW|COLUMN`` of a table under benchmarks/results (see the module docstring)."""
    spec = " ".join(spec.split())  # a role's text may wrap over lines
    m = re.match(r"^([^|~]+)~(.+)$", spec)
    if m:
        return _quote_line(spec, m.group(1).strip(), m.group(2))
    try:
        where, row, col = (s.strip() for s in spec.split("|"))
    except ValueError:
        raise ExtensionError(f"result {spec!r}: give FILE[#SECTION]|ROW|COLUMN") from None
    fname, _, section = where.partition("#")
    path = BENCHMARKS / "results" / fname
    if not path.is_file():
        raise ExtensionError(f"result {spec!r}: no file benchmarks/results/{fname}")
    found = []
    for heading, header, rows in _md_tables(path.read_text(encoding="utf-8")):
        if section and section not in heading or col not in header:
            continue
        j = header.index(col)
        found += [r[j] for r in rows if j < len(r) and _row_matches(r, row)]
    if _is_pattern(row) and len(found) > 1:
        return _range(spec, found)
    if len(found) != 1:
        raise ExtensionError(f"result {spec!r}: {len(found)} cells in benchmarks/results/{fname} match "
                             f"(row {row!r}, column {col!r}{f', section {section!r}' if section else ''}); need 1")
    return found[0].strip("`")


def _range(spec, cells) -> str:
    """``LO … HI`` of the numbers the ``cells`` start with (each shown as its cell writes it; cells without a
    number, such as ``-`` for not run, are left out)."""
    vals = []
    for c in cells:
        m = re.match(r"^\s*([-+−]?\d+(?:\.\d*)?(?:e[-+]?\d+)?)", c.strip("`").replace("−", "-"))
        if m:
            vals.append((float(m.group(1)), c.strip("`").strip()))
    if not vals:
        raise ExtensionError(f"result {spec!r}: none of the cells {cells} holds a number to take the range of")
    lo, hi = min(vals)[1], max(vals)[1]
    return lo if lo == hi else f"{lo} … {hi}"


def _quote_line(spec, fname, pattern) -> str:
    """What the regular expression ``pattern`` (its group 1, if it has one) matches in the one place it matches in
    benchmarks/results/``fname`` (a line of prose the script wrote beside its tables)."""
    path = BENCHMARKS / "results" / fname
    if not path.is_file():
        raise ExtensionError(f"result {spec!r}: no file benchmarks/results/{fname}")
    try:
        rx = re.compile(pattern)
    except re.error as exc:
        raise ExtensionError(f"result {spec!r}: {exc}") from None
    text = " ".join(path.read_text(encoding="utf-8").split())
    found = list(rx.finditer(text))
    if len(found) != 1:
        raise ExtensionError(f"result {spec!r}: {pattern!r} matches {len(found)} places in "
                             f"benchmarks/results/{fname}; need 1")
    return found[0].group(1 if rx.groups else 0).strip("`")


def result_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    """``:result:`FILE|ROW|COLUMN```: the cell's text, its source file on hover."""
    text = utils.unescape(text, restore_backslashes=True)  # reST: a regular expression's backslashes as written
    try:
        value = quote_result(text)
    except ExtensionError as exc:
        msg = inliner.reporter.error(str(exc), line=lineno)
        return [inliner.problematic(rawtext, rawtext, msg)], [msg]
    fname = re.split(r"[|#~]", text, maxsplit=1)[0].strip()
    node = nodes.abbreviation(value, value, explanation=f"benchmarks/results/{fname}")
    node["classes"].append("leafspring-result")
    return [node], []


# --- the ``code-value`` role: a constant of the code ------------------------------------------------------------

def code_value(spec: str) -> str:
    """The value of ``MODULE.NAME`` (or ``MODULE.CLASS.FIELD``) of leafspring, as text: numbers with ``:g``;
    ``MODULE.NAME|%`` as a percentage."""
    import importlib

    spec = " ".join(spec.split())
    path, _, fmt = spec.partition("|")
    parts = path.strip().split(".")
    if parts[0] != "leafspring":
        raise ExtensionError(f"code-value {spec!r}: give a name under leafspring (leafspring.MODULE.NAME)")
    for k in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        try:
            for name in parts[k:]:
                obj = getattr(obj, name)
        except AttributeError:
            raise ExtensionError(f"code-value {spec!r}: {'.'.join(parts[:k])} has no {'.'.join(parts[k:])}") from None
        break
    else:
        raise ExtensionError(f"code-value {spec!r}: no such module")
    if isinstance(obj, bool) or not isinstance(obj, (int, float)):
        raise ExtensionError(f"code-value {spec!r}: {obj!r} is not a number")
    if fmt.strip() == "%":
        return f"{100 * obj:g} %"
    if fmt.strip():
        raise ExtensionError(f"code-value {spec!r}: the only format is |%")
    return f"{obj:g}"


def code_value_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    """``:code-value:`leafspring.MODULE.NAME```: the constant's value, its name on hover."""
    try:
        value = code_value(text)
    except ExtensionError as exc:
        msg = inliner.reporter.error(str(exc), line=lineno)
        return [inliner.problematic(rawtext, rawtext, msg)], [msg]
    node = nodes.abbreviation(value, value, explanation=text.partition("|")[0].strip())
    node["classes"].append("leafspring-code-value")
    return [node], []


# --- API reference: docstrings left out -------------------------------------------------------------------------

#: Members of ``contact/`` whose docstrings do not build as reST (``|v|`` read as a substitution, a section
#: underline too short, numpydoc's renamed citations). ``contact/`` is a model source, tied to the model version
#: by a digest, so its docstrings are not edited for the docs: these members are left out of the API pages.
API_EXCLUDED_MEMBERS = frozenset({
    "leafspring.contact.model.FrictionLaw",
    "leafspring.contact.kernels.friction_coefficient",
    "leafspring.contact.kernels.contact_forces",
})
#: Modules of which only the first lines of the docstring are rendered (the rest does not build, as above).
API_TRUNCATED_MODULE_DOCSTRINGS = {"leafspring.contact.kernels": 4}


def _full_name(obj, name):
    module = getattr(obj, "__module__", None) or getattr(getattr(obj, "py_func", None), "__module__", "")
    return f"{module}.{name}"


def skip_member(app, what, name, obj, skip, options):
    """autodoc-skip-member: leave out :data:`API_EXCLUDED_MEMBERS`."""
    if _full_name(obj, name) in API_EXCLUDED_MEMBERS:
        return True
    return None


def truncate_docstring(app, what, name, obj, options, lines):
    """autodoc-process-docstring: keep the first lines of :data:`API_TRUNCATED_MODULE_DOCSTRINGS`' docstrings,
    and say on a module's page which of its members :data:`API_EXCLUDED_MEMBERS` leaves out."""
    if what != "module":
        return
    keep = API_TRUNCATED_MODULE_DOCSTRINGS.get(name)
    left_out = sorted(m.rsplit(".", 1)[1] for m in API_EXCLUDED_MEMBERS if m.rsplit(".", 1)[0] == name)
    if keep is None and not left_out:
        return
    src = name.replace("leafspring.", "", 1).replace(".", "/") + ".py"
    parts = []
    if keep is not None:
        lines[:] = lines[:keep]
        parts.append("the rest of this module's docstring (its conventions and references)")
    if left_out:
        parts.append("the docstrings of " + ", ".join(f"``{m}``" for m in left_out))
    lines += ["", f"Not rendered here, since their markup does not build: {' and '.join(parts)}; read them in "
                  f"``{src}``.", ""]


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
        _write(gen / "commands.md.inc", commands_md())
        _write(gen / "benchmarks.md.inc", benchmarks_md())


def setup(app):
    app.connect("builder-inited", generate)
    app.add_role("result", result_role)
    app.add_role("code-value", code_value_role)
    app.connect("autodoc-skip-member", skip_member)
    app.connect("autodoc-process-docstring", truncate_docstring, priority=400)  # before numpydoc (500)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
