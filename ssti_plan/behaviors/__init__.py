"""Behaviours: the CIM's decisions turned into drivable runs (obstacle lane changes with the
NMPC, back-ups, U-turns and multi-point turns, reroutes), each validated before use and
returned as a typed :class:`BehaviorPlan` (a failure is a status the caller turns into a safe
stop)."""

from ssti_plan.behaviors.backup import backup_run
from ssti_plan.behaviors.lane_change import LaneChangeBehavior, LaneChangeTarget
from ssti_plan.behaviors.reroute import Reroute, reroute
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import join_runs, make_run, smooth_path, splice
from ssti_plan.behaviors.turnaround import TurnaroundBehavior
from ssti_plan.behaviors.turnaround_moves import RoadFrame, road_for, split_moves

__all__ = [
    "BehaviorPlan",
    "BehaviorStatus",
    "LaneChangeBehavior",
    "LaneChangeTarget",
    "Reroute",
    "RoadFrame",
    "TurnaroundBehavior",
    "backup_run",
    "failed",
    "join_runs",
    "make_run",
    "reroute",
    "road_for",
    "smooth_path",
    "splice",
    "split_moves",
]
