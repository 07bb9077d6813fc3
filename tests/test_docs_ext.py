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
    from leafspring.fem import spring_schema as ss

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
