"""A back-up follows the ego's lane (found by the road-block campaign: DARPA sample Virginia
Rd, a straight 10.9 m reverse in the bend of 13.1 left the road). On an arc lane of radius
25 m the reverse path stays on the lane; the straight one leaves it by more than the car's
margin; a car standing across the lane backs up straight."""

from __future__ import annotations

import math

import numpy as np

from maneuvers import VehicleParams
from ssti_plan.behaviors.backup import backup_run
from ssti_plan.messages import EgoState
from ssti_plan.path import ReferencePath

R = 25.0
ARC = np.array([[R * math.sin(a), R - R * math.cos(a)] for a in np.linspace(0.0, 1.2, 80)])
LANE = ReferencePath.from_points(ARC, ds_m=0.5)  # a left-hand arc, heading +x at the start


def _ego_at(s_m: float, offset_m: float = 0.0, yaw_err: float = 0.0) -> EgoState:
    x, y, yaw, _ = LANE.sample(s_m)
    return EgoState(0.0, x - offset_m * math.sin(yaw), y + offset_m * math.cos(yaw),
                    yaw + yaw_err, 0.0)


def _off_lane_m(path: ReferencePath) -> float:
    return max(abs(LANE.project(float(x), float(y)).lateral_m)
               for x, y in zip(path.x_m, path.y_m, strict=True))


def test_the_back_up_follows_the_lane_in_a_bend() -> None:
    ego = _ego_at(20.0, offset_m=0.3)
    along = backup_run(ego, VehicleParams(), 11.0, lane=LANE)
    straight = backup_run(ego, VehicleParams(), 11.0)
    assert along.success and straight.success
    path = along.runs[0].path
    assert math.hypot(path.x_m[0] - ego.x_m, path.y_m[0] - ego.y_m) < 1e-6  # from the car
    assert abs(path.length_m - straight.runs[0].path.length_m) < 0.3
    assert _off_lane_m(path) <= 0.3 + 1e-3   # never further off than the car stood
    assert abs(LANE.project(path.x_m[-1], path.y_m[-1]).lateral_m) < 0.05  # back on it
    assert _off_lane_m(straight.runs[0].path) > 0.8  # what the straight reverse did


def test_a_car_across_the_lane_or_near_its_start_backs_up_straight() -> None:
    across = backup_run(_ego_at(20.0, yaw_err=1.0), VehicleParams(), 8.0, lane=LANE)
    near_start = backup_run(_ego_at(4.0), VehicleParams(), 8.0, lane=LANE)
    for res in (across, near_start):
        p = res.runs[0].path
        assert float(np.abs(p.kappa_1pm).max()) < 1e-9  # straight
