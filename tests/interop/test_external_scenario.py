"""A CommonRoad scenario that is not one of the project's files (issue 18: "a CommonRoad
scenario not in the project is run against the result"): built from a seed with commonroad-io
(tests/interop/external.py: 2 or 3 lanes, straight or curved, a parked car in the car's lane, a
recorded car beside it, a 50 km/h limit), written to XML, run as a user runs one (``ssti-plan
commonroad solve FILE.xml -o SOLUTION.xml``), and the solution judged by CommonRoad's
drivability checker. The layouts are drawn, not tuned: what fails is reported (docs/interop.md,
"A scenario from elsewhere") and marked, not hidden."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import pytest

from tests.interop import external as X
from tests.interop.data import requires_commonroad
from tests.interop.judge import judge

pytestmark = requires_commonroad

#: seed 1 collided until the route's lane changes were held where a moving car can still stop
#: (behaviors/route_change.py, too_late_to_hold): the goal lies in the middle of 3 lanes and
#: the mission's change began at the start waypoint at 8 m/s, beside the recorded car
SEEDS = [0, 1, 2]


@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory) -> dict[int, dict[str, Any]]:
    """Each seed's scenario written, solved through the command line, read back and judged."""
    from commonroad.common.solution import CommonRoadSolutionReader

    from ssti_plan.cli import main
    from ssti_plan.interop.commonroad_map import read_commonroad

    folder = tmp_path_factory.mktemp("external")
    out: dict[int, dict[str, Any]] = {}
    for seed in (0, 1, 2):
        lay = X.layout(seed)
        xml = X.write(lay, folder / f"ssti18_seed{seed}.xml")
        sol_file = folder / f"ssti18_seed{seed}_solution.xml"
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(["commonroad", "solve", str(xml), "-o", str(sol_file), "--json"])
        doc = json.loads(buf.getvalue())
        cr, problems = read_commonroad(xml)
        sol = CommonRoadSolutionReader.open(str(sol_file))
        out[seed] = {"layout": lay, "xml": xml, "code": code, "run": doc,
                     "verdict": judge(cr, problems, sol)}
    return out


def test_the_seeds_vary_the_layout() -> None:
    lays = [X.layout(s) for s in (0, 1, 2)]
    assert {lay.lanes for lay in lays} == {2, 3}
    assert sorted((lay.curvature_pm > 0) - (lay.curvature_pm < 0) for lay in lays) == [-1, 0, 1]
    assert len({round(lay.parked_s_m) for lay in lays}) == 3


@pytest.mark.parametrize("seed", (0, 1, 2))
def test_our_importer_reads_what_was_built(seed: int, tmp_path: Path) -> None:
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario
    from ssti_plan.interop.summary import summary_of

    lay = X.layout(seed)
    imp = load_commonroad_scenario(X.write(lay, tmp_path / "s.xml"))
    info = summary_of(imp.imported)
    assert info["lanes"] == 2 * lay.lanes and info["segments"] == 2
    assert info["lane_changes"] == 2 * 2 * (lay.lanes - 1)   # both ways, both lanelet rows
    assert info["speed_limits_distinct_mps"] == [X.SPEED_LIMIT_MPS]
    kinds = sorted(type(t).__name__ for t in imp.scenario.traffic)
    assert kinds == ["Recorded", "StaticObstacle"]
    assert imp.scenario.mission == (1, 2) and imp.scenario.end.time_limit_s == X.TIME_LIMIT_S


@pytest.mark.parametrize("seed", SEEDS)
def test_external_scenario_is_driven_and_judged_drivable(seed: int, solved) -> None:
    r = solved[seed]
    run, v = r["run"], r["verdict"]
    assert r["code"] == 0 and run["outcome"] == "completed", (r["layout"].describe(), run)
    assert run["collisions"] == 0 and run["road_violations"] == 0, (r["layout"].describe(), run)
    assert v.starts_at_initial_state and v.feasible, v.describe()
    assert not v.road_boundary_hit and not v.obstacle_hit, v.describe()
    assert v.goal_reached, v.describe()


@pytest.mark.parametrize("seed", (0, 1, 2))
def test_both_judges_agree(seed: int, solved) -> None:
    """Whatever the outcome, CommonRoad's checker sees the collisions and the road-edge
    contacts our simulator counts, and the exported motion is kinematically feasible."""
    r = solved[seed]
    run, v = r["run"], r["verdict"]
    assert v.obstacle_hit == (run["collisions"] > 0), (v.describe(), run)
    assert v.road_boundary_hit == (run["road_violations"] > 0), (v.describe(), run)
    assert v.starts_at_initial_state and v.feasible, v.describe()


def test_a_planner_on_the_imported_map_drives_at_its_speed_limit(tmp_path: Path) -> None:
    """The Planner API on a CommonRoad map with no MDF takes the map's own speed limit (50
    km/h) for its routes and drive plans, as the simulator and the service's drives do; it
    used the 10 mph default."""
    import numpy as np

    from ssti_plan import Planner

    xml = X.write(X.layout(2), tmp_path / "s.xml")
    p = Planner(map=str(xml))
    p.load_mission([1, 2])
    out = p.mission()
    assert out.ok and out.route is not None
    r = out.route
    assert r.length_m / r.travel_time_s == pytest.approx(X.SPEED_LIMIT_MPS, rel=0.15)
    p.start_drive()
    session = p._drive  # noqa: SLF001 (the drive session's plan, which step() drives)
    assert session is not None
    plan = session.plan
    caps = np.concatenate([np.asarray(run.v_cap_mps) for run in plan.runs])
    assert float(np.max(caps)) == pytest.approx(X.SPEED_LIMIT_MPS, abs=0.05)
