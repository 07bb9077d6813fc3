"""The import graph of leafspring's own modules: no import circles beyond the ones known today.

Every ``import`` and ``from ... import`` of a leafspring module, at module level or inside a function (a
function-level import closes a circle as surely when it runs), is an edge; a circle is a strongly connected
set of two or more modules. The known circles are listed in :data:`KNOWN` (to be removed with the sub-package layout):
a new circle fails the test, and so does a known one that is gone (then drop it from the list, so that it
cannot come back unnoticed).
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: leafspring's packages and their folders (pyproject.toml [tool.setuptools.package-dir])
PACKAGES = {"leafspring": ROOT / "leafspring", "leafspring.fem": ROOT / "fem", "leafspring.contact": ROOT / "contact",
            "leafspring.vehicle": ROOT / "vehicle", "leafspring.gap": ROOT / "gap"}
#: the import circles of today, each a set of modules (shortened: without the ``leafspring.`` prefix)
KNOWN = [
    {"fem.assemble", "fem.assemble_full"},
    {"fem.spring", "fem.spring_schema", "fem.damping", "gap.campaign"},
]


def module_files(packages):
    """{module name: (file, is package)} of every .py file directly in each package folder."""
    out = {}
    for pkg, folder in packages.items():
        for f in sorted(Path(folder).glob("*.py")):
            if f.name == "__init__.py":
                out[pkg] = (f, True)
            else:
                out[f"{pkg}.{f.stem}"] = (f, False)
    return out


def _resolve(name, known):
    """The longest known module that ``name`` is or lies in (None: not one of ours)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in known:
            return cand
    return None


def imports_of(module, path, is_package, known):
    """The known modules that ``module`` (its source file ``path``) imports, anywhere in the file."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"), filename=str(path))
    here = module if is_package else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            # ``from pkg import mod`` imports the module pkg.mod; ``from mod import name`` the module mod
            names = [f"{prefix}.{a.name}" if f"{prefix}.{a.name}" in known else prefix for a in node.names]
        else:
            continue
        for n in names:
            m = _resolve(n, known)
            if m is not None and m != module:
                found.add(m)
    return found


def import_graph(packages=PACKAGES):
    files = module_files(packages)
    return {m: imports_of(m, f, pkg, files) for m, (f, pkg) in files.items()}


def circles(graph):
    """The strongly connected sets of two or more modules (Tarjan), each a frozenset."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _short(m):
    return m[len("leafspring."):] if m.startswith("leafspring.") else m


def test_no_import_circles_beyond_the_known_ones():
    found = {frozenset(_short(m) for m in c) for c in circles(import_graph())}
    known = {frozenset(c) for c in KNOWN}
    assert not found - known, f"new import circles: {[sorted(c) for c in found - known]}"
    assert not known - found, (f"known circles gone (drop them from KNOWN): {[sorted(c) for c in known - found]}")


def test_the_circle_finder_finds_a_circle(tmp_path):
    """A package whose modules import each other in a ring (one import inside a function), beside one that
    does not: the ring is found, and nothing else."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .c import g\n    return g\n")
    (pkg / "c.py").write_text("import pkg.a\n\ndef g():\n    return 1\n")
    (pkg / "d.py").write_text("from pkg import a\nfrom .a import b\n")
    graph = import_graph({"pkg": pkg})
    assert graph["pkg.d"] == {"pkg.a"}
    assert circles(graph) == [frozenset({"pkg.a", "pkg.b", "pkg.c"})]
    (pkg / "c.py").write_text("def g():\n    return 1\n")  # the ring broken
    assert circles(import_graph({"pkg": pkg})) == []
