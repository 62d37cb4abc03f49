"""Vehicle Path: local path segments for the controller, turn signals and the shifter.

Turns a :class:`~ssti_plan.drive_plan.DriveRun` into the controller's
:class:`controllers.TrackPath` (rear-axle poses with the car's heading, the steering curvature
``tan(steer) / L`` and the gear per sample), and says which turn signal is on: from a lane
change or a turn that starts within ``signal_lead_m`` ahead until it ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers import TrackPath
from ssti_plan.drive_plan import DriveRun
from ssti_plan.messages import Gear, TurnSignal


@dataclass(frozen=True)
class VehiclePathParams:
    """signal_lead_m: how far before a lane change or turn the signal goes on [m];
    signal_min_turn_rad: turns that change heading less than this get no signal [rad]."""

    signal_lead_m: float = 30.0
    signal_min_turn_rad: float = math.radians(30.0)


def track_path(run: DriveRun) -> TrackPath:
    """The controller's view of a run. The run's yaw is the direction of travel; in reverse the
    car faces the other way, and the steering curvature is minus the path's curvature
    (yaw rate = v tan(steer) / L with v < 0)."""
    d = 1 if run.gear is not Gear.REVERSE else -1
    yaw = run.path.yaw_rad if d > 0 else run.path.yaw_rad + math.pi
    return TrackPath(run.path.x_m, run.path.y_m, yaw, run.path.kappa_1pm * d,
                     np.full(len(run.path.s_m), d, dtype=int))


def turn_signal(run: DriveRun, s_m: float, params: VehiclePathParams = VehiclePathParams()
                ) -> TurnSignal:
    """The turn signal at station ``s_m`` of ``run``."""
    for m in run.marks:
        if m.kind not in ("lane_change", "turn", "u_turn") or m.end_s_m is None:
            continue
        if m.s_m - params.signal_lead_m <= s_m <= m.end_s_m:
            if m.kind == "turn" and (m.value is None or abs(m.value) < params.signal_min_turn_rad):
                continue
            if m.side == "left":
                return TurnSignal.LEFT
            if m.side == "right":
                return TurnSignal.RIGHT
    return TurnSignal.OFF
