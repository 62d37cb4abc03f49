"""A plan from the car's pose starts at the car (after a turnaround, a back-up, a stop off the
centre line): it follows the lane from the car to the route's first waypoint, starts with the
car's position and heading, merges into the lane within the curvature allowed, and leaves a
car standing across the lane alone. Found on UCFE Washington St (11.2): after a K-turn the
car stood 41 m behind the route's first waypoint, the plan began there, and the car tracked
the straight extension of that waypoint's tangent off the curved lane and over the kerb."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from controllers import wrap_angle_rad
from maneuvers import VehicleParams
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.path_join import JoinParams, join_path
from ssti_plan.routing import Pose, RoutePlanner

VEH = VehicleParams()


@pytest.fixture(scope="module")
def ucfe():
    net = rndf.load_builtin("ucfe")
    return net, RoutePlanner(net), DrivePlanner(net, None, VEH)


def _lane_pose(paths: DrivePlanner, lane, s_m: float, offset_m: float, yaw_err_rad: float):
    path, _ = paths.lane_path(lane)
    x, y, yaw, _ = path.sample(s_m)
    return (x - offset_m * math.sin(yaw), y + offset_m * math.cos(yaw), yaw + yaw_err_rad)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_plan_from_a_pose_starts_at_the_car_and_follows_the_lane(ucfe, seed: int) -> None:
    net, routes, paths = ucfe
    rng = np.random.default_rng(seed)
    lane = rndf.LaneId(11, 2)
    lane_path, knots = paths.lane_path(lane)
    # between 11.2.17 and 11.2.18 (45 m apart; the lane bends at 11.2.18)
    s = float(rng.uniform(knots[16] + 2.0, knots[17] - 8.0))
    off, err = float(rng.uniform(-0.9, 0.9)), float(rng.uniform(-0.25, 0.25))
    x, y, yaw = _lane_pose(paths, lane, s, off, err)
    route = routes.route(Pose(x, y, yaw), rndf.WaypointId(11, 2, 20))
    run = paths.plan(route, start_xy_yaw=(x, y, yaw)).runs[0]
    # it starts at the car, with the car's heading
    assert math.hypot(run.path.x_m[0] - x, run.path.y_m[0] - y) < 0.05
    assert abs(wrap_angle_rad(run.path.yaw_rad[0] - yaw)) < 0.05
    # from 25 m on (the merge is done) it lies on the lane's centreline
    for k in np.flatnonzero((run.path.s_m > 25.0) & (run.path.s_m < 60.0))[::5]:
        p = lane_path.project(run.path.x_m[k], run.path.y_m[k], hint_s_m=s + run.path.s_m[k])
        assert abs(p.lateral_m) < 0.1
    # no swing across the road: off the lane by at most the car's offset plus what its
    # heading carries it (the quintic's heading term peaks at 0.2 L tan(err), L <= 40 m)
    bound = abs(off) + 0.2 * abs(math.tan(err)) * JoinParams().max_length_m + 0.05
    for k in np.flatnonzero(run.path.s_m < 25.0):
        p = lane_path.project(run.path.x_m[k], run.path.y_m[k], hint_s_m=s + run.path.s_m[k])
        assert abs(p.lateral_m) <= bound
    assert float(np.abs(run.path.kappa_1pm).max()) * VEH.min_turn_radius_m <= 1.0


def test_without_the_pose_the_plan_starts_at_the_first_waypoint(ucfe) -> None:
    """The failing half: the same route planned without the pose starts 30+ m ahead of the
    car, at the next waypoint, so tracking it from the car leaves the lane."""
    net, routes, paths = ucfe
    lane = rndf.LaneId(11, 2)
    _, knots = paths.lane_path(lane)
    x, y, yaw = _lane_pose(paths, lane, float(knots[16]) + 5.0, 0.0, 0.0)
    route = routes.route(Pose(x, y, yaw), rndf.WaypointId(11, 2, 20))
    run = paths.plan(route).runs[0]
    assert math.hypot(run.path.x_m[0] - x, run.path.y_m[0] - y) > 30.0


def test_a_car_across_the_path_is_not_joined(ucfe) -> None:
    _, _, paths = ucfe
    path, knots = paths.lane_path(rndf.LaneId(11, 2))
    x, y, yaw = _lane_pose(paths, rndf.LaneId(11, 2), float(knots[16]) + 5.0, 0.5, 1.3)
    assert join_path(path, x, y, yaw) is None
    # on the centre line, aligned: nothing to join either
    x, y, yaw = _lane_pose(paths, rndf.LaneId(11, 2), float(knots[16]) + 5.0, 0.0, 0.0)
    assert join_path(path, x, y, yaw) is None


def test_the_merge_is_longer_for_a_larger_offset(ucfe) -> None:
    _, _, paths = ucfe
    path, knots = paths.lane_path(rndf.LaneId(11, 2))
    s = float(knots[16]) + 3.0
    short = join_path(path, *_lane_pose(paths, rndf.LaneId(11, 2), s, 0.3, 0.0))
    long_ = join_path(path, *_lane_pose(paths, rndf.LaneId(11, 2), s, 1.5, 0.0))
    assert short is not None and long_ is not None
    assert long_.length_m > short.length_m
    limit = JoinParams().max_curvature_1pm + float(np.abs(path.kappa_1pm).max())
    assert float(np.abs(long_.path.kappa_1pm[long_.path.s_m <= long_.merge_s_m]).max()) <= limit
