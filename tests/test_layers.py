"""The package's imports, read from its source (ast): no cycle between modules, and nothing
imported from a layer above the importer's (DESIGN.md's flow, bottom to top).

An import of ``a.b.c`` also runs ``a/b/__init__.py``: what that ``__init__`` imports is counted
as imported by the importer too (an empty ``__init__``, or one that only names things lazily,
adds nothing).
Imports under ``if TYPE_CHECKING:`` are not run and are not counted; imports inside functions
are (they are dependencies all the same, only later).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import noeflight

SRC = Path(noeflight.__file__).resolve().parent

# The declared order, lowest first. A module belongs to the layer of the longest entry that
# names it or a package above it; every module must belong to one.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # (protocols imports nothing at run time; rates is the loop's clock)
    ("foundations", ("noeflight._version", "noeflight._jit", "noeflight.frames",
                     "noeflight.units", "noeflight.rates", "noeflight.protocols")),
    # the parameter dataclasses the scenario fills from its tables (and the world reads)
    ("parameters", ("noeflight.sensing.params", "noeflight.control.params",
                    "noeflight.guidance.params", "noeflight.guidance.plugins")),
    ("scenario", ("noeflight.scenario",)),  # the TOML contract: schema, loading, variation
    ("vehicle", ("noeflight.vehicle",)),
    ("world", ("noeflight.world",)),  # built from a scenario, checked against the vehicle
    ("scene families", ("noeflight.scenario.families",)),  # scenarios built on world and body
    ("sensing", ("noeflight.sensing",)),
    ("control", ("noeflight.control",)),
    ("guidance", ("noeflight.guidance",)),
    ("sim", ("noeflight.sim",)),
    ("applications", ("noeflight.viz", "noeflight.campaign", "noeflight.export", "noeflight.gym",
                      "noeflight.testing")),
    ("front", ("noeflight.cli", "noeflight.api", "noeflight")),
)  # fmt: skip

# Imports allowed against the order, each with why; the test fails once one is gone, so
# that its line here is deleted with it.
ALLOWED_UPWARD = {
    # FlightResult.plot() (docs/api.md): the result's own picture, drawn by viz when called
    ("noeflight.sim.result", "noeflight.viz.params"): "FlightResult.plot",
    ("noeflight.sim.result", "noeflight.viz.plots"): "FlightResult.plot",
    ("noeflight.sim.result", "noeflight.viz.scene"): "FlightResult.plot",
    ("noeflight.sim.result", "noeflight.viz.topview"): "FlightResult.plot",
}
# Cycles known and left for their owners (same rule: the test fails once one is gone).
KNOWN_CYCLES: set[frozenset[str]] = set()


# ------------------------------------------------------------------------- reading the source
def modules(src: Path, package: str) -> dict[str, Path]:
    """Every module of the package at ``src`` by dotted name (a package by its own name)."""
    out = {}
    for path in sorted(src.rglob("*.py")):
        parts = [package, *path.relative_to(src).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST):
    """The import statements run by the module (not those under ``if TYPE_CHECKING:``)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        todo.extend(ast.iter_child_nodes(node))


def direct_imports(mods: dict[str, Path], package: str) -> dict[str, set[str]]:
    """Module -> the package's modules its own statements import."""
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets: set[str] = set()
        for node in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
                continue
            if node.level:
                base = here.split(".")[: len(here.split(".")) - node.level + 1]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                targets.add(sub if sub in mods else target)
        graph[name] = {t for t in targets if t in mods and t != name}
    return graph


def import_graph(src: Path, package: str) -> dict[str, set[str]]:
    """``direct_imports`` with, for each import of a module, what the ``__init__`` of each
    package above it (outside the importer's own packages) imports: that runs too."""
    mods = modules(src, package)
    direct = direct_imports(mods, package)
    graph = {}
    for name, targets in direct.items():
        own = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 2)}
        full = set(targets)
        for t in targets:
            parts = t.split(".")
            for i in range(1, len(parts)):
                pkg = ".".join(parts[:i])
                if pkg not in own:
                    full |= direct.get(pkg, set())
        graph[name] = {t for t in full if t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        found.append(frozenset(comp))
    return found


def layer_of(module: str, layers=LAYERS) -> int | None:
    best, rank = -1, None
    for i, (_, prefixes) in enumerate(layers):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, rank = len(p), i
    return rank


def upward_imports(graph: dict[str, set[str]], layers=LAYERS) -> set[tuple[str, str]]:
    return {
        (m, t)
        for m, targets in graph.items()
        for t in targets
        if layer_of(m, layers) is not None
        and layer_of(t, layers) is not None
        and layer_of(t, layers) > layer_of(m, layers)
    }


# ------------------------------------------------------------------------- the package
@pytest.fixture(scope="module")
def graph():
    return import_graph(SRC, "noeflight")


def test_every_module_is_in_a_declared_layer(graph):
    assert [m for m in graph if layer_of(m) is None] == []


def test_no_import_cycle(graph):
    found = set(cycles(graph))
    assert found - KNOWN_CYCLES == set(), "import cycles"
    assert KNOWN_CYCLES - found == set(), "a known cycle is gone: delete it from KNOWN_CYCLES"


def test_nothing_imported_from_a_layer_above(graph):
    names = [n for n, _ in LAYERS]
    bad = upward_imports(graph)
    lines = [
        f"{m} ({names[layer_of(m)]}) imports {t} ({names[layer_of(t)]})"
        for m, t in sorted(bad - set(ALLOWED_UPWARD))
    ]
    assert lines == []
    assert set(ALLOWED_UPWARD) - bad == set(), "an allowed import is gone: delete it here"


def test_the_graph_sees_the_imports_it_must(graph):
    # direct, from-import of a module, inside a function, and through a package __init__
    assert "noeflight.control.autopilot" in graph["noeflight.sim.loop"]
    assert "noeflight.vehicle.trim" in graph["noeflight.world.build"]  # in a def
    assert "noeflight.world.prims" in graph["noeflight.world.obstacles"]  # from pkg import mod
    # scenario.errors is imported by world.build: the scenario package's __init__ runs too
    assert "noeflight.scenario.load" in graph["noeflight.world.build"]


# ------------------------------------------------------------------------- the checker itself
def _write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = root / "pkg" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root / "pkg"


def test_the_checker_finds_a_cycle_and_an_upward_import(tmp_path):
    src = _write(
        tmp_path,
        {
            "__init__.py": "",
            "low/__init__.py": "",
            "low/a.py": "def f():\n    from pkg.low import b\n",
            "low/b.py": "from pkg.low.a import f\n",
            "low/c.py": "import typing\nif typing.TYPE_CHECKING:\n    import pkg.high.d\n",
            "high/__init__.py": "from pkg.high.d import g\n",
            "high/h.py": "x = 1\n",
            "high/d.py": "from .. import low\ng = 1\n",
            "mid/e.py": "from pkg.high.h import x\n",
            "low/f.py": "import pkg.high.d\n",
        },
    )
    g = import_graph(src, "pkg")
    assert cycles(g) == [frozenset({"pkg.low.a", "pkg.low.b"})]
    layers = (("low", ("pkg.low",)), ("mid", ("pkg.mid",)), ("high", ("pkg.high", "pkg")))
    # c's import is only for type checking; e's import of h runs pkg/high/__init__, which
    # imports d
    assert upward_imports(g, layers) == {
        ("pkg.mid.e", "pkg.high.h"),
        ("pkg.mid.e", "pkg.high.d"),
        ("pkg.low.f", "pkg.high.d"),
    }
    assert layer_of("pkg.high.d", layers) == 2 and layer_of("pkg", layers) == 2
