"""End to end: scan -> segment -> fit -> track -> fuse with the DARPA sample map, and tracked
objects -> predicted obstacles -> collision check."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from rndf import network_geometry
from ssti_plan.collision import CollisionChecker, PredictedObstacle, Trajectory, VehicleDims
from ssti_plan.perception import (
    EgoState,
    LidarModel,
    ObstacleBox,
    Pose2D,
    Tracker,
    lane_map_from_network,
)


@pytest.fixture(scope="module")
def sample():
    net = rndf.load_builtin("darpa_sample")
    return net, lane_map_from_network(net)


def test_scanned_cars_at_waypoints_are_tracked_in_their_lanes(sample) -> None:
    """Cars stopped at waypoints of segment 3 (both directions) around the ego at 3.1.3: every
    car the scanner sees well is tracked and its track is placed in the waypoint's lane."""
    net, lane_map = sample
    geo = network_geometry(net)
    ego_lane = rndf.LaneId(3, 1)
    ego_w = net.lane(ego_lane).waypoints[2]
    ego = Pose2D(ego_w.x_m, ego_w.y_m, float(geo.lane(ego_lane).headings_rad[2]))
    cars = []
    truth_lane = {}
    # 3.1.4 is 21 m ahead in the ego lane, 3.2.10 and 3.2.11 are 22 m and 4 m away in the
    # opposing lane, 3.1.5 is 160 m ahead (few beams)
    for lane_id, idx in ((rndf.LaneId(3, 1), 3), (rndf.LaneId(3, 2), 9), (rndf.LaneId(3, 2), 10),
                         (rndf.LaneId(3, 1), 4)):
        w = net.lane(lane_id).waypoints[idx]
        h = float(geo.lane(lane_id).headings_rad[idx])
        cars.append(ObstacleBox(str(w.id), w.x_m, w.y_m, h, 4.5, 1.8))
        truth_lane[str(w.id)] = str(lane_id)
    lidar = LidarModel()
    tracker = Tracker()
    rng = np.random.default_rng(4)
    for k in range(4):
        t = k * lidar.period_s
        tracks = tracker.update(lidar.scan(ego, cars, t_s=t, rng=rng), t)
    scan = lidar.scan(ego, cars)
    seen = np.bincount(scan.hit_ids[scan.hit_ids >= 0], minlength=len(cars))
    view = lane_map.world_view(EgoState(ego), tracks, path_lane_ids=["3.1"])
    assert view.ego_lane_id == "3.1"
    placed = {o.object_id: o for o in view.objects}
    checked = 0
    for car, n_beams in zip(cars, seen, strict=True):
        if n_beams < 10:
            continue
        tr = min(tracks, key=lambda o: math.hypot(o.x_m - car.x_m, o.y_m - car.y_m))
        assert math.hypot(tr.x_m - car.x_m, tr.y_m - car.y_m) < 0.5, car.id
        assert not tr.is_moving
        assert placed[tr.id].lane_ids[0] == truth_lane[car.id], (car.id, placed[tr.id].lane_ids)
        checked += 1
    assert checked >= 3
    # the car at the next waypoint of the ego lane is the lead
    lead = view.lead("3.1")
    assert lead is not None
    lead_track = next(o for o in tracks if o.id == lead.object_id)
    assert math.hypot(lead_track.x_m - cars[0].x_m, lead_track.y_m - cars[0].y_m) < 0.5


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
