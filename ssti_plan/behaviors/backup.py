"""The back-up as a reverse drive run (``maneuvers.plan_backup``: straight, jerk-limited)."""

from __future__ import annotations

import numpy as np

from maneuvers import VehicleParams, plan_backup
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import make_run
from ssti_plan.drive_plan import Mark
from ssti_plan.messages import EgoState
from ssti_plan.path import ReferencePath
from ssti_plan.sim.plant import Gear


def backup_run(ego: EgoState, vehicle: VehicleParams, distance_m: float,
               space_behind_m: float | None = None, lat_accel_mps2: float = 2.0
               ) -> BehaviorPlan:
    """Reverse straight by ``distance_m`` [m] from the ego's pose (its free space behind the
    rear bumper ``space_behind_m`` [m] bounds it). The run's path runs in the direction of
    travel (yaw = heading + pi), in reverse gear."""
    res = plan_backup((ego.x_m, ego.y_m, ego.yaw_rad), vehicle, distance_m=distance_m,
                      space_behind_m=space_behind_m)
    if not res.success or res.trajectory is None:
        status = (BehaviorStatus.INVALID if res.status.value == "invalid_input"
                  else BehaviorStatus.INFEASIBLE)
        return failed(status, f"back-up: {res.message}")
    tr = res.trajectory
    pts = np.column_stack([tr.x_m, tr.y_m])
    path = ReferencePath.from_points(pts[[0, -1]], ds_m=0.5)
    cap = min(vehicle.max_reverse_speed_mps, float(np.max(np.abs(tr.v_mps))) + 0.2)
    run = make_run(path, Gear.REVERSE, cap, lat_accel_mps2,
                   (Mark(0.0, "back_up", f"{distance_m:.1f} m", path.length_m),))
    return BehaviorPlan(BehaviorStatus.OK, (run,), tr, 0.0, res.message, "back_up")
