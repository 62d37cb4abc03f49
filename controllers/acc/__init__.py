"""Adaptive cruise control as a linear MPC solved with OSQP (docs/controllers.md).

* ``params``: ``AccParams`` (tuning and limits), ``LeadState`` (the vehicle ahead);
* ``result``: ``AccResult`` and its ``AccStatus``, ``AccSource``, ``AccMode``;
* ``kinematics``: the stopping kinematics of the safety layers;
* ``qp``: ``AccQp``, the QP's formulation and per-tick data;
* ``solver``: the OSQP problems built once from it;
* ``controller``: ``AccController``, one tick: bounds, warm start, solve, emergency layer,
  fallback.
"""

from controllers.acc.controller import AccController
from controllers.acc.kinematics import (
    braking_jerk_limit_mps3,
    required_decel_mps2,
    time_to_collision_s,
)
from controllers.acc.params import TIME_GAP_RANGE_S, AccParams, LeadState
from controllers.acc.qp import AccQp
from controllers.acc.result import AccMode, AccResult, AccSource, AccStatus

__all__ = [
    "TIME_GAP_RANGE_S",
    "AccController",
    "AccMode",
    "AccParams",
    "AccQp",
    "AccResult",
    "AccSource",
    "AccStatus",
    "LeadState",
    "braking_jerk_limit_mps3",
    "required_decel_mps2",
    "time_to_collision_s",
]
