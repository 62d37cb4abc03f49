"""The arrows point one way: rndf, maneuvers and controllers never import ssti_plan or each
other, and use only their allowed third-party libraries (docs/architecture.md)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

ALLOWED = {
    "rndf": {"numpy", "shapely", "pyproj"},
    "maneuvers": {"numpy", "casadi", "shapely"},
    "controllers": {"numpy", "scipy", "osqp", "ruckig"},
}
OURS = {"rndf", "maneuvers", "controllers", "ssti_plan", "benchmarks"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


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


def test_rule_checker_catches_a_violation(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import os\nfrom ssti_plan.config import Config\nimport casadi as ca\n")
    assert _imports(f) == {"os", "ssti_plan", "casadi"}
    assert OURS & _imports(f) == {"ssti_plan"}
