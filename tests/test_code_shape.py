"""The code's shape: no module reaches into another module's private names (issue 15).

A name with a leading underscore is private to its module; a module that needs it from elsewhere must get a
public name for it. Package-private modules (``_kernels.py``, ``_csvfast.py``) may be imported by their
siblings: the rule is about names inside modules, not about module files.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("leafspring", "fem", "contact", "gap", "vehicle")


def _private_imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if not isinstance(node, ast.ImportFrom):
            continue
        base = path.parent
        if node.level == 0 and node.module and node.module.startswith("leafspring"):
            parts = node.module.split(".")[1:]
            base = ROOT / ({"fem": "fem", "contact": "contact", "gap": "gap", "vehicle": "vehicle"}.get(
                parts[0], "leafspring") if parts else "leafspring")
            parts = parts[1:] if parts and parts[0] in ("fem", "contact", "gap", "vehicle") else parts
        elif node.level >= 1:
            for _ in range(node.level - 1):
                base = base.parent
            parts = node.module.split(".") if node.module else []
        else:
            continue  # a third-party module
        target = base.joinpath(*parts)
        for alias in node.names:
            name = alias.name
            if not name.startswith("_") or name.startswith("__"):
                continue
            if (target / f"{name}.py").exists():
                continue  # a package-private module file, imported by a sibling
            out.append(f"{path.relative_to(ROOT)}:{node.lineno}: from {'.' * node.level}{node.module or ''} "
                       f"import {name}")
    return out


def test_no_module_imports_another_modules_private_names():
    found = [hit for pkg in PACKAGES for p in sorted((ROOT / pkg).glob("*.py")) for hit in _private_imports(p)]
    assert not found, "private names imported across modules:\n" + "\n".join(found)


def test_the_check_finds_a_private_import(tmp_path, monkeypatch):
    """The rule can fail: a module importing a sibling's private function is reported."""
    pkg = tmp_path / "fem"
    pkg.mkdir()
    (pkg / "a.py").write_text("def _hidden():\n    return 1\n")
    (pkg / "b.py").write_text("from .a import _hidden\nfrom . import a\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    hits = _private_imports(pkg / "b.py")
    assert len(hits) == 1 and "import _hidden" in hits[0]
