"""Debris just before a lane's last waypoint, where the lane beside ends earlier (surprise
seed 9012).

DARPA sample: the route from 6.2.9 leaves segment 6 at 6.2.13 for 7.1.1 (checkpoint 9 is
3.2.8). Lane 6.1 runs beside 6.2 but ends at 6.1.13, 8 m short of 6.2.13, so 6.2.13 alone
was a run of its own with nothing beside it: a stretch of no length in the MLR. Debris 1-4 m
before 6.2.13 fell in that empty stretch; the CIM took it for a blockage on the road after
the exit, waited 20 s, and reported the mission unreachable ("the start 6.2.13 is
excluded"). Now the last waypoint belongs to the stretch before it: the car sees all lanes
blocked (too close for a change into 6.1), backs up, finds no room before the exit, and
reroutes through 6.1.13 -> 8.1.1 to the checkpoint."""

from __future__ import annotations

import pytest
import yaml

from rndf import LaneId
from ssti_plan.config import load_config
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.routing import RoutePlanner
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation
from tests.cim.scenario_runs import assert_rerouted_around


def _scenario(seed: int, before: float, lat: float, appear: float):
    """The closed-loop case: from 6.2.9 to checkpoint 9, debris ``before`` m before 6.2.13,
    ``lat`` m left of the lane centre, appearing within ``appear`` m."""
    debris = {"kind": "static", "id": "debris", "waypoint": "6.2.13", "offset_m": -before,
              "lateral_m": lat, "length_m": 1.0, "width_m": 1.5, "appear_within_m": appear}
    doc = {"name": "debris-before-the-lane-end", "map": "darpa_sample", "seed": seed,
           "description": f"debris on 6.2 {before} m before its last waypoint 6.2.13",
           "start": {"waypoint": "6.2.9"}, "mission": [9], "end": {"time_limit_s": 90},
           "traffic": [debris]}
    return parse_scenario(yaml.safe_dump(doc))


def test_a_lane_s_last_waypoint_is_no_stretch_of_its_own() -> None:
    import rndf

    planner = RoutePlanner(rndf.load_builtin("darpa_sample"))
    m = MultiLaneRoute.build(planner.graph, planner.route("6.2.9", "3.2.8"))
    for ml in m.lanes:
        if ml.role == "route" and ml.lane is not None:
            assert abs(ml.s_end_m - ml.s_start_m) > 1.0, ml
    first = m[m.route_order[0]]
    assert first.lane == LaneId(6, 2) and first.s_end_m == pytest.approx(first.exit_s_m)


@pytest.mark.parametrize("seed,before,lat,appear", [(0, 2.3, -0.1, 19.4), (1, 1.5, 0.3, 24.0),
                                                    (2, 3.5, 0.0, 30.0)])
def test_debris_before_the_lane_end_is_rerouted_around(seed: int, before: float, lat: float,
                                                       appear: float) -> None:
    sc = _scenario(seed, before, lat, appear)
    res = Simulation(sc, load_config().config).run()
    assert_rerouted_around(res, "6.2.13")
    # the car left segment 6 through 6.1's end, not past the debris
    assert any(e.kind == "turn" and e.where.startswith("6.1.13") for e in res.events), \
        [e.kind for e in res.events]
