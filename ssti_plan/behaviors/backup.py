"""The back-up as a reverse drive run (``maneuvers.plan_backup``: its length and jerk-limited
profile), along the ego's lane when it is given (a straight reverse in a bend leaves the lane:
DARPA sample Virginia Rd, 10.9 m back in the bend of 13.1), else straight."""

from __future__ import annotations

import numpy as np

from controllers import wrap_angle_rad
from maneuvers import VehicleParams, plan_backup
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import make_run
from ssti_plan.drive_plan import Mark
from ssti_plan.messages import EgoState, Gear
from ssti_plan.path import ReferencePath, smoothstep5

#: the lane is followed when the car stands within this of its centreline [m] ...
LANE_OFFSET_MAX_M = 2.0
#: ... and this close to its heading [rad]
LANE_HEADING_MAX_RAD = 0.5


def _along_lane(lane: ReferencePath, ego: EgoState, length_m: float,
                ds_m: float = 0.5) -> ReferencePath | None:
    """The reverse path ``length_m`` back along ``lane`` from the car, starting at the car
    (its offset from the centreline blended out over the back-up); None when the car is not
    driving along the lane or the lane behind is too short."""
    proj = lane.project(ego.x_m, ego.y_m)
    err = wrap_angle_rad(ego.yaw_rad - proj.heading_error_rad)  # Projection holds the lane's yaw
    if abs(proj.lateral_m) > LANE_OFFSET_MAX_M or abs(err) > LANE_HEADING_MAX_RAD \
            or proj.s_m - length_m < 0.0 or length_m <= ds_m:
        return None
    n = max(int(np.ceil(length_m / ds_m)), 2) + 1
    ss = np.linspace(proj.s_m, proj.s_m - length_m, n)
    keep = 1.0 - smoothstep5(np.linspace(0.0, 1.0, n))
    pts = np.array([lane.sample(float(s))[:3] for s in ss])
    d = proj.lateral_m * keep
    xy = np.column_stack([pts[:, 0] - d * np.sin(pts[:, 2]), pts[:, 1] + d * np.cos(pts[:, 2])])
    xy[0] = (ego.x_m, ego.y_m)
    return ReferencePath.from_points(xy, ds_m=ds_m)


def backup_run(ego: EgoState, vehicle: VehicleParams, distance_m: float,
               space_behind_m: float | None = None, lat_accel_mps2: float = 2.0,
               lane: ReferencePath | None = None) -> BehaviorPlan:
    """Reverse by ``distance_m`` [m] from the ego's pose (its free space behind the rear
    bumper ``space_behind_m`` [m] bounds it): along ``lane`` (the ego lane's path) when the
    car drives along it and it reaches that far back, else straight. The run's path runs in
    the direction of travel (yaw = heading + pi), in reverse gear."""
    res = plan_backup((ego.x_m, ego.y_m, ego.yaw_rad), vehicle, distance_m=distance_m,
                      space_behind_m=space_behind_m)
    if not res.success or res.trajectory is None:
        status = (BehaviorStatus.INVALID if res.status.value == "invalid_input"
                  else BehaviorStatus.INFEASIBLE)
        return failed(status, f"back-up: {res.message}")
    tr = res.trajectory
    pts = np.column_stack([tr.x_m, tr.y_m])
    length = float(np.hypot(*(pts[-1] - pts[0])))
    path = None if lane is None else _along_lane(lane, ego, length)
    if path is None:
        path = ReferencePath.from_points(pts[[0, -1]], ds_m=0.5)
    cap = min(vehicle.max_reverse_speed_mps, float(np.max(np.abs(tr.v_mps))) + 0.2)
    run = make_run(path, Gear.REVERSE, cap, lat_accel_mps2,
                   (Mark(0.0, "back_up", f"{distance_m:.1f} m", path.length_m),))
    return BehaviorPlan(BehaviorStatus.OK, (run,), tr, 0.0, res.message, "back_up")
