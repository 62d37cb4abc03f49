"""U-turns and multi-point turns as drive runs: the road rectangle is built from the MLR's
current and opposing lanes (the CIM's :class:`~ssti_plan.cim.TurnaroundRequest`), the
turnaround OCP (``maneuvers.plan_turnaround``: the paper's U-turn / K-turn rule) is solved in
the rectangle's frame, checked for feasibility inside the rectangle, transformed to the map
frame, and cut at the cusps into one run per move with the gear of the move.

Road frame: origin on the right kerb abreast the ego's rear axle, x along the ego's heading,
y to its left; the ego lane's centre is at y = lane width / 2 (the Road's convention), so the
rectangle is placed by the ego's own pose (the CIM requests the turn at rest, aligned in its
lane).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maneuvers import (
    Box,
    Road,
    TurnaroundConfig,
    TurnaroundKind,
    TurnaroundResult,
    VehicleParams,
    check_feasibility,
    plan_turnaround,
)
from maneuvers import Trajectory as ManeuverTrajectory
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import make_run
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.messages import EgoState
from ssti_plan.path import ReferencePath
from ssti_plan.sim.plant import Gear


@dataclass(frozen=True)
class RoadFrame:
    """The rectangle's pose in the map: origin (x0, y0) [m] and heading [rad]."""

    x0_m: float
    y0_m: float
    yaw_rad: float

    def to_map(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return self.x0_m + c * x - s * y, self.y0_m + s * x + c * y


def road_for(request: TurnaroundRequest, ego: EgoState, obstacle_boxes: tuple[Box, ...] = ()
             ) -> tuple[Road, RoadFrame]:
    """The turnaround rectangle of a request and where it lies in the map."""
    road = Road(width_m=request.road_width_m, lanes_each_way=request.lanes_each_way,
                space_ahead_m=max(request.space_ahead_m, 1.0),
                space_behind_m=max(request.space_behind_m, 1.0), obstacles=obstacle_boxes)
    half = road.start_y_m
    c, s = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
    # the kerb is half a lane to the ego's right
    frame = RoadFrame(ego.x_m + s * half, ego.y_m - c * half, ego.yaw_rad)
    return road, frame


def split_moves(traj: ManeuverTrajectory) -> list[tuple[int, int, int]]:
    """(first, last, gear) sample ranges of the moves between cusps (a cusp sample ends the
    move whose gear it has and starts the next)."""
    g = np.asarray(traj.gear)
    out: list[tuple[int, int, int]] = []
    start = 0
    for i in range(1, len(g)):
        if g[i] != g[i - 1]:
            out.append((start, i - 1, int(g[i - 1])))
            start = i - 1
    out.append((start, len(g) - 1, int(g[-1])))
    return [m for m in out if m[1] > m[0]]


def move_path(x_m: np.ndarray, y_m: np.ndarray, heading_rad: np.ndarray, steer_rad: np.ndarray,
              gear: int, wheelbase_m: float, ds_m: float = 0.25) -> ReferencePath | None:
    """The path of one move, resampled every ``ds_m`` along the travelled arc: positions from
    the trajectory, the yaw of the direction of travel (heading + pi in reverse) and the
    curvature of the travelled path from the steering angle, tan(steer) / L (its negative
    in reverse, where the heading turns the other way per metre travelled). None for a move
    shorter than 5 cm."""
    seg = np.hypot(np.diff(x_m), np.diff(y_m))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < 0.05:
        return None
    keep = np.concatenate([[True], seg > 1e-6])
    s, x, y = s[keep], x_m[keep], y_m[keep]
    yaw = np.unwrap(heading_rad[keep]) + (0.0 if gear > 0 else math.pi)
    kappa = np.tan(steer_rad[keep]) / wheelbase_m * (1.0 if gear > 0 else -1.0)
    n = max(int(math.ceil(s[-1] / ds_m)), 1) + 1
    q = np.linspace(0.0, s[-1], n)
    return ReferencePath(q, np.interp(q, s, x), np.interp(q, s, y), np.interp(q, s, yaw),
                         np.interp(q, s, kappa))


DEFAULT_TURNAROUND_CONFIG = TurnaroundConfig(edge_margin_m=0.25)
"""The closed-loop turnarounds without a config file; ``turnaround.cim_edge_margin_m``'s
default equals it (tests/api/test_config_sections.py)."""

class TurnaroundBehavior:
    """Plans turnarounds (the OCPs are cached inside ``maneuvers`` per phase count)."""

    def __init__(self, vehicle: VehicleParams, config: TurnaroundConfig | None = None,
                 lat_accel_mps2: float = 2.0) -> None:
        self.vehicle = vehicle
        self.config = config or DEFAULT_TURNAROUND_CONFIG
        self.lat_accel_mps2 = lat_accel_mps2
        self.last: TurnaroundResult | None = None

    def plan(self, request: TurnaroundRequest, ego: EgoState) -> BehaviorPlan:
        """One run per move (see the module docstring); a typed failure when no turnaround
        is feasible or the solution leaves the rectangle."""
        try:
            road, frame = road_for(request, ego)
        except ValueError as exc:
            return failed(BehaviorStatus.INVALID, f"turnaround road: {exc}")
        res = plan_turnaround(road, self.vehicle, self.config)
        self.last = res
        if not res.feasible or res.trajectory is None:
            return failed(BehaviorStatus.SOLVER_FAILED, f"turnaround: {res.reason or res.result.message}",
                          res.solve_time_s)
        tr = res.trajectory
        viol = check_feasibility(tr, self.vehicle, road.region())
        if viol:
            return failed(BehaviorStatus.INFEASIBLE, f"turnaround: {viol[0].message}",
                          res.solve_time_s, tr)
        xm, ym = frame.to_map(np.asarray(tr.x_m), np.asarray(tr.y_m))
        kind = "u_turn" if res.kind is TurnaroundKind.U_TURN else "k_turn"
        runs: list[DriveRun] = []
        moves = split_moves(tr)
        for k, (i0, i1, gear) in enumerate(moves):
            path = move_path(xm[i0:i1 + 1], ym[i0:i1 + 1],
                             np.asarray(tr.yaw_rad[i0:i1 + 1]) + frame.yaw_rad,
                             np.asarray(tr.steer_rad[i0:i1 + 1]), gear,
                             self.vehicle.wheelbase_m)
            if path is None:
                continue
            g = Gear.DRIVE if gear > 0 else Gear.REVERSE
            cap = self.config.max_speed_mps if gear > 0 else self.vehicle.max_reverse_speed_mps
            cap = min(cap, float(np.max(np.abs(tr.v_mps[i0:i1 + 1]))) + 0.5)
            runs.append(make_run(path, g, cap, self.lat_accel_mps2,
                                 (Mark(0.0, "turnaround", f"{kind} move {k + 1}/{len(moves)}",
                                       path.length_m, "left"),)))
        if not runs:
            return failed(BehaviorStatus.INVALID, "turnaround trajectory has no moves")
        return BehaviorPlan(BehaviorStatus.OK, tuple(runs), tr, res.solve_time_s,
                            f"{kind} in {res.n_phases} move(s)", kind)
