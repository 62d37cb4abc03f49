"""The arrows point one way (docs/architecture.md, "Packages and the import rule" and "Layers"):

* rndf, maneuvers and controllers never import ssti_plan or each other, and use only their
  allowed third-party libraries;
* every module of the five packages sits in one layer of the table in docs/architecture.md and
  imports only its own layer or lower ones;
* no import cycle between modules.

Every import counts: module level, under ``if TYPE_CHECKING:`` and inside functions.
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ARCHITECTURE_MD = REPO / "docs" / "architecture.md"

ALLOWED = {
    "rndf": {"numpy", "shapely", "pyproj"},
    "maneuvers": {"numpy", "casadi", "shapely"},
    "controllers": {"numpy", "scipy", "osqp", "ruckig"},
}
OURS = ("rndf", "maneuvers", "controllers", "ssti_plan", "benchmarks")


def _imports(path: Path) -> set[str]:
    """The top-level names of every absolute import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


# ---- the checker ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Module:
    name: str  # dotted, a package by its own name (its __init__.py)
    path: Path
    is_package: bool


@dataclass(frozen=True)
class Edge:
    source: str
    target: str
    line: int


@dataclass(frozen=True)
class Layer:
    number: int
    name: str
    prefixes: tuple[str, ...]  # a module and its submodules; "X.__init__": the package X alone


def collect_modules(root: Path, packages: tuple[str, ...]) -> dict[str, Module]:
    mods: dict[str, Module] = {}
    for pkg in packages:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            if is_pkg:
                parts = parts[:-1]
            name = ".".join(parts)
            mods[name] = Module(name, f, is_pkg)
    return mods


def _resolve(name: str, mods: dict[str, Module]) -> str | None:
    """The module ``name`` or the nearest package of ours above it (``a.b.C`` -> ``a.b``)."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def import_edges(mod: Module, mods: dict[str, Module]) -> list[Edge]:
    """Every import of ``mod`` that names one of ``mods``, wherever it stands in the file."""
    tree = ast.parse(mod.path.read_text(encoding="utf-8"), filename=str(mod.path))
    package = mod.name if mod.is_package else mod.name.rpartition(".")[0]
    out: list[Edge] = []
    for node in ast.walk(tree):
        targets: list[str | None] = []
        if isinstance(node, ast.Import):
            targets = [_resolve(a.name, mods) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                src = ".".join(base + ([node.module] if node.module else []))
            else:
                src = node.module or ""
            # ``from a.b import c``: the module a.b.c when there is one, else a.b
            targets = [f"{src}.{a.name}" if f"{src}.{a.name}" in mods else _resolve(src, mods)
                       for a in node.names]
        out += [Edge(mod.name, t, node.lineno) for t in targets if t and t != mod.name]
    return out


def import_graph(mods: dict[str, Module]) -> dict[str, list[Edge]]:
    return {name: import_edges(m, mods) for name, m in mods.items()}


def find_cycles(graph: dict[str, list[Edge]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted({e.target for e in graph[root]})))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in graph:
                    continue
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted({e.target for e in graph[w]}))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on_stack.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    cycles.append(sorted(comp))
    return cycles


def parse_layers(markdown: str) -> list[Layer]:
    """The rows of the layer table: ``| N | name | `mod`, `mod` | what |``."""
    layers = []
    for line in markdown.splitlines():
        m = re.match(r"^\|\s*(\d+)\s*\|\s*([^|]+?)\s*\|([^|]*)\|", line)
        if m:
            prefixes = tuple(re.findall(r"`([A-Za-z_][\w.]*)`", m.group(3)))
            layers.append(Layer(int(m.group(1)), m.group(2), prefixes))
    return layers


def layer_of(module: str, layers: list[Layer]) -> Layer | None:
    best: tuple[int, Layer] | None = None
    for layer in layers:
        for p in layer.prefixes:
            if p.endswith(".__init__"):
                hit = module == p.removesuffix(".__init__")
            else:
                hit = module == p or module.startswith(p + ".")
            if hit and (best is None or len(p) > best[0]):
                best = (len(p), layer)
    return best[1] if best else None


def layer_violations(graph: dict[str, list[Edge]], layers: list[Layer]) -> list[str]:
    bad = []
    for name in sorted(graph):
        own = layer_of(name, layers)
        if own is None:
            bad.append(f"{name}: in no layer of the table")
            continue
        for e in graph[name]:
            to = layer_of(e.target, layers)
            if to is None:
                continue  # reported as its own module
            if own.number == 0:
                if e.target.split(".")[0] != name.split(".")[0]:
                    bad.append(f"{name}:{e.line} imports {e.target}: a library imports only "
                               "itself")
            elif to.number > own.number:
                bad.append(f"{name}:{e.line} (layer {own.number}, {own.name}) imports "
                           f"{e.target} (layer {to.number}, {to.name})")
    return bad


# ---- the project -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def graph() -> dict[str, list[Edge]]:
    return import_graph(collect_modules(REPO, OURS))


@pytest.fixture(scope="module")
def layers() -> list[Layer]:
    return parse_layers(ARCHITECTURE_MD.read_text(encoding="utf-8"))


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_library_packages_import_only_what_they_may(package: str) -> None:
    stdlib = set(sys.stdlib_module_names) | {"__future__"}
    files = sorted((REPO / package).rglob("*.py"))
    assert files, f"{package}/ has no modules"
    bad = []
    for f in files:
        for mod in _imports(f):
            if mod == package or mod in stdlib or mod in ALLOWED[package]:
                continue
            bad.append(f"{f.relative_to(REPO)} imports {mod}")
    assert not bad, "import rule broken:\n" + "\n".join(bad)


def test_no_import_cycle_between_modules(graph) -> None:
    assert len(graph) > 100  # every module of the five packages was read
    cycles = find_cycles(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_every_import_follows_the_layer_table(graph, layers) -> None:
    assert [la.number for la in layers] == list(range(8)), "the layer table did not parse"
    bad = layer_violations(graph, layers)
    assert not bad, "imports against docs/architecture.md's layer table:\n" + "\n".join(bad)


def test_the_nodes_never_import_the_simulator_or_the_front_ends(graph) -> None:
    nodes = ("ssti_plan.cim", "ssti_plan.behaviors", "ssti_plan.nodes", "ssti_plan.pipeline",
             "ssti_plan.verify", "ssti_plan.drive_plan", "ssti_plan.messages")
    above = ("ssti_plan.sim", "ssti_plan.cli", "ssti_plan.service", "ssti_plan.api")
    bad = [f"{e.source}:{e.line} imports {e.target}" for name, edges in graph.items()
           if name.startswith(nodes) for e in edges if e.target.startswith(above)]
    assert not bad, "\n".join(bad)


def test_no_module_calls_the_drive_planners_private_methods() -> None:
    """DrivePlanner's private methods are its own: the simulator, traffic, metrics and the
    generator use its public ``waypoint_station`` / ``node_xy`` / ``node_heading_rad``.
    (DrivePlanner is made of its steps' classes in ``drive_plan_*.py``: their private
    methods are its own too.)"""
    srcs = sorted((REPO / "ssti_plan").glob("drive_plan*.py"))
    private: set[str] = set()
    for src in srcs:
        for cls in ast.parse(src.read_text(encoding="utf-8")).body:
            if isinstance(cls, ast.ClassDef) and not cls.name.startswith("_"):
                private |= {n.name for n in cls.body if isinstance(n, ast.FunctionDef)
                            and n.name.startswith("_") and not n.name.startswith("__")}
    assert {"_exit", "_zone_link", "_lane_change", "_along"} <= private  # the classes were read
    bad = []
    for f in sorted((REPO / "ssti_plan").rglob("*.py")):
        if f in srcs:
            continue
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Attribute) and node.attr in private
                    and not (isinstance(node.value, ast.Name) and node.value.id == "self")):
                bad.append(f"{f.relative_to(REPO)}:{node.lineno} .{node.attr}")
    assert not bad, "\n".join(bad)


# ---- the checker catches what it should --------------------------------------------------------
TABLE = """
| layer | name | modules | what |
|---|---|---|---|
| 0 | libraries | `lib` | a library |
| 1 | low | `app.low`, `app.types` | |
| 2 | high | `app.high`, `app.__init__` | |
"""


EMPTY = ("lib/__init__.py", "app/__init__.py", "app/types.py", "app/low.py", "app/high.py")


def _package(tmp_path: Path, files: dict[str, str]) -> dict[str, list[Edge]]:
    """A package ``app`` and a library ``lib`` of the given files (the others of EMPTY empty)."""
    for rel, text in {**dict.fromkeys(EMPTY, ""), **files}.items():
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return import_graph(collect_modules(tmp_path, ("lib", "app")))


def test_a_clean_synthetic_package_passes(tmp_path: Path) -> None:
    g = _package(tmp_path, {
        "lib/__init__.py": "import numpy\n",
        "app/__init__.py": "from app.high import run\n",
        "app/types.py": "X = 1\n",
        "app/low.py": "from app.types import X\nimport lib\n",
        "app/high.py": "from . import low\nfrom .types import X\n",
    })
    assert {e.target for e in g["app.high"]} == {"app.low", "app.types"}
    assert find_cycles(g) == []
    assert layer_violations(g, parse_layers(TABLE)) == []


def test_the_checker_catches_an_upward_import_in_a_function(tmp_path: Path) -> None:
    g = _package(tmp_path, {
        "app/low.py": "def f():\n    from app.high import g\n    return g\n",
        "app/high.py": "from app.low import f\n",
    })
    bad = layer_violations(g, parse_layers(TABLE))
    assert bad == ["app.low:2 (layer 1, low) imports app.high (layer 2, high)"]
    assert find_cycles(g) == [["app.high", "app.low"]]


def test_the_checker_catches_type_checking_imports_and_libraries(tmp_path: Path) -> None:
    g = _package(tmp_path, {
        "lib/__init__.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                           "    from app.types import X\n",
        "app/types.py": "import app.low\n",
        "app/low.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                      "    from app import types\n",
        "app/stray.py": "",
    })
    bad = layer_violations(g, parse_layers(TABLE))
    assert "lib:3 imports app.types: a library imports only itself" in bad
    assert "app.stray: in no layer of the table" in bad
    # app.__init__ places the package alone; app.types is placed by its own row
    assert "app: in no layer of the table" not in bad
    assert not any(b.startswith("app.types") for b in bad)
    assert find_cycles(g) == [["app.low", "app.types"]]


def test_rule_checker_catches_a_violation(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import os\nfrom ssti_plan.config import Config\nimport casadi as ca\n")
    assert _imports(f) == {"os", "ssti_plan", "casadi"}
    assert set(OURS) & _imports(f) == {"ssti_plan"}
