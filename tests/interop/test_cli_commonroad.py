"""``ssti-plan commonroad solve|export`` and ``ssti-plan run FILE.xml``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ssti_plan.cli import main
from tests.interop.data import requires_commonroad

pytestmark = requires_commonroad


def test_solve_writes_a_solution_commonroad_reads(commonroad_files: list[Path], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    from commonroad.common.solution import CommonRoadSolutionReader

    us101 = next(p for p in commonroad_files if "US101" in p.name)
    out = tmp_path / "sol.xml"
    assert main(["commonroad", "solve", str(us101), "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["outcome"] == "completed" and doc["collisions"] == 0
    sol = CommonRoadSolutionReader.open(str(out))
    assert len(sol.planning_problem_solutions[0].trajectory.state_list) == doc["states"]


def test_solve_a_map_without_planning_problem_exits_2(commonroad_files: list[Path],
                                                     tmp_path: Path,
                                                     capsys: pytest.CaptureFixture) -> None:
    starnberg = next(p for p in commonroad_files if "Starnberg" in p.name)
    assert main(["commonroad", "solve", str(starnberg), "-o", str(tmp_path / "s.xml")]) == 2
    err = capsys.readouterr().err
    assert "Starnberg" in err and "no planning problem" in err


def test_export_a_builtin_scenario(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "fl.xml"
    assert main(["commonroad", "export", "follow_lead", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["dynamic_obstacles"] == 1 and doc["lanelets"] > doc["connectors"] > 0
    assert out.read_text(encoding="utf-8").lstrip().startswith("<?xml")


def test_run_takes_a_commonroad_scenario(commonroad_files: list[Path], tmp_path: Path,
                                         capsys: pytest.CaptureFixture) -> None:
    us101 = next(p for p in commonroad_files if "US101" in p.name)
    assert main(["run", str(us101), "--out", str(tmp_path / "run"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["outcome"] == "completed" and doc["collisions"] == 0
    assert doc["road_violations"] == 0
