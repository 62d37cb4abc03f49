"""Fixtures of the routing tests: maps are parsed and their planners built once per session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import rndf
from ssti_plan.routing import RoutePlanner

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tinymap helper
from tinymap import tiny  # noqa: E402

SHARED = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def tiny_net() -> rndf.RoadNetwork:
    return tiny()


@pytest.fixture(scope="session")
def tiny_planner(tiny_net: rndf.RoadNetwork) -> RoutePlanner:
    return RoutePlanner(tiny_net)


@pytest.fixture(scope="session")
def sample_planner() -> RoutePlanner:
    return RoutePlanner(rndf.load_builtin("darpa_sample"), mission=rndf.load_builtin("darpa_sample_mdf"))


@pytest.fixture(scope="session")
def ucfe_net() -> rndf.RoadNetwork:
    return rndf.load_builtin("ucfe")
