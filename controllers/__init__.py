"""controllers: the fast reactive bottom of the system (the paper's Vehicle Controller).

OSQP adaptive cruise control (:mod:`controllers.acc`), ruckig speed profiles
(:mod:`controllers.profiles`), path-tracking steering (:mod:`controllers.steering`) and the
speed controller (:mod:`controllers.speed_control`). Imports only numpy, scipy, osqp, ruckig
and the standard library. See docs/controllers.md.
"""

from controllers.acc import (
    AccController,
    AccMode,
    AccParams,
    AccResult,
    AccSource,
    AccStatus,
    LeadState,
    braking_jerk_limit_mps3,
    required_decel_mps2,
    time_to_collision_s,
)
from controllers.path import TrackPath, wrap_angle_rad
from controllers.profiles import (
    Phase,
    ProfileKind,
    ProfileLimits,
    ProfileSamples,
    ProfileState,
    ProfileStatus,
    SpeedProfile,
    SpeedProfiler,
    curvature_speed_limit,
    speed_envelope,
)
from controllers.speed_control import SpeedCommand, SpeedController, SpeedControllerParams
from controllers.steering import SteeringCommand, SteeringController, SteeringParams, lqr_gains

__all__ = [
    "AccController",
    "AccMode",
    "AccParams",
    "AccResult",
    "AccSource",
    "AccStatus",
    "LeadState",
    "Phase",
    "ProfileKind",
    "ProfileLimits",
    "ProfileSamples",
    "ProfileState",
    "ProfileStatus",
    "SpeedCommand",
    "SpeedController",
    "SpeedControllerParams",
    "SpeedProfile",
    "SpeedProfiler",
    "SteeringCommand",
    "SteeringController",
    "SteeringParams",
    "TrackPath",
    "braking_jerk_limit_mps3",
    "curvature_speed_limit",
    "lqr_gains",
    "required_decel_mps2",
    "speed_envelope",
    "time_to_collision_s",
    "wrap_angle_rad",
]
