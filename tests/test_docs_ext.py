"""The user guide's pages written from the code (docs/_ext/leafspring_docs.py) follow the code.

The spring-file key table must list every key the loader knows and stop the docs build when a key has no
meaning written for it (or a meaning names a key the loader does not know); the CLI page must hold every
subcommand's help. Skipped where Sphinx is not installed (the ``docs`` extra).
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
from sphinx.errors import ExtensionError  # noqa: E402

EXT = Path(__file__).resolve().parents[1] / "docs" / "_ext" / "leafspring_docs.py"


@pytest.fixture()
def ext():
    spec = importlib.util.spec_from_file_location("leafspring_docs_under_test", EXT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    yield mod
    del sys.modules[spec.name]


def test_every_loader_key_is_in_the_table(ext):
    from leafspring.fem import spring as sp
    from leafspring.fem.spring import schema as ss

    text = ext.spring_keys_rst()
    keys = [(s, k) for s, ks in {**sp._SCHEMA, **sp._OPTIONAL_SECTIONS}.items() for k in ks]
    for sect, key in keys:
        assert f"``[{sect}] {key}``" in text, (sect, key)
    for key in ss.LEAF_KEYS:
        assert f"``[[leaf]] {key}``" in text, key


def test_a_key_without_meaning_stops_the_build(ext, monkeypatch):
    monkeypatch.delitem(ext.MEANINGS, ("leaf", "free_camber"))
    with pytest.raises(ExtensionError, match="free_camber"):
        ext.spring_keys_rst()


def test_a_meaning_of_an_unknown_key_stops_the_build(ext, monkeypatch):
    monkeypatch.setitem(ext.MEANINGS, ("geometry", "no_such_key"), "a key the loader does not know")
    with pytest.raises(ExtensionError, match="no_such_key"):
        ext.spring_keys_rst()


def test_cli_page_has_every_subcommand(ext):
    import argparse

    from leafspring.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = ext.cli_rst()
    for name, p in sub.choices.items():
        assert f"``leafspring {name}``" in text
        for action in p._actions:
            for opt in action.option_strings:
                assert opt in text, (name, opt)


# --- the command table (reference page) -------------------------------------------------------------------------

def _subcommand_names():
    import argparse

    from leafspring.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return list(sub.choices)


def test_command_table_has_every_subcommand_and_mode(ext):
    from leafspring.cli import COMMAND_DOCS

    text = ext.commands_md()
    rows = [ln for ln in text.splitlines() if ln.startswith("| `leafspring ")]
    for name in _subcommand_names():
        assert any(ln.startswith(f"| `leafspring {name} ") for ln in rows), name
        for mode in COMMAND_DOCS[name].get("modes", {}):
            assert any(ln.startswith(f"| `leafspring {name} {mode}") for ln in rows), (name, mode)
    assert len(rows) == len(_subcommand_names()) + sum(len(d.get("modes", {})) for d in COMMAND_DOCS.values())


def _with_new_command(monkeypatch, **kwargs):
    """leafspring's parser with one more subcommand, ``new-command``, added as a command module would add it."""
    import argparse

    import leafspring.cli as cli

    real = cli.build_parser

    def build_parser():
        parser = real()
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        p = sub.add_parser("new-command", **kwargs)
        p.add_argument("--out", required=True)
        return parser

    monkeypatch.setattr(cli, "build_parser", build_parser)


def test_a_command_without_description_stops_the_build(ext, monkeypatch):
    import leafspring.cli as cli

    _with_new_command(monkeypatch)  # no help=...
    monkeypatch.setitem(cli.COMMAND_DOCS, "new-command", {"outputs": "`new.csv`"})
    with pytest.raises(ExtensionError, match="without a one-line help.*new-command"):
        ext.commands_md()


def test_a_command_without_outputs_stops_the_build(ext, monkeypatch):
    _with_new_command(monkeypatch, help="a new command")
    with pytest.raises(ExtensionError, match="without an entry in leafspring.cli.COMMAND_DOCS.*new-command"):
        ext.commands_md()


def test_a_new_command_with_both_gets_its_row(ext, monkeypatch):
    import leafspring.cli as cli

    _with_new_command(monkeypatch, help="a new command")
    monkeypatch.setitem(cli.COMMAND_DOCS, "new-command", {"outputs": "`new.csv`"})
    assert "| `leafspring new-command --out OUT` | a new command | `new.csv` |" in ext.commands_md()


def test_outputs_of_a_removed_command_or_option_stop_the_build(ext, monkeypatch):
    import leafspring.cli as cli

    monkeypatch.setitem(cli.COMMAND_DOCS, "no-such-command", {"outputs": "x"})
    with pytest.raises(ExtensionError, match="no-such-command"):
        ext.commands_md()
    monkeypatch.delitem(cli.COMMAND_DOCS, "no-such-command")
    monkeypatch.setitem(cli.COMMAND_DOCS, "static", {"options": ("--no-such-option",), "outputs": "x"})
    with pytest.raises(ExtensionError, match="--no-such-option"):
        ext.commands_md()


@pytest.mark.parametrize("argv", [["track", "--length", "200"], ["mesh", "--element-size", "0.08"]])
def test_the_outputs_the_table_names_are_written(tmp_path, argv):
    """For the quick commands: every file the table names (backquoted, without a wildcard) is what the command
    writes."""
    import re

    from leafspring.cli import COMMAND_DOCS, main

    assert main([*argv, "--out", str(tmp_path)]) == 0
    names = re.findall(r"`([^`*<>/ ]+\.[a-z]+)`", COMMAND_DOCS[argv[0]]["outputs"])
    assert names
    written = {p.name for p in tmp_path.iterdir()}
    assert any(n in written for n in names), (names, written)
    if " or " not in COMMAND_DOCS[argv[0]]["outputs"]:
        assert set(names) <= written, (names, written)


# --- the benchmark list (reference page) ------------------------------------------------------------------------

def test_benchmark_list_has_every_script_and_every_result(ext):
    bench = EXT.parents[2] / "benchmarks"
    text = ext.benchmarks_md()
    for path in bench.glob("*.py"):
        if not path.name.startswith("_"):
            assert f"| `{path.name}` | " in text, path.name
    # and every row names what it writes
    for ln in text.splitlines():
        if ln.startswith("| `") and ln.endswith("|"):
            assert ln.rsplit("|", 2)[1].strip(), ln


def _fake_benchmarks(tmp_path, script, results=("t.md",)):
    (tmp_path / "results").mkdir()
    for r in results:
        (tmp_path / "results" / r).write_text("# t\n")
    (tmp_path / "b.py").write_text(script)
    return tmp_path


def test_a_script_without_docstring_or_results_stops_the_build(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "BENCHMARKS", _fake_benchmarks(tmp_path, "import os\n"))
    with pytest.raises(ExtensionError, match="b.py: no module docstring.*b.py: no RESULTS.*t.md"):
        ext.benchmarks_md()


def test_a_results_file_no_script_claims_stops_the_build(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "BENCHMARKS", _fake_benchmarks(
        tmp_path, '"""What b measures.\n\nMore."""\nRESULTS = ("t.md",)\n', results=("t.md", "u.md")))
    with pytest.raises(ExtensionError, match=r"\['u.md'\]"):
        ext.benchmarks_md()


def test_results_that_match_nothing_stop_the_build(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "BENCHMARKS", _fake_benchmarks(
        tmp_path, '"""What b measures."""\nRESULTS = ("t.md", "gone_*.md")\n'))
    with pytest.raises(ExtensionError, match="gone_"):
        ext.benchmarks_md()


def test_benchmark_row_is_docstring_first_line_and_results(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "BENCHMARKS", _fake_benchmarks(
        tmp_path, '"""What b measures.\n\nMore."""\nRESULTS = ("t*.md",)\n', results=("t1.md", "t2.md")))
    assert "| `b.py` | What b measures. | `t*.md` |" in ext.benchmarks_md()


# --- the ``result`` role ----------------------------------------------------------------------------------------

TABLE = """# A benchmark

## first case

| figure | model | reference |
|---|---|---|
| secant | 2.40 | 2.46 |
| width [N] | 4633 | 4664 |

## second case

| figure | model | reference |
|---|---|---|
| secant | 2.83 | 2.98 |
| `x \\| y` | 1 | 2 |
"""


def test_result_quotes_one_cell(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "BENCHMARKS", _fake_benchmarks(tmp_path, "", results=()))
    (tmp_path / "results" / "t.md").write_text(TABLE)
    assert ext.quote_result("t.md|width [N]|reference") == "4664"
    assert ext.quote_result("t.md#second|secant|model") == "2.83"
    assert ext.quote_result("t.md#first case|secant|\n  model") == "2.40"
    assert ext.quote_result("t.md|sec*|model") == "2.40 … 2.83"  # a pattern: the range over its rows
    assert ext.quote_result("t.md#first|*|reference") == "2.46 … 4664"
    for bad, why in (("t.md|secant|model", "2 cells"), ("t.md|nothing|model", "0 cells"),
                     ("t.md|secant|no column", "0 cells"), ("u.md|secant|model", "no file"),
                     ("t.md|secant", "FILE")):
        with pytest.raises(ExtensionError, match=why):
            ext.quote_result(bad)


def test_every_result_quoted_in_the_pages_exists(ext):
    """Every ``{result}`` / ``:result:`` in the user guide's pages names one cell of a committed table."""
    import re

    docs = EXT.parents[1]
    specs = []
    for page in [*docs.glob("*.md"), *docs.glob("*.rst"), *docs.glob("examples/*.py")]:
        text = page.read_text(encoding="utf-8")
        specs += [(page.name, m) for m in re.findall(r"[{:]result[}:]`([^`]+)`", text)]
    assert specs
    for page, spec in specs:
        assert ext.quote_result(spec), (page, spec)


def test_result_quotes_a_figure_of_a_sentence(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "BENCHMARKS", _fake_benchmarks(tmp_path, "", results=()))
    (tmp_path / "results" / "t.md").write_text("Worst |S error| 0.37% (goal 2 %),\nworst |E error| 2.12%.\n"
                                               "later: worst |S error| 0.41%\n")
    assert ext.quote_result(r"t.md~Worst \|S error\| (\S+) \(goal") == "0.37%"
    assert ext.quote_result(r"t.md~2 %\), worst") == "2 %), worst"  # across the line break, no group
    with pytest.raises(ExtensionError, match="matches 2 places"):
        ext.quote_result(r"t.md~\|S error\| (\S+)")
    with pytest.raises(ExtensionError, match="matches 0 places"):
        ext.quote_result(r"t.md~nothing like this")


def test_code_value_quotes_a_constant(ext):
    from leafspring.fem import spring as sp
    from leafspring.vehicle import tracker

    assert float(ext.code_value("leafspring.fem.spring.DEFAULT_DAMPING_RATIO")) == pytest.approx(
        sp.DEFAULT_DAMPING_RATIO, rel=1e-5)  # :g keeps 6 significant digits
    assert ext.code_value("leafspring.vehicle.tracker.COVERAGE_WARN_FRACTION|%") == \
        f"{100 * tracker.COVERAGE_WARN_FRACTION:g} %"
    assert float(ext.code_value("leafspring.vehicle.tracker.TrackerSettings.hop")) == tracker.TrackerSettings.hop
    for bad, why in (("leafspring.fem.spring.NO_SUCH", "has no"), ("numpy.pi", "under leafspring"),
                     ("leafspring.fem.spring.SpringSpec", "not a number"),
                     ("leafspring.fem.spring.DEFAULT_DAMPING_RATIO|x", "only format")):
        with pytest.raises(ExtensionError, match=why):
            ext.code_value(bad)


def test_every_code_value_in_the_pages_exists(ext):
    import re

    docs = EXT.parents[1]
    specs = [m for page in [*docs.glob("*.md"), *docs.glob("*.rst")]
             for m in re.findall(r"[{:]code-value[}:]`([^`]+)`", page.read_text(encoding="utf-8"))]
    assert specs
    for spec in specs:
        assert ext.code_value(spec)


def test_api_exclusions_name_members_that_exist(ext):
    """The members the API pages leave out (docstrings that do not build) still exist, so the list cannot go
    stale; and only contact/ members are left out (vehicle/ and gap/ docstrings are fixed instead)."""
    import importlib

    for full in ext.API_EXCLUDED_MEMBERS | set(ext.API_TRUNCATED_MODULE_DOCSTRINGS):
        assert full.startswith("leafspring.contact."), full
        mod, _, name = full.rpartition(".")
        try:
            assert hasattr(importlib.import_module(mod), name), full
        except ModuleNotFoundError:
            importlib.import_module(full)
