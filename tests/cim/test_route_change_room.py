"""Where the route's own lane changes are made, and that a moving car can still hold them.

The route's lane change is the graph's shortest: Dijkstra takes the first waypoint of the next
lane that the shortest change reaches. On a map with waypoints 2 m apart (a Lanelet2 or
CommonRoad import) the drive plan used to make it exactly there, 11 m long at 8 m/s and
driven slower, from where the car stood. Now a change with road beyond its waypoint ends
further along the lane it goes into, at its comfortable length (the paper: "longer, smoother
changes at speed"); a checkpoint, a stop or a turn on that lane bounds it.

A plan made while the car moves (at the mission's start, after a change was given up) puts its
first change where the hold before it can still stop the car (``change_after_m``); the CIM
replans so when the change it holds starts nearer than the car can stop (external CommonRoad
seed 1 merged into the recorded car beside it that way)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from maneuvers import lane_change_length
from rndf import WaypointId
from ssti_plan.behaviors.route_change import (
    RouteChangeHold,
    change_after_m,
    too_late_to_hold,
)
from ssti_plan.config import adapters, load_config
from ssti_plan.drive_plan import DrivePlanner, Mark, PlanError
from ssti_plan.routing import Pose, RoutePlanner
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation

CFG = load_config().config
VEH = adapters.vehicle_params(CFG)
SPACING_M = 2.0
N_WP = 151
LANE_W_M = 12 * 0.3048
LIMIT_MPH = 22  # 9.8 m/s
R0_M = 600.0


def _map(checkpoints: dict[str, int]) -> rndf.RoadNetwork:
    """Two lanes curving gently left about (0, R0): 1.1 on the outside through (0, 0), 1.2
    inside it through (0, 3.66), waypoints every 2 m over 300 m (0.5 rad). The inside lane is
    the shorter, so the shortest route changes into it as early as it can."""
    lanes = []
    for k, r in ((1, R0_M), (2, R0_M - LANE_W_M)):
        extra = [f"checkpoint\t{w}\t{c}" for w, c in checkpoints.items()
                 if w.startswith(f"1.{k}.")]
        th = SPACING_M * np.arange(N_WP) / R0_M
        pts = [f"1.{k}.{i + 1}\t{r * math.sin(t):.3f}\t{R0_M - r * math.cos(t):.3f}"
               for i, t in enumerate(th)]
        lanes.append("\n".join([f"lane\t1.{k}", f"num_waypoints\t{N_WP}", "lane_width\t12",
                                *extra, *pts, "end_lane"]))
    text = "\n".join(["RNDF_name\tdense", "num_segments\t1", "num_zones\t0",
                      "format_version\t1.0", "segment\t1", "num_lanes\t2", *lanes,
                      "end_segment", "end_file", ""])
    net = rndf.parse_rndf(text, filename="dense.rndf")
    assert isinstance(net, rndf.RoadNetwork)
    return net


def _off_lane_m(run, r_m: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Each path point's distance from the lane arc of radius ``r_m`` [m]."""
    x, y = np.asarray(run.path.x_m), np.asarray(run.path.y_m)
    return np.abs(np.hypot(x, y - R0_M) - r_m)


def _mission(checkpoints: list[int]) -> rndf.Mission:
    text = "\n".join(["MDF_name\tdense_mission", "RNDF\tdense", "format_version\t1.0",
                      "checkpoints", f"num_checkpoints\t{len(checkpoints)}",
                      *map(str, checkpoints), "end_checkpoints", "speed_limits",
                      "num_speed_limits\t1", f"1\t0\t{LIMIT_MPH}", "end_speed_limits",
                      "end_file", ""])
    mdf = rndf.parse_mdf(text, filename="dense.mdf")
    assert isinstance(mdf, rndf.Mission)
    return mdf


def _plan(checkpoints: dict[str, int], goal: str, start: Pose,
          after_m: float = 0.0):  # type: ignore[no-untyped-def]
    net = _map(checkpoints)
    mission = _mission([checkpoints[goal]])
    route = RoutePlanner(net, mission=mission).route(start, WaypointId.parse(goal))
    plan = DrivePlanner(net, mission, VEH).plan(
        route, start_xy_yaw=(start.x_m, start.y_m, start.yaw_rad), change_after_m=after_m)
    run = plan.runs[0]
    (mark,) = run.marks_of("lane_change")
    return run, mark


def _caps_in(run, mark: Mark) -> np.ndarray:  # type: ignore[no-untyped-def]
    s = run.path.s_m
    assert mark.end_s_m is not None
    return np.asarray(run.v_cap_mps)[(s >= mark.s_m) & (s <= mark.end_s_m)]


def test_a_change_with_road_beyond_gets_its_comfortable_length_at_the_limit() -> None:
    limit = LIMIT_MPH * 0.44704
    run, mark = _plan({"1.2.140": 1}, "1.2.140", Pose(1.0, 0.0, 0.0))
    need = lane_change_length(limit, LANE_W_M, VEH).comfortable_m
    assert mark.end_s_m is not None
    assert mark.end_s_m - mark.s_m == pytest.approx(need, abs=2.0)
    assert float(np.min(_caps_in(run, mark))) == pytest.approx(limit, rel=0.02)
    # the path: on 1.1 up to the change, on 1.2 after it, and sideways only inside it
    s = run.path.s_m
    assert np.all(_off_lane_m(run, R0_M)[s < mark.s_m - 0.5] < 0.05)
    assert np.all(_off_lane_m(run, R0_M - LANE_W_M)[s > mark.end_s_m + 0.5] < 0.05)
    assert mark.s_m < 1.0   # from where the car is: the route changes as early as it can


def test_a_checkpoint_nearer_than_the_comfortable_length_ends_the_change_there() -> None:
    """The stretch stops at a checkpoint on the lane it goes into: the change ends at the
    checkpoint (half the comfortable length away; the route changes into 1.2 well before it),
    shorter than comfortable, and the car drives it below the limit."""
    limit = LIMIT_MPH * 0.44704
    short = lane_change_length(limit, LANE_W_M, VEH).comfortable_m * 0.5
    goal = f"1.2.{int(short / SPACING_M) + 2}"
    run, mark = _plan({goal: 1}, goal, Pose(1.0, 0.0, 0.0))
    assert mark.end_s_m is not None
    gx, gy = float(run.path.x_m[-1]), float(run.path.y_m[-1])
    assert math.hypot(gx - float(run.path.sample(mark.end_s_m)[0]),
                      gy - float(run.path.sample(mark.end_s_m)[1])) < 1.0
    assert float(np.min(_caps_in(run, mark))) < 0.9 * limit


@pytest.mark.parametrize("after_m", [8.0, 23.0, 41.0])
def test_a_plan_made_while_moving_starts_its_change_where_it_can_be_held(after_m: float) -> None:
    x0 = 3.3
    run, mark = _plan({"1.2.140": 1}, "1.2.140", Pose(x0, 0.05, 0.0), after_m)
    assert mark.s_m >= after_m - 1.0
    assert np.all(_off_lane_m(run, R0_M)[run.path.s_m < mark.s_m] < 0.06)  # on 1.1 till then
    free, _ = _plan({"1.2.140": 1}, "1.2.140", Pose(x0, 0.05, 0.0))
    assert free.marks_of("lane_change")[0].s_m < 1.0  # without it the change starts at once


def test_no_room_past_the_floor_is_a_plan_error() -> None:
    with pytest.raises(PlanError, match="no room"):
        _plan({"1.2.12": 1}, "1.2.12", Pose(1.0, 0.0, 0.0), after_m=60.0)


def test_change_after_m_is_the_stop_plus_a_reaction() -> None:
    b = 2.5
    assert change_after_m(0.0, b) == pytest.approx(3.0)
    assert change_after_m(8.0, b) == pytest.approx(8.0 + 64.0 / 5.0 + 3.0)
    assert change_after_m(-4.0, b) == change_after_m(4.0, b)


@pytest.mark.parametrize("v_mps,ahead_m,late", [
    (8.0, 0.0, True), (8.0, 12.0, True), (8.0, 13.5, False), (0.3, 0.0, False),
    (3.0, 1.7, True), (3.0, 1.9, False)])
def test_too_late_to_hold_compares_the_stop_with_the_room(v_mps: float, ahead_m: float,
                                                         late: bool) -> None:
    hold = RouteChangeHold(ahead_m, Mark(0.0, "lane_change", "1.1.1->1.2.9", 20.0), None)
    assert too_late_to_hold(hold, v_mps, 2.5) is late


ALONGSIDE = """\
name: moving-start-alongside
map: darpa_sample
mission: [6]
start: {{waypoint: 6.1.3, v_mps: {v0}}}
seed: {seed}
traffic:
  - {{kind: mover, id: beside, start: 6.2.2, start_offset_m: {offset}, via: [6.2.13],
     speed: [{{t_s: 0.0, v_mps: {speed}}}], at_end: leave}}
end: {{time_limit_s: 30, stop_after_checkpoints: 1}}
"""


@pytest.mark.parametrize("seed,offset,v0,speed", [
    (0, 10.0, 6.0, 6.0), (1, 13.0, 7.0, 6.0), (3, 16.0, 8.0, 7.0)])
def test_a_moving_start_beside_a_car_holds_the_routes_change(seed: int, offset: float,
                                                             v0: float, speed: float) -> None:
    """DARPA sample 6.1.3: the route changes into 6.2 at once, the car already moving and a
    car beside it in 6.2. The change used to start at t = 0 (the hold waits for the first
    tracks, but a moving car drove into the change meanwhile): the safety monitor braked,
    0.55 m from the car at 8 m/s. Now the change is planned where it can be held, and is made
    once the tracks have settled and the gap is open."""
    sc = parse_scenario(ALONGSIDE.format(seed=seed, offset=offset, v0=v0, speed=speed))
    res = Simulation(sc, load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.collisions == 0 and "safety.stop" not in kinds, res.events
    started = [e.t_s for e in res.events if e.kind == "lane_change"]
    assert started and started[0] >= 1.0, res.events   # not before the tracks have settled
    assert "lane_change_done" in kinds, res.events
    assert any(e.kind == "replan" and "cannot be held" in e.detail for e in res.events)
    m = res.metrics
    assert m is not None
    assert m.clearance.min_clearance_m >= 2.0, m.clearance
