"""CommonRoad import: the lanelet network, the planning problem and the obstacles against
commonroad-io's own reading of the same files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tests.interop.data import COMMONROAD_FILES, requires_commonroad

pytestmark = requires_commonroad

#: files whose first planning problem has a goal position (the others: a time-only goal in
#: ARG_Carcarana and DEU_A9, no planning problem in DEU_Starnberg)
WITH_GOAL = ("USA_Lanker-1_1_T-1", "USA_Peach-4_8_T-1", "USA_US101-3_3_T-1")


def _read(path: Path):
    from ssti_plan.interop.commonroad_map import read_commonroad

    return read_commonroad(path)


def _region(shape):
    """The shapely region of a CommonRoad goal shape (a group: the union of its parts)."""
    from shapely.ops import unary_union

    parts = getattr(shape, "shapes", None)
    return unary_union([_region(x) for x in parts]) if parts is not None else shape.shapely_object


@pytest.mark.parametrize("path", COMMONROAD_FILES, ids=lambda p: p.stem)
def test_every_lanelet_network_loads(path: Path) -> None:
    from ssti_plan.interop.commonroad_map import NOT_FOR_CARS
    from ssti_plan.interop.commonroad_scenario import load_commonroad_map

    imported = load_commonroad_map(path)
    scenario, _ = _read(path)
    net = scenario.lanelet_network
    drivable = {ll.lanelet_id for ll in net.lanelets
                if not ({t.value for t in ll.lanelet_type} & NOT_FOR_CARS)}
    assert {int(k) for k in imported.lane_of} == drivable
    for ll in net.lanelets:
        if ll.lanelet_id not in drivable:
            continue
        lane = imported.network.lane(imported.lane_of[str(ll.lanelet_id)])
        c = np.asarray(ll.center_vertices)[:, :2]
        assert (lane.waypoints[0].x_m, lane.waypoints[0].y_m) == pytest.approx(tuple(c[0]))
        assert (lane.waypoints[-1].x_m, lane.waypoints[-1].y_m) == pytest.approx(tuple(c[-1]))
        # successors are exits, neighbours the same lanes in the routing relations
        assert {int(imported.lanelet_of[e.to_id.lane_id]) for e in lane.exits} == \
            set(ll.successor) & drivable
        assert imported.bounds[lane.id].left_m == pytest.approx(
            np.asarray(ll.left_vertices)[:, :2])


@pytest.mark.parametrize("path", COMMONROAD_FILES, ids=lambda p: p.stem)
def test_lane_changes_only_onto_same_direction_neighbours(path: Path) -> None:
    from ssti_plan.interop.commonroad_scenario import load_commonroad_map

    imported = load_commonroad_map(path)
    scenario, _ = _read(path)
    net = scenario.lanelet_network
    for lane in imported.network.lanes():
        ll = net.find_lanelet_by_id(int(imported.lanelet_of[lane.id]))
        for e in lane.extensions:
            if e.keyword != "lane_change_to":
                continue
            other = int(imported.lanelet_of[type(lane.id).parse(e.values[0])])
            assert (other == ll.adj_left and ll.adj_left_same_direction) or \
                (other == ll.adj_right and ll.adj_right_same_direction)


def test_speed_limits_come_from_max_speed_signs(commonroad_files: list[Path]) -> None:
    from ssti_plan.interop.commonroad_scenario import load_commonroad_map

    imported = load_commonroad_map(next(p for p in commonroad_files if "DEU_A9" in p.name))
    # every lanelet of the A9 scenario carries sign 274 (max speed) with 27.78 m/s
    assert set(imported.speed_limits_mps.values()) == {27.78}


@pytest.mark.parametrize("stem", WITH_GOAL)
def test_planning_problem_becomes_start_goal_and_traffic(stem: str,
                                                         commonroad_files: list[Path]) -> None:
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario
    from ssti_plan.sim.scenario import Recorded
    from ssti_plan.sim.traffic import RecordedTrack

    path = next(p for p in commonroad_files if p.stem == stem)
    imp = load_commonroad_scenario(path)
    scenario, problems = _read(path)
    pp = problems.planning_problem_dict[imp.problem_id]
    st = imp.scenario.start
    # CommonRoad's position is the car's centre, ours the rear axle 1.4 m behind it
    yaw = pp.initial_state.orientation
    assert (st.x_m + 1.4 * math.cos(yaw), st.y_m + 1.4 * math.sin(yaw), st.yaw_rad) == \
        pytest.approx((pp.initial_state.position[0], pp.initial_state.position[1], yaw))
    assert st.v_mps == pytest.approx(pp.initial_state.velocity)
    # checkpoint 1 in the goal region (a vertex put there), checkpoint 2 past it
    assert imp.scenario.mission == (1, 2)
    net = imp.imported.network
    goal = net.waypoint(net.checkpoint(1))
    from shapely.geometry import Point

    region = _region(pp.goal.state_list[0].position)
    assert region.distance(Point(goal.x_m, goal.y_m)) < 0.6
    past = net.waypoint(net.checkpoint(2))
    assert math.hypot(past.x_m - goal.x_m, past.y_m - goal.y_m) > 5.0
    assert len(imp.scenario.traffic) == len(scenario.dynamic_obstacles) + len(
        scenario.static_obstacles)
    # a recorded vehicle is where commonroad-io says the obstacle is, at every time step
    for ob in scenario.dynamic_obstacles:
        entry = next(t for t in imp.scenario.traffic if t.id == f"cr{ob.obstacle_id}")
        assert isinstance(entry, Recorded)
        track = RecordedTrack.of(entry)
        n = len(ob.prediction.trajectory.state_list)
        for k in sorted({0, 1, n // 2, n}):
            ref = ob.state_at_time(ob.initial_state.time_step + k)
            box = track.box((ob.initial_state.time_step + k) * scenario.dt)
            assert box is not None
            assert (box.x_m, box.y_m) == pytest.approx(tuple(ref.position), abs=1e-9)
            assert math.cos(box.yaw_rad - ref.orientation) == pytest.approx(1.0)
        # after its last state it has left the map
        assert track.box((ob.initial_state.time_step + n + 1) * scenario.dt) is None
        assert (entry.length_m, entry.width_m) == pytest.approx(
            (ob.obstacle_shape.length, ob.obstacle_shape.width))


@pytest.mark.parametrize("stem,why", [("ARG_Carcarana-4_5_T-1", "no position"),
                                      ("DEU_A9-3_1_T-1", "no position"),
                                      ("DEU_Starnberg-1_1_T-1", "no planning problem")])
def test_scenarios_without_a_goal_position_say_why(stem: str, why: str,
                                                   commonroad_files: list[Path]) -> None:
    from ssti_plan.interop import ImportFileError
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario

    path = next(p for p in commonroad_files if p.stem == stem)
    with pytest.raises(ImportFileError, match=why) as err:
        load_commonroad_scenario(path)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("stem", ("USA_Lanker-1_1_T-1", "USA_US101-3_3_T-1"))
def test_goal_is_routable_from_the_initial_state(stem: str,
                                                 commonroad_files: list[Path]) -> None:
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario
    from ssti_plan.routing import Pose, RoutePlanner

    imp = load_commonroad_scenario(next(p for p in commonroad_files if p.stem == stem))
    net = imp.imported.network
    st = imp.scenario.start
    route = RoutePlanner(net).route(Pose(st.x_m, st.y_m, st.yaw_rad), net.checkpoint(1))
    goal = net.waypoint(net.checkpoint(1))
    # the route starts at the pose's foot on its lane (the pose is a little off the centreline)
    assert route.length_m >= math.hypot(goal.x_m - st.x_m, goal.y_m - st.y_m) - 0.5
