"""Behaviours as drive runs: the NMPC obstacle lane change (feasible, collision-free, typed
failure when boxed in), the back-up (reverse gear, exact length), the turnaround (U-turn when
the furthest opposing lane is >= 2 R_min away, else a K-turn; moves alternate gears; the car
ends facing the other way in the opposing lane) and the reroute around a blockage."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from maneuvers import VehicleParams
from rndf import LaneId, WaypointId
from ssti_plan.behaviors import (
    BehaviorStatus,
    LaneChangeBehavior,
    LaneChangeTarget,
    TurnaroundBehavior,
    backup_run,
    reroute,
    road_for,
    split_moves,
)
from ssti_plan.cim import RerouteRequest, TurnaroundRequest
from ssti_plan.collision import CollisionChecker, Trajectory, VehicleDims
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.messages import BehaviorKind, EgoState, Gear
from ssti_plan.perception import ObstacleBox
from ssti_plan.routing import Pose, RoutePlanner

V = VehicleParams()


@pytest.fixture(scope="module")
def net():
    return rndf.load_builtin("darpa_sample")


@pytest.fixture(scope="module")
def paths(net):
    return DrivePlanner(net, None, V)


@pytest.fixture(scope="module")
def lane_change(paths):
    return LaneChangeBehavior(V, paths)


def _on(paths, lane: LaneId, s: float, v: float = 0.0) -> EgoState:
    path, _ = paths.lane_path(lane)
    x, y, yaw, _ = path.sample(s)
    return EgoState(0.0, x, y, yaw, v)


def _box(paths, lane: LaneId, s: float, id_: str = "parked") -> ObstacleBox:
    path, _ = paths.lane_path(lane)
    x, y, yaw, _ = path.sample(s)
    return ObstacleBox(id_, x, y, yaw, 4.5, 1.8)


def test_obstacle_lane_change_clears_the_parked_car(paths, lane_change):
    ego = _on(paths, LaneId(6, 1), 100.0, 4.0)
    box = _box(paths, LaneId(6, 1), 132.0)
    plan = lane_change.plan(LaneChangeTarget(LaneId(6, 1), LaneId(6, 2), "left", 16.0, 4.0, 4.5),
                            ego, [box])
    assert plan.success, plan.message
    (run,) = plan.runs
    assert run.gear is Gear.DRIVE
    assert np.max(np.abs(run.path.kappa_1pm)) * V.min_turn_radius_m <= 1.0
    # the run ends centred in lane 6.2
    p62, _ = paths.lane_path(LaneId(6, 2))
    assert abs(p62.project(run.path.x_m[-1], run.path.y_m[-1]).lateral_m) < 0.1
    # the path (driven along, yaw = heading) keeps clear of the parked car
    cc = CollisionChecker(VehicleDims(V.length_m, V.width_m, V.rear_overhang_m))
    t = np.arange(len(run.path.s_m), dtype=float)
    cc.set_obstacles([box], [], t)
    res = cc.check(Trajectory(t, run.path.x_m, run.path.y_m, run.path.yaw_rad))
    assert not res.collides and res.min_distance_m > 0.3
    lc = run.marks_of("lane_change")[0]
    assert lc.side == "left" and lc.end_s_m is not None and lc.end_s_m < 32.0


def test_obstacle_lane_change_boxed_in_is_a_typed_failure(paths, lane_change):
    ego = _on(paths, LaneId(6, 1), 100.0, 4.0)
    boxes = [_box(paths, LaneId(6, 1), 110.0, "a"), _box(paths, LaneId(6, 2), 110.0, "b")]
    plan = lane_change.plan(LaneChangeTarget(LaneId(6, 1), LaneId(6, 2), "left", 12.0, 4.0, 4.5),
                            ego, boxes)
    assert not plan.success and not plan.runs
    assert plan.status in (BehaviorStatus.SOLVER_FAILED, BehaviorStatus.COLLISION,
                           BehaviorStatus.INFEASIBLE)


def test_backup_run_is_reverse_and_exact(paths):
    ego = _on(paths, LaneId(4, 1), 300.0)
    plan = backup_run(ego, V, 6.0, space_behind_m=20.0)
    assert plan.success
    (run,) = plan.runs
    assert run.gear is Gear.REVERSE and run.path.length_m == pytest.approx(6.0, abs=1e-6)
    # the path runs backwards: its yaw is the heading + pi
    assert math.cos(run.path.yaw_rad[0] - (ego.yaw_rad + math.pi)) == pytest.approx(1.0)


def test_backup_beyond_the_free_space_fails(paths):
    plan = backup_run(_on(paths, LaneId(4, 1), 300.0), V, 6.0, space_behind_m=3.0)
    assert plan.status is BehaviorStatus.INFEASIBLE and "free space" in plan.message


@pytest.mark.parametrize(("width", "each", "kind"), [(7.32, 1, "k_turn"), (16.0, 2, "u_turn")])
def test_turnaround_kind_and_moves(width, each, kind):
    lane_w = width / (2 * each)
    lateral = width - lane_w
    req = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, lateral, each, width, 20.0, 10.0)
    ego = EgoState(0.0, 50.0, -20.0, 0.4, 0.0)
    beh = TurnaroundBehavior(V)
    plan = beh.plan(req, ego)
    assert plan.success, plan.message
    assert plan.detail == kind
    gears = [r.gear for r in plan.runs]
    assert all(a is not b for a, b in zip(gears, gears[1:], strict=False))
    if kind == "u_turn":
        assert len(plan.runs) == 1
    else:
        assert len(plan.runs) >= 3 and gears[0] is Gear.DRIVE
    # the end: in the furthest opposing lane's centre, facing the other way
    road, frame = road_for(req, ego)
    end = plan.runs[-1].path
    xg, yg = frame.to_map(np.array([0.0]), np.array([road.goal_y_m]))
    c, s = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
    lat = -(end.x_m[-1] - xg[0]) * s + (end.y_m[-1] - yg[0]) * c
    assert abs(lat) < 0.2
    assert math.cos(end.yaw_rad[-1] - ego.yaw_rad) < -0.99


def test_split_moves_cuts_at_cusps():
    from maneuvers import Trajectory as MT

    g = np.array([1, 1, 1, -1, -1, 1, 1])
    n = len(g)
    tr = MT(np.arange(n, dtype=float), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
            np.zeros(n), np.zeros(n), g)
    assert split_moves(tr) == [(0, 2, 1), (2, 4, -1), (4, 6, 1)]


def test_reroute_around_a_blocked_lane(net, paths):
    routes = RoutePlanner(net)
    # blocked on 4.1 before 4.1.6; turned around onto 4.2 (heading north at y = 150 m):
    # checkpoint 13 is reached through the exit 4.2.4 -> 13.1.8, never through 4.1.6
    p42, _ = paths.lane_path(LaneId(4, 2))
    x, y, yaw, _ = p42.sample(p42.project(221.0, 150.0).s_m)
    req = RerouteRequest((WaypointId(4, 1, 6),), (LaneId(4, 1),))
    out = reroute(routes, paths, [2, 13], 1, Pose(x, y, yaw), req)
    assert out.success, out.message
    assert WaypointId(4, 1, 6) not in out.route.nodes
    assert out.route.nodes[0] == WaypointId(4, 2, 4) and out.mlr is not None
    assert out.plan is not None and out.plan.checkpoints() == ("13",)
    # checkpoint 2 is 4.1.6 itself: no route
    blocked = reroute(routes, paths, [2], 0, Pose(x, y, yaw), req)
    assert not blocked.success and "no route" in blocked.message
