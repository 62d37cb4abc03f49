"""Static obstacles in the turn area (issue 15.2): ``TurnaroundBehavior.plan(request, ego,
obstacles=...)`` keeps the car clear of them or turns elsewhere (more moves, earlier,
later), and a turn area with no room left is a typed failure naming the obstacle. The checks
are independent of the planner: the footprint is rebuilt here from the car's dimensions in
the map frame and tested with shapely against the obstacles' own oriented boxes and the road
rectangle."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from maneuvers import VehicleParams
from ssti_plan.behaviors import TurnaroundBehavior, road_for
from ssti_plan.behaviors.result import BehaviorStatus
from ssti_plan.behaviors.turnaround_options import merge_boxes, turn_area_boxes
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.messages import BehaviorKind, EgoState, Gear
from ssti_plan.perception import ObstacleBox

V = VehicleParams()
WIDTH_M = 7.32  # two 3.66 m lanes, one each way
REQ = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, WIDTH_M / 2, 1, WIDTH_M, 20.0, 10.0)
EGO = EgoState(0.0, 50.0, -20.0, 0.4, 0.0)
ROAD, FRAME = road_for(REQ, EGO)


def _obstacle(name: str, x_m: float, y_m: float, length_m: float, width_m: float,
              yaw_rad: float = 0.0, speed_mps: float = 0.0) -> ObstacleBox:
    """An obstacle centred at road-frame (x, y), its length axis ``yaw_rad`` off the road's."""
    cx, cy = FRAME.to_map(np.array([x_m]), np.array([y_m]))
    yaw = FRAME.yaw_rad + yaw_rad
    return ObstacleBox(name, float(cx[0]), float(cy[0]), yaw, length_m, width_m,
                       speed_mps * math.cos(yaw), speed_mps * math.sin(yaw))


def _footprints_map(plan, per: int = 6) -> list[shapely.Polygon]:
    """The car's rectangle at ``per`` poses per trajectory interval, in the map frame."""
    tr = plan.trajectory
    yaw = np.unwrap(tr.yaw_rad)
    f = np.arange(per) / per
    xs = np.concatenate([(tr.x_m[:-1, None] + f * np.diff(tr.x_m)[:, None]).ravel(), tr.x_m[-1:]])
    ys = np.concatenate([(tr.y_m[:-1, None] + f * np.diff(tr.y_m)[:, None]).ravel(), tr.y_m[-1:]])
    ws = np.concatenate([(yaw[:-1, None] + f * np.diff(yaw)[:, None]).ravel(), yaw[-1:]])
    mx, my = FRAME.to_map(xs, ys)
    out = []
    ahead, behind, half = V.length_m - V.rear_overhang_m, V.rear_overhang_m, V.width_m / 2
    for x, y, w in zip(mx, my, ws + FRAME.yaw_rad, strict=True):
        c, s = math.cos(w), math.sin(w)
        out.append(shapely.Polygon([(x + c * bx - s * by, y + s * bx + c * by) for bx, by in
                                    ((ahead, half), (-behind, half), (-behind, -half),
                                     (ahead, -half))]))
    return out


def _road_map() -> shapely.Polygon:
    x0, y0, x1, y1 = ROAD.bounds
    x, y = FRAME.to_map(np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1]))
    return shapely.Polygon(np.column_stack([x, y]))


def _assert_clear_turn(plan, obstacles: list[ObstacleBox]) -> None:
    assert plan.success, plan.message
    assert plan.detail == "k_turn" and plan.runs
    feet = _footprints_map(plan)
    road = _road_map().buffer(1e-3)
    assert all(road.covers(p) for p in feet)
    for ob in obstacles:
        body = shapely.Polygon(ob.corners_xy())
        assert not any(p.intersects(body) for p in feet), (ob.id, plan.message)
    # it ends in the opposing lane's centre, facing back (a path's yaw is the direction of
    # travel: the heading + pi in reverse)
    end = plan.runs[-1].path
    back = 0.0 if plan.runs[-1].gear is Gear.DRIVE else math.pi
    xg, yg = FRAME.to_map(np.array([0.0]), np.array([ROAD.goal_y_m]))
    c, s = math.cos(EGO.yaw_rad), math.sin(EGO.yaw_rad)
    assert abs(-(end.x_m[-1] - xg[0]) * s + (end.y_m[-1] - yg[0]) * c) < 0.2
    assert math.cos(end.yaw_rad[-1] - back - EGO.yaw_rad) < -0.99


def test_boxes_in_the_road_frame_are_clipped_and_outside_ones_dropped() -> None:
    got = turn_area_boxes([
        _obstacle("inside", 5.0, 5.5, 2.0, 1.0),                     # 2 x 1 m along the road
        _obstacle("turned", -3.0, 4.0, 2.0, 1.0, math.pi / 2),       # across the road
        _obstacle("kerb", 8.0, 7.0, 2.0, 2.0),                       # half beyond the far kerb
        _obstacle("far", 40.0, 3.0, 2.0, 2.0),                       # beyond the space ahead
        _obstacle("mover", 3.0, 5.5, 4.5, 1.8, speed_mps=2.0),       # traffic, not geometry
    ], ROAD, FRAME)
    assert [a.ids for a in got] == [("inside",), ("turned",), ("kerb",)]
    expect = [(4.0, 5.0, 6.0, 6.0), (-3.5, 3.0, -2.5, 5.0), (7.0, 6.0, 9.0, WIDTH_M)]
    for a, (x0, y0, x1, y1) in zip(got, expect, strict=True):
        b = a.box
        assert (b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m) == pytest.approx((x0, y0, x1, y1),
                                                                             abs=1e-9)


def test_no_obstacles_and_moving_ones_plan_the_usual_turn() -> None:
    beh = TurnaroundBehavior(V)
    plain = beh.plan(REQ, EGO)
    assert plain.success and "obstacle" not in plain.message
    moving = beh.plan(REQ, EGO, obstacles=[_obstacle("car", 4.0, 5.5, 4.5, 1.8, speed_mps=3.0)])
    assert moving.success and moving.message == plain.message
    assert len(moving.runs) == len(plain.runs)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_static_box_in_the_turn_area_is_avoided(seed: int) -> None:
    """A 1.5 x 1.5 m box at a seeded random place in the opposing lane, from 8 m behind the
    rear axle to 12 m ahead of it: the turn never touches it."""
    rng = np.random.default_rng(seed)
    x = float(rng.uniform(-8.0, 12.0))
    y = float(rng.uniform(ROAD.goal_y_m - 0.9, ROAD.goal_y_m + 0.9))
    box = _obstacle(f"box{seed}", x, y, 1.5, 1.5, float(rng.uniform(0.0, math.pi)))
    beh = TurnaroundBehavior(V)
    plan = beh.plan(REQ, EGO, obstacles=[box])
    _assert_clear_turn(plan, [box])
    assert f"'box{seed}'" in plan.message  # the message says it was turned clear of


def test_an_obstacle_beside_the_start_is_passed_by_turning_later() -> None:
    # a parked car in the opposing lane right beside the ego: the turn from here hits it
    parked = _obstacle("parked", 1.5, ROAD.goal_y_m, 4.8, 1.9)
    beh = TurnaroundBehavior(V)
    plan = beh.plan(REQ, EGO, obstacles=[parked])
    _assert_clear_turn(plan, [parked])
    assert "as requested: ok" not in beh.tried  # the turn from where it stands failed
    assert "earlier" in plan.message or "later" in plan.message or "more moves" in plan.message


def test_a_box_across_the_road_ahead_shortens_the_turn_area() -> None:
    wall = _obstacle("wall", 9.0, WIDTH_M / 2, 1.0, WIDTH_M + 1.0, 0.0)
    plan = TurnaroundBehavior(V).plan(REQ, EGO, obstacles=[wall])
    _assert_clear_turn(plan, [wall])


def test_an_obstacle_that_leaves_no_turn_fails_naming_it() -> None:
    # parked cars along the whole opposing lane of the turn area: no turn anywhere
    row = _obstacle("parked_row", 5.0, ROAD.goal_y_m + 0.4, 32.0, 2.6)
    beh = TurnaroundBehavior(V)
    plan = beh.plan(REQ, EGO, obstacles=[row])
    assert not plan.success and plan.runs == ()
    assert plan.status in (BehaviorStatus.INFEASIBLE, BehaviorStatus.SOLVER_FAILED)
    assert "'parked_row'" in plan.message and "blocked by static obstacle" in plan.message
    # the construction stalls on the row: more moves are not tried (their seed would be the
    # stalled construction), and the failure says why
    assert "stalls at heading" in plan.message and "more moves" not in plan.message
    # without it the same request turns
    assert beh.plan(REQ, EGO).success


def test_more_boxes_than_slots_are_merged_and_all_avoided() -> None:
    # five cones, two of them 1 m apart behind the car: those two share a box (the least
    # added area), the OCP gets 4 boxes, and the turn clears every cone
    spots = [(13.25, 5.5), (14.75, 6.15), (16.25, 5.05), (-7.25, 5.55), (-8.25, 6.45)]
    cones = [_obstacle(f"cone{k}", x, y, 0.5, 0.5) for k, (x, y) in enumerate(spots)]
    merged = merge_boxes(turn_area_boxes(cones, ROAD, FRAME), 4)
    assert sorted(a.ids for a in merged) == [("cone0",), ("cone1",), ("cone2",),
                                             ("cone3", "cone4")]
    plan = TurnaroundBehavior(V).plan(REQ, EGO, obstacles=cones)
    _assert_clear_turn(plan, cones)
