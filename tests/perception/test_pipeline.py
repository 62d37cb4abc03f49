"""End to end: scan -> segment -> fit -> track -> placed on the Multi-Lane Route's lanes by
``cim.observe`` on the DARPA sample map, and tracked objects -> predicted obstacles ->
collision check."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from rndf import WaypointId
from ssti_plan.cim import CimParams, locate_ego, observe
from ssti_plan.collision import CollisionChecker, PredictedObstacle, Trajectory, VehicleDims
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.perception import LidarModel, ObstacleBox, Pose2D, Tracker
from ssti_plan.routing import RoutePlanner


@pytest.fixture(scope="module")
def sample() -> tuple[rndf.RoadNetwork, MultiLaneRoute]:
    """The sample map and the MLR of a route along lane 3.1 (opposing lane 3.2 beside it)."""
    net = rndf.load_builtin("darpa_sample")
    planner = RoutePlanner(net)
    route = planner.route(WaypointId.parse("3.1.1"), WaypointId.parse("3.1.6"))
    return net, MultiLaneRoute.build(planner.graph, route)


def test_scanned_cars_at_waypoints_are_tracked_in_their_lanes(sample) -> None:
    """Cars stopped at waypoints of segment 3 (both directions) around the ego at 3.1.3: every
    car the scanner sees well is tracked and its track is placed on the MLR lane of the
    waypoint's lane, at the waypoint's distance from the ego."""
    net, mlr = sample
    mlr_lane = {ml.lane: ml.index for ml in mlr.lanes}
    ego_lane = rndf.LaneId(3, 1)
    poly = mlr[mlr_lane[ego_lane]].polyline
    ego_w = net.lane(ego_lane).waypoints[2]
    ego = Pose2D(ego_w.x_m, ego_w.y_m, poly.heading_out(2))
    cars = []
    truth = {}
    # 3.1.4 is 21 m ahead in the ego lane, 3.2.10 and 3.2.11 are 22 m and 4 m away in the
    # opposing lane, 3.1.5 is 160 m ahead (few beams, and beyond observe's 120 m range)
    for lane_id, idx in ((rndf.LaneId(3, 1), 3), (rndf.LaneId(3, 2), 9), (rndf.LaneId(3, 2), 10),
                         (rndf.LaneId(3, 1), 4)):
        w = net.lane(lane_id).waypoints[idx]
        lane_poly = mlr[mlr_lane[lane_id]].polyline
        cars.append(ObstacleBox(str(w.id), w.x_m, w.y_m, lane_poly.heading_out(idx), 4.5, 1.8))
        truth[str(w.id)] = mlr_lane[lane_id]
    lidar = LidarModel()
    tracker = Tracker()
    rng = np.random.default_rng(4)
    for k in range(4):
        t = k * lidar.period_s
        tracks = tracker.update(lidar.scan(ego, cars, t_s=t, rng=rng), t)
    scan = lidar.scan(ego, cars)
    seen = np.bincount(scan.hit_ids[scan.hit_ids >= 0], minlength=len(cars))
    found = locate_ego(mlr, ego.x_m, ego.y_m, ego.yaw_rad, 0.0, t, group=0)
    assert found is not None
    cim_ego = found.ego
    assert mlr[cim_ego.lane].lane == ego_lane
    world = observe(mlr, cim_ego, tracks, CimParams(), 10.0)
    checked = 0
    for car, n_beams in zip(cars, seen, strict=True):
        if n_beams < 10:
            continue
        tr = min(tracks, key=lambda o: math.hypot(o.x_m - car.x_m, o.y_m - car.y_m))
        assert math.hypot(tr.x_m - car.x_m, tr.y_m - car.y_m) < 0.5, car.id
        assert not tr.is_moving
        on = {o.lane: o for o in world.objects if o.id == str(tr.id)}
        assert set(on) == {truth[car.id]}, (car.id, sorted(on))
        checked += 1
    assert checked >= 3
    # the car at the next waypoint of the ego lane is the nearest ahead in it, about the
    # waypoints' distance less half its length away
    ahead = sorted((o for o in world.in_lane(cim_ego.lane) if o.s_front_m > 0),
                   key=lambda o: o.s_back_m)
    lead = next(tr for tr in tracks if str(tr.id) == ahead[0].id)
    assert math.hypot(lead.x_m - cars[0].x_m, lead.y_m - cars[0].y_m) < 0.5
    gap = float(poly.stations[3] - poly.stations[2]) - 2.25
    assert ahead[0].s_back_m == pytest.approx(gap, abs=0.5)


def test_tracked_mover_predicted_into_the_collision_checker() -> None:
    """A car crossing ahead is tracked, predicted at its estimated velocity, and the ego's
    straight trajectory is found to hit it; braking to stop short of its path clears it."""
    lidar = LidarModel()
    tracker = Tracker()
    crosser = ObstacleBox("crosser", 30.0, -20.0, math.pi / 2, 4.5, 1.8, 0.0, 6.0)
    rng = np.random.default_rng(2)
    ego = Pose2D(0.0, 0.0, 0.0)
    for k in range(10):
        t = k * lidar.period_s
        tracks = tracker.update(lidar.scan(ego, [crosser.at_time(t)], t_s=t, rng=rng), t)
    t_now = 9 * lidar.period_s
    (tr,) = tracks
    assert tr.is_moving and abs(tr.vy_mps - 6.0) < 0.3
    times = t_now + np.arange(40) * 0.1
    pred = PredictedObstacle.constant_velocity(tr.as_obstacle(), times, t0_s=t_now)
    checker = CollisionChecker(VehicleDims(), safety_margin_m=0.3)
    checker.set_obstacles([], [pred], times)
    # 10 m/s straight ahead: the front bumper (3.8 m ahead of the rear axle) reaches the
    # crosser's side (x = 29.1 m) at t_now + 2.5 s; the crosser (y = -15.7 m now, +6 m/s)
    # covers y = 0 +- 0.95 m (the ego's width) from t_now + 2.1 s to t_now + 3.1 s
    go = Trajectory(times, 10.0 * (times - t_now), np.zeros(40), np.zeros(40))
    res = checker.check(go)
    assert res.collides and res.first_contact is not None
    assert res.first_contact.obstacle_id == f"track{tr.id}"
    assert 2.0 < res.first_contact.time_s - t_now < 2.6
    # braking to a stop at x = 15 m stays clear
    x_stop = np.minimum(10.0 * (times - t_now) - 2.5 * (times - t_now) ** 2, 10.0)
    x_stop = np.maximum.accumulate(x_stop)
    stop = Trajectory(times, x_stop, np.zeros(40), np.zeros(40))
    res = checker.check(stop)
    assert not res.collides
    assert res.min_distance_m > 1.0
