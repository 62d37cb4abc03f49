"""CasADi optimal-control maneuvers: lane changes (Frenet NMPC), U-turns, K-point turns.

Imports only numpy, casadi, shapely and the standard library; takes numpy arrays and the
small frozen dataclasses defined here, returns typed results (see docs/maneuvers.md).
"""

from maneuvers.backup import BackupConfig, plan_backup
from maneuvers.dynamics import cartesian_step_function, frenet_step_function, simulate_cartesian
from maneuvers.feasibility import (
    FeasibilityTolerances,
    Violation,
    ViolationKind,
    check_feasibility,
)
from maneuvers.geometric import ArcMove, GeometricTurnaround, construct
from maneuvers.lane_change import LaneChangePlanner
from maneuvers.lane_change_core import TickInputs
from maneuvers.lane_change_length import (
    LaneChangeComfort,
    LaneChangeLength,
    lane_change_length,
    minimal_lane_change_m,
    quintic_offset,
    quintic_path_length_m,
    shortest_lane_change_m,
)
from maneuvers.lane_change_plan import LaneChangePlan, plan_lane_change
from maneuvers.lane_change_problem import (
    FrenetState,
    LaneChangeConfig,
    LaneChangeRequest,
    Obstacle,
    inflate_ellipse,
)
from maneuvers.reference import ReferencePath
from maneuvers.result import ManeuverResult, ManeuverStatus
from maneuvers.road import Box, Road
from maneuvers.trajectory import FORWARD, REVERSE, Trajectory, TrajectorySample
from maneuvers.turnaround import (
    PhaseAttempt,
    TurnaroundConfig,
    TurnaroundKind,
    TurnaroundResult,
    moves_lower_bound,
    plan_turnaround,
)
from maneuvers.vehicle import VehicleParams, footprint_corners

__all__ = [
    "FORWARD",
    "REVERSE",
    "ArcMove",
    "BackupConfig",
    "Box",
    "FeasibilityTolerances",
    "FrenetState",
    "GeometricTurnaround",
    "LaneChangeComfort",
    "LaneChangeConfig",
    "LaneChangeLength",
    "LaneChangePlan",
    "LaneChangePlanner",
    "LaneChangeRequest",
    "ManeuverResult",
    "ManeuverStatus",
    "Obstacle",
    "PhaseAttempt",
    "ReferencePath",
    "Road",
    "Trajectory",
    "TickInputs",
    "TrajectorySample",
    "TurnaroundConfig",
    "TurnaroundKind",
    "TurnaroundResult",
    "VehicleParams",
    "Violation",
    "ViolationKind",
    "cartesian_step_function",
    "check_feasibility",
    "construct",
    "footprint_corners",
    "inflate_ellipse",
    "frenet_step_function",
    "lane_change_length",
    "minimal_lane_change_m",
    "quintic_path_length_m",
    "shortest_lane_change_m",
    "moves_lower_bound",
    "plan_backup",
    "plan_lane_change",
    "plan_turnaround",
    "quintic_offset",
    "simulate_cartesian",
]
