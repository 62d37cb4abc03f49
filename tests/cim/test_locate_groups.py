"""The CIM keeps its place on the MLR when the car passes several short groups while in none
of them (campaign seed 2035, Victorville: route lane changes on segment 12, a connector group
of zero length, then a turn): the Navigator stayed on group 1 while the car drove on to
group 7, blind to everything, and stood behind a barrier just after a double left turn for
480 s. Now it finds the group ahead that the car is inside (heading along it), declares the
barrier a blockage after the stopped-lead timeout, backs up and changes lanes around it.
Runs on the shared corpus (skipped without it), with two LIDAR seeds."""

from __future__ import annotations

import pytest

from tests.cim.scenario_runs import run_scenario
from tests.routing.shared_maps import SHARED_RNDF, shared_map

MAP = "cornell_victorville_1.2.rndf"

SCENARIO = """\
name: victorville-blind-groups
map: {rndf}
mission: [15]
start: {{waypoint: 12.14.307}}
end: {{time_limit_s: 300}}
traffic:
  - {{kind: static, id: barrier, x_m: -913.836, y_m: 645.53, yaw_rad: 2.36753,
      length_m: 1.0, width_m: 3.0}}
"""


@pytest.mark.parametrize("seed", [0, 1])
def test_the_cim_follows_the_car_past_short_groups(seed, tmp_path):
    shared_map(MAP)  # skips cleanly without the shared corpus
    path = tmp_path / "victorville.yaml"
    path.write_text(SCENARIO.format(rndf=SHARED_RNDF / MAP), "utf-8")
    _, res = run_scenario(path, seed=seed)
    kinds = [(e.kind, e.where) for e in res.events]
    assert res.outcome == "completed", kinds
    assert res.collisions == 0 and res.road_violations == 0, kinds
    # the CIM saw the barrier (it was blind before: no CIM event after the first turn)
    assert any(k in ("back_up", "blocked", "lane_change", "reroute") and t > 70.0
               for k, t in ((e.kind, e.t_s) for e in res.events)), kinds
    assert res.sim_time_s < 200.0


def test_a_lane_that_loops_onto_itself_keeps_its_first_stretch():
    # Victorville 64.1 exits from its last waypoint to its own first one; a route from
    # 64.1.49 round the loop has two stretches of 64.1. Making consecutive stretches of one
    # lane contiguous set the first one's end to the second one's start, station 0: the
    # first stretch was empty, the car was in no lane, and the CIM never decided anything
    # (campaign seed 2077: 476 s behind a parked car).
    from rndf import WaypointId
    from ssti_plan.mlr import MultiLaneRoute
    from ssti_plan.routing import RoutePlanner

    net = shared_map(MAP)
    routes = RoutePlanner(net)
    route = routes.route(WaypointId.parse("64.1.49"), WaypointId.parse("64.1.10"))
    mlr = MultiLaneRoute.build(routes.graph, route)
    first = [ml for ml in mlr.lanes if str(ml.lane) == "64.1" and ml.role == "route"]
    assert len(first) >= 2
    a = first[0]
    assert a.s_end_m - a.s_start_m > 100.0, (a.s_start_m, a.s_end_m)
    w = net.waypoint(WaypointId.parse("64.1.55"))
    loc = mlr.locate(w.x_m, w.y_m, group=a.group)
    assert loc.inside and mlr[loc.index].lane == a.lane


def test_backing_up_into_the_lane_before_the_route_entered_it_keeps_the_cim_on_it(tmp_path):
    # campaign seed 3073 (UT Austin): the route turned into 4.2 at 4.2.8, a barrier stood
    # ahead, and the back-up ended on 4.2 before the route's stretch; the CIM took the car
    # for one in the route's later group where 4.2 is an opposing lane (the route comes back
    # on 4.1) and stood 540 s. Now it turns around and reroutes.
    import yaml

    from ssti_plan.sim.generate import generate

    shared_map("utaustin_prc_large.rndf")
    gen = generate(3073).doc  # the same seed gives the same scenario
    assert gen["map"].endswith("utaustin_prc_large.rndf") and gen["start"]["waypoint"] == "1.2.14"
    path = tmp_path / "ut.yaml"
    path.write_text(yaml.safe_dump(gen), "utf-8")
    _, res = run_scenario(path, seed=0)
    kinds = [(e.kind, e.where) for e in res.events]
    assert res.outcome == "completed", kinds
    assert res.collisions == 0 and res.road_violations == 0, kinds
    assert any(e.kind == "k_turn" for e in res.events) and any(
        e.kind == "reroute" for e in res.events), kinds
