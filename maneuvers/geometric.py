"""The paper's geometric turnaround construction (seed and move count for the OCP).

Alternating arcs at the minimum turn radius: forward turning left, reverse turning right
(both increase the heading), each continued until a footprint corner meets the road edge
(or an obstacle box), until the heading reaches pi. The last move is forward. The result
tells the multi-phase OCP how many moves to expect and gives it an initial guess.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maneuvers.road import Box, Road
from maneuvers.trajectory import FORWARD, REVERSE
from maneuvers.vehicle import VehicleParams, footprint_corners


@dataclass(frozen=True)
class ArcMove:
    """One constant-curvature move: signed arc length [m] (negative = reverse) and curvature
    [1/m] of the rear axle, with the pose it starts from (x, y, yaw)."""

    start: tuple[float, float, float]
    ds_m: float
    kappa_1pm: float

    @property
    def gear(self) -> int:
        return FORWARD if self.ds_m >= 0 else REVERSE

    def end(self) -> tuple[float, float, float]:
        return arc_pose(self.start, self.kappa_1pm, self.ds_m)


@dataclass(frozen=True)
class GeometricTurnaround:
    """Result of the construction: the moves, and whether the heading reached pi."""

    moves: tuple[ArcMove, ...]
    reached_heading: bool
    final_yaw_rad: float

    @property
    def n_moves(self) -> int:
        return len(self.moves)

    def x_range_m(self, vehicle: VehicleParams, margin_m: float = 0.0,
                  samples_per_move: int = 24) -> tuple[float, float]:
        """The least and greatest x [m] the footprint (grown by ``margin_m``) reaches over
        the moves: the length of road the construction turns in."""
        corners = [footprint_corners(np.array([0.0]), np.array([0.0]), np.array([0.0]),
                                     vehicle, margin_m)]
        for m in self.moves:
            x, y, yaw = arc_pose(m.start, m.kappa_1pm, np.linspace(0.0, m.ds_m, samples_per_move))
            corners.append(footprint_corners(x, y, yaw, vehicle, margin_m))
        xs = np.concatenate([c[..., 0].ravel() for c in corners])
        return float(xs.min()), float(xs.max())


def arc_pose(start: tuple[float, float, float], kappa: float, ds: np.ndarray | float):
    """Pose(s) after driving a signed distance ``ds`` at curvature ``kappa`` from ``start``."""
    x, y, yaw = start
    ds = np.asarray(ds, dtype=float)
    yaw1 = yaw + kappa * ds
    if abs(kappa) < 1e-12:
        return x + ds * math.cos(yaw), y + ds * math.sin(yaw), yaw1
    return (x + (np.sin(yaw1) - math.sin(yaw)) / kappa,
            y - (np.cos(yaw1) - math.cos(yaw)) / kappa, yaw1)


def _fits(road: Road, vehicle: VehicleParams, x, y, yaw, margin_m: float) -> np.ndarray:
    """Per pose: the footprint grown by ``margin_m`` inside the rectangle and clear of every
    obstacle box (exact: a separating-axis test of the oriented footprint and the box)."""
    c = footprint_corners(x, y, yaw, vehicle, margin_m)
    x_min, y_min, x_max, y_max = road.bounds
    ok = np.all((c[..., 0] >= x_min) & (c[..., 0] <= x_max)
                & (c[..., 1] >= y_min) & (c[..., 1] <= y_max), axis=1)
    for b in road.obstacles:
        ok &= ~boxes_overlap(c, b)
    return ok


def boxes_overlap(corners: np.ndarray, box: Box) -> np.ndarray:
    """Whether each oriented rectangle (corners, shape (n, 4, 2), in order around it) overlaps
    the axis-aligned ``box`` (separating-axis test; touching counts as clear)."""
    bx = np.array([[box.x_min_m, box.y_min_m], [box.x_max_m, box.y_min_m],
                   [box.x_max_m, box.y_max_m], [box.x_min_m, box.y_max_m]])
    sep = ((corners[..., 0].max(axis=1) <= box.x_min_m) | (corners[..., 0].min(axis=1) >= box.x_max_m)
           | (corners[..., 1].max(axis=1) <= box.y_min_m) | (corners[..., 1].min(axis=1) >= box.y_max_m))
    for k in (0, 1):  # the rectangle's own two edge directions
        axis = corners[:, k + 1] - corners[:, k]                      # (n, 2)
        own = np.einsum("nij,nj->ni", corners, axis)                  # (n, 4)
        other = axis @ bx.T                                           # (n, 4)
        sep |= (own.max(axis=1) <= other.min(axis=1)) | (other.max(axis=1) <= own.min(axis=1))
    return ~sep


def _arc_search(road: Road, vehicle: VehicleParams, start, kappa: float, direction: int,
                max_dyaw: float, margin_m: float, step_rad: float) -> tuple[float, bool]:
    """(longest fitting signed arc length in heading steps of ``step_rad`` up to
    ``max_dyaw``, whether the start fits)."""
    n = max(2, int(math.ceil(max_dyaw / step_rad)) + 1)
    ds = direction * np.linspace(0.0, max_dyaw / abs(kappa), n)
    x, y, yaw = arc_pose(start, kappa, ds)
    ok = _fits(road, vehicle, x, y, yaw, margin_m)
    if not ok[0]:
        return 0.0, False
    bad = np.flatnonzero(~ok)
    return float(ds[n - 1 if bad.size == 0 else int(bad[0]) - 1]), True


def _longest_arc(road: Road, vehicle: VehicleParams, start, kappa: float, direction: int,
                 max_dyaw: float, margin_m: float, step_rad: float = math.radians(0.5)) -> float:
    """Longest signed arc length from ``start`` keeping the footprint inside (<= max_dyaw).
    When not even one heading step fits, that step is searched again at 1/20 of it: a car
    wedged across a narrow road gains little heading per move, and the moves must go on."""
    ds, fits = _arc_search(road, vehicle, start, kappa, direction, max_dyaw, margin_m, step_rad)
    if ds == 0.0 and fits:
        ds, _ = _arc_search(road, vehicle, start, kappa, direction,
                            min(max_dyaw, step_rad), margin_m, step_rad / 20.0)
    return ds


def construct(road: Road, vehicle: VehicleParams, *, margin_m: float = 0.05,
              max_moves: int = 15, target_yaw_rad: float = math.pi) -> GeometricTurnaround:
    """Alternate R_min arcs until a corner meets the edge; stop when the heading is pi."""
    kappa = 1.0 / vehicle.min_turn_radius_m
    pose = (0.0, road.start_y_m, 0.0)
    moves: list[ArcMove] = []
    for i in range(max_moves):
        direction = FORWARD if i % 2 == 0 else REVERSE
        k = kappa if direction == FORWARD else -kappa  # both raise the heading
        remaining = target_yaw_rad - pose[2]
        ds = _longest_arc(road, vehicle, pose, k, direction, remaining, margin_m)
        if abs(ds) < 1e-6:
            break
        move = ArcMove(pose, ds, k)
        moves.append(move)
        pose = tuple(float(v) for v in move.end())
        if pose[2] >= target_yaw_rad - 1e-6:
            if direction == FORWARD:
                return GeometricTurnaround(tuple(moves), True, pose[2])
            # a reverse move reached pi: one forward straight move finishes
            moves.append(ArcMove(pose, 0.5, 0.0))
            return GeometricTurnaround(tuple(moves), True, pose[2])
    return GeometricTurnaround(tuple(moves), False, pose[2])


def seed_moves(road: Road, vehicle: VehicleParams, n_phases: int,
               margin_m: float = 0.05) -> tuple[ArcMove, ...]:
    """Exactly ``n_phases`` alternating moves (forward first and last) as an OCP seed.

    The construction is run with growing extra edge margins until it needs ``n_phases``
    moves; failing that, its moves are truncated (the last one then turns to heading pi
    regardless of the edges) or padded with short moves.
    """
    kappa = 1.0 / vehicle.min_turn_radius_m
    best: tuple[ArcMove, ...] | None = None
    for extra in (0.0, 0.15, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0):
        g = construct(road, vehicle, margin_m=margin_m + extra, max_moves=n_phases)
        if g.reached_heading and g.n_moves == n_phases:
            return g.moves
        if best is None:
            best = g.moves
    moves = list(best or ())[: max(0, n_phases - 1)]
    pose = moves[-1].end() if moves else (0.0, road.start_y_m, 0.0)
    pose = tuple(float(v) for v in pose)
    while len(moves) < n_phases - 1:
        direction = FORWARD if len(moves) % 2 == 0 else REVERSE
        m = ArcMove(pose, 0.5 * direction, kappa * direction)
        moves.append(m)
        pose = tuple(float(v) for v in m.end())
    remaining = max(math.pi - pose[2], 0.05)
    moves.append(ArcMove(pose, remaining / kappa, kappa))
    return tuple(moves)


def turn_room_shortfall(road: Road, vehicle: VehicleParams, margin_m: float = 0.05) -> str:
    """Why the car can never turn around in the rectangle ("" when it may).

    Turning from heading 0 to pi, the heading passes atan(L / w) (L, w: length and width
    grown by ``margin_m`` on every side), where the footprint spans its diagonal
    sqrt(L^2 + w^2) across the road, and atan(w / L), where it spans the diagonal along it:
    the road's width and its free length (behind plus ahead) must both hold the diagonal.
    A necessary condition (obstacles aside), exact for the rectangle.
    """
    diag = math.hypot(vehicle.length_m + 2.0 * margin_m, vehicle.width_m + 2.0 * margin_m)
    room = {"width": road.width_m, "free length": road.space_ahead_m + road.space_behind_m}
    for what, metres in room.items():
        if diag > metres:
            return (f"the car cannot stand across the road at every heading a turn passes: "
                    f"its diagonal with {margin_m:.2f} m margins ({diag:.2f} m) exceeds the "
                    f"road's {what} ({metres:.2f} m)")
    return ""
