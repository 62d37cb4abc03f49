"""The turnaround's road frame and its moves: the rectangle of a
:class:`~ssti_plan.cim.TurnaroundRequest` and where it lies in the map (``road_for``,
:class:`RoadFrame`: origin on the right kerb abreast the ego's rear axle, x along the ego's
heading, y to its left), and a planned trajectory cut at its cusps into moves
(``split_moves``), each resampled as the path the car drives (``move_path``, also used by the
lane change and its receding horizon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maneuvers import Box, Road
from maneuvers import Trajectory as ManeuverTrajectory
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.messages import EgoState
from ssti_plan.path import ReferencePath


@dataclass(frozen=True)
class RoadFrame:
    """The rectangle's pose in the map: origin (x0, y0) [m] and heading [rad]."""

    x0_m: float
    y0_m: float
    yaw_rad: float

    def to_map(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return self.x0_m + c * x - s * y, self.y0_m + s * x + c * y

    def to_road(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map coordinates [m] in the rectangle's frame (the inverse of ``to_map``)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = np.asarray(x) - self.x0_m, np.asarray(y) - self.y0_m
        return c * dx + s * dy, -s * dx + c * dy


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

