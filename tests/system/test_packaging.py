"""Packaging (issue 19.7): the version from the package metadata on ``ssti-plan --version`` and
``python -m ssti_plan --version``, ``python -m ssti_plan`` as the command, a PEP 639 licence
with its file, ``py.typed`` markers shipped as package data, and the ``distributed`` extra
naming what the Ray engines import."""

from __future__ import annotations

import ast
import importlib.metadata
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import ssti_plan
from ssti_plan.cli import EXIT_OK, main

REPO = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
VERSION = importlib.metadata.version("ssti-plan")


def _python_m(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ssti_plan", *args], capture_output=True,
                          text=True, cwd=REPO, timeout=300)


def test_the_version_is_the_package_metadata() -> None:
    assert ssti_plan.__version__ == VERSION == PYPROJECT["project"]["version"]


def test_ssti_plan_version_flag(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"ssti-plan {VERSION}\n"


def test_python_m_ssti_plan_version() -> None:
    done = _python_m("--version")
    assert done.returncode == 0, done.stderr
    assert done.stdout == f"ssti-plan {VERSION}\n"


def test_python_m_ssti_plan_is_the_command() -> None:
    done = _python_m("map", "info", "darpa_sample", "--json")
    assert done.returncode == EXIT_OK, done.stderr
    doc = json.loads(done.stdout)
    assert json.dumps(doc).count("Sample_RNDF") >= 1
    bad = _python_m("no-such-command")
    assert bad.returncode == 2 and "no-such-command" in bad.stderr


def test_pep_639_licence_and_its_file() -> None:
    project = PYPROJECT["project"]
    assert project["license"] == "Apache-2.0"  # an SPDX expression, not a table
    assert project["license-files"] == ["LICENSE"]
    text = (REPO / "LICENSE").read_text(encoding="utf-8")
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert not any(c.startswith("License ::") for c in project["classifiers"])  # PEP 639
    assert "Typing :: Typed" in project["classifiers"]
    build = PYPROJECT["build-system"]["requires"]
    assert build == ["setuptools>=77.0.3"]  # the first setuptools with PEP 639


@pytest.mark.parametrize("package", ["ssti_plan", "rndf", "maneuvers", "controllers"])
def test_py_typed_is_there_and_shipped(package: str) -> None:
    assert (REPO / package / "py.typed").is_file()
    assert "py.typed" in PYPROJECT["tool"]["setuptools"]["package-data"][package]


def test_the_distributed_extra_is_what_the_ray_engines_import() -> None:
    extra = PYPROJECT["project"]["optional-dependencies"]["distributed"]
    assert [r.split(">")[0] for r in extra] == ["ray"]
    imported = set()
    for f in (REPO / "ssti_plan" / "sim" / "sweep.py", REPO / "benchmarks" / "blockages.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                imported |= {a.name for a in node.names if a.name.split(".")[0] == "ray"}
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ray"):
                imported.add(node.module)
    assert imported == {"ray"}  # Ray core: no ray[default] / dashboard modules needed
