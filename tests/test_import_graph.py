"""The import graph of leafspring's own modules: no import circles, and no module importing from a layer above it.

Every ``import`` and ``from ... import`` of a leafspring module, at module level or inside a function (a
function-level import closes a circle as surely when it runs), is an edge; a circle is a strongly connected
set of two or more modules. :data:`LAYERS` are the layers README's architecture section describes, lowest
first: a module may import modules of its own layer and of the layers below, never one above. Every module
must belong to a layer, so a new module (or sub-package) is placed on purpose.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: leafspring's packages and their folders (pyproject.toml [tool.setuptools.package-dir])
PACKAGES = {"leafspring": ROOT / "leafspring", "leafspring.fem": ROOT / "fem", "leafspring.contact": ROOT / "contact",
            "leafspring.vehicle": ROOT / "vehicle", "leafspring.gap": ROOT / "gap"}
#: the layers, lowest first: (name, module prefixes; shortened, without ``leafspring.``). A module belongs to the
#: layer of its longest matching prefix ("fem.commands" before "fem").
LAYERS = [
    ("core", ["leafspring", "_aliases", "constants", "io", "_csvfast", "progress", "parallel", "executor",
              "model_code", "cli"]),
    ("spring description, record metrics, contact", ["fem", "fem.spring", "fem.metrics", "contact"]),
    ("solver", ["fem.solver"]),
    ("assembly", ["fem.assembly"]),
    ("rig protocols", ["fem.rig"]),
    ("surfaces", ["fem.surfaces"]),
    ("ride and diagnosis", ["vehicle", "gap"]),
    ("commands", ["fem.commands", "fem.sweep_commands", "vehicle.commands", "vehicle.element.commands",
                  "vehicle.fe.commands", "gap.commands"]),
]


def module_files(packages):
    """{module name: (file, is package)} of every .py file in each package folder and its sub-packages."""
    out = {}
    for pkg, folder in packages.items():
        for f in sorted(Path(folder).rglob("*.py")):
            parts = list(f.relative_to(folder).with_suffix("").parts)
            if "__pycache__" in parts:
                continue
            is_package = parts[-1] == "__init__"
            name = ".".join([pkg] + (parts[:-1] if is_package else parts))
            out[name] = (f, is_package)
    return out


def _resolve(name, known):
    """The longest known module that ``name`` is or lies in (None: not one of ours)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in known:
            return cand
    return None


def _from_module(node, module, is_package):
    """The absolute module name a ``from ... import`` in ``module`` names (its relative dots resolved)."""
    if not node.level:
        return node.module or ""
    base = (module if is_package else module.rpartition(".")[0]).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module, path, is_package, known):
    """The known modules that ``module`` (its source file ``path``) imports, anywhere in the file."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            prefix = _from_module(node, module, is_package)
            # ``from pkg import mod`` imports the module pkg.mod; ``from mod import name`` the module mod
            names = [f"{prefix}.{a.name}" if f"{prefix}.{a.name}" in known else prefix for a in node.names]
        else:
            continue
        for n in names:
            m = _resolve(n, known)
            if m is not None and m != module:
                found.add(m)
    return found


def unresolved_imports(packages=PACKAGES):
    """(module, imported name) for every relative import, and every absolute one of a name under one of
    ``packages``, that names no module of theirs: an import the graph would miss (a relative import that broke
    when its module moved into a sub-package, or an old module name that only an alias still answers)."""
    files = module_files(packages)
    tops = {r.split(".")[0] for r in packages}
    out = []
    for module, (path, is_package) in files.items():
        for node in ast.walk(ast.parse(Path(path).read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names if a.name.split(".")[0] in tops]
            elif isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").split(".")[0] in tops):
                names = [_from_module(node, module, is_package)]
            else:
                continue
            out += [(module, n) for n in names if n not in files]
    return sorted(out)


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


def _under(name, prefixes):
    """Whether ``name`` is one of ``prefixes`` or lies in one."""
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def layer_of(module, layers=LAYERS):
    """Index of the layer of ``module`` (shortened name) in ``layers``; None if no prefix matches."""
    best = None
    for i, (_, prefixes) in enumerate(layers):
        for p in prefixes:
            if _under(module, [p]) and (best is None or len(p) > best[1]):
                best = (i, len(p))
    return None if best is None else best[0]


def layer_violations(graph, layers=LAYERS):
    """(module, imported module) pairs where a module imports from a layer above its own, and modules that
    belong to no layer (as (module, None))."""
    out = []
    for m in sorted(graph):
        lm = layer_of(_short(m), layers)
        if lm is None:
            out.append((_short(m), None))
            continue
        for n in sorted(graph[m]):
            ln = layer_of(_short(n), layers)
            if ln is None or ln > lm:
                out.append((_short(m), _short(n)))
    return out


def test_no_import_circles():
    found = circles(import_graph())
    assert not found, f"import circles: {[sorted(_short(m) for m in c) for c in found]}"


def test_every_import_of_ours_names_a_module():
    bad = unresolved_imports()
    assert not bad, f"imports that name no leafspring module: {bad}"


def test_an_unresolved_import_is_found(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "rig").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "spring.py").write_text("")
    (pkg / "rig" / "__init__.py").write_text("def f():\n    from .spring import x\n    return x\n")
    assert unresolved_imports({"pkg": pkg}) == [("pkg.rig", "pkg.rig.spring")]
    (pkg / "rig" / "__init__.py").write_text("from ..spring import x\nimport pkg.spring\n")
    assert unresolved_imports({"pkg": pkg}) == []


def test_no_module_imports_from_a_layer_above_it():
    bad = layer_violations(import_graph())
    unplaced = [m for m, n in bad if n is None]
    assert not unplaced, f"modules in no layer (place them in LAYERS and README's architecture section): {unplaced}"
    assert not bad, "imports from a layer above: " + ", ".join(
        f"{m} ({LAYERS[layer_of(m)][0]}) -> {n} ({LAYERS[layer_of(n)][0]})" for m, n in bad)


#: what the package docstrings promise beyond the layer rule: (modules under these prefixes, but not under these,
#: may import of ours only modules under these prefixes, and never under these). Shortened names; "core" stands for
#: the core layer's modules.
PROMISES = [
    (["fem.spring"], [], ["core", "fem.spring"], []),           # the spring description imports nothing of the FE
    (["fem.metrics"], [], ["core", "fem.metrics"], []),         # the metrics run on measured data without the solver
    (["fem.solver"], [], ["core", "fem.solver", "contact"], []),  # arrays in, arrays out: no springs, no meshes
    (["fem.surfaces"], ["fem.surfaces.sweep", "fem.surfaces.plots", "fem.surfaces.synthetic"], ["core"], []),
    (["vehicle"], ["vehicle.element", "vehicle.fe", "vehicle.commands"], ["core", "vehicle", "fem.surfaces"],
     ["fem.surfaces.sweep"]),                                   # the wagon reads surfaces, runs no FE
    (["vehicle.element"], [], ["core", "vehicle", "fem", "contact"], ["vehicle.fe"]),
    (["vehicle.fe"], [], ["core", "vehicle", "fem", "contact"], ["vehicle.element"]),
    (["gap"], [], ["core", "gap", "fem.spring", "fem.metrics", "fem.rig"], []),
]


def promise_breaches(graph, promises=PROMISES):
    """(module, imported module) pairs that break one of ``promises``."""
    core = LAYERS[0][1]
    out = []
    for who, but, allowed, never in promises:
        allowed = [a for x in allowed for a in (core if x == "core" else [x])]
        for m in sorted(graph):
            s = _short(m)
            if _under(s, who) and not _under(s, but):
                out += [(s, _short(n)) for n in sorted(graph[m])
                        if not _under(_short(n), allowed) or _under(_short(n), never)]
    return out


def test_the_packages_import_only_what_their_docstrings_say():
    bad = promise_breaches(import_graph())
    assert not bad, f"imports beyond what the package docstrings allow: {bad}"
    # and the check can fail: the diagnosis reaching into the ride, the element into the FE coupling
    made_up = {"leafspring.gap.x": {"leafspring.vehicle.ride", "leafspring.fem.rig"},
               "leafspring.vehicle.element.y": {"leafspring.vehicle.fe.loop", "leafspring.vehicle.ride"}}
    assert sorted(promise_breaches(made_up)) == [("gap.x", "vehicle.ride"), ("vehicle.element.y", "vehicle.fe.loop")]


def test_the_layer_rule_finds_an_upward_import(tmp_path):
    """A solver module that reaches up into the rig (inside a function) is found, and only it; so is a module
    in no layer."""
    pkg = tmp_path / "pkg"
    (pkg / "solver").mkdir(parents=True)
    (pkg / "rig").mkdir()
    for d in (pkg, pkg / "solver", pkg / "rig"):
        (d / "__init__.py").write_text("")
    (pkg / "solver" / "step.py").write_text("def f():\n    from ..rig import protocol\n    return protocol\n")
    (pkg / "rig" / "protocol.py").write_text("from pkg.solver import step\n")
    (pkg / "stray.py").write_text("")
    layers = [("base", ["pkg"]), ("solver", ["pkg.solver"]), ("rig", ["pkg.rig"])]
    graph = import_graph({"pkg": pkg})
    assert graph["pkg.rig.protocol"] == {"pkg.solver.step"}
    assert layer_violations(graph, layers) == [("pkg.solver.step", "pkg.rig.protocol")]
    (pkg / "solver" / "step.py").write_text("")  # the upward import removed
    assert layer_violations(import_graph({"pkg": pkg}), layers) == []
    assert layer_violations(import_graph({"pkg": pkg}), layers[1:]) == [("pkg", None), ("pkg.stray", None)]


def test_readme_architecture_names_every_layer_package():
    """README's architecture section names each sub-package of the layers (as ``fem/rig/`` or the like)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    sec = readme[readme.index("## Architecture"):]
    sec = sec[: sec.find("\n## ", 4) if "\n## " in sec[4:] else None]
    for _, prefixes in LAYERS[1:-1]:
        for p in prefixes:
            if "." in p:
                assert p.replace(".", "/") + "/" in sec, f"README's architecture section does not name {p}"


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


def test_pyproject_lists_every_package():
    """A wheel carries only the packages pyproject.toml lists: every folder with an ``__init__.py`` is one."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {m for m, (_, is_package) in module_files(PACKAGES).items() if is_package}
    assert found == listed, f"packages not in pyproject.toml: {sorted(found - listed)}; listed, not found: {sorted(listed - found)}"
