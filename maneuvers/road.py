"""The turnaround road: a rectangle with lanes each way and optional blocking boxes."""

from __future__ import annotations

import math
from dataclasses import dataclass

import shapely


@dataclass(frozen=True)
class Box:
    """An axis-aligned obstacle box [m] in road coordinates."""

    x_min_m: float
    y_min_m: float
    x_max_m: float
    y_max_m: float

    def __post_init__(self) -> None:
        vals = (self.x_min_m, self.y_min_m, self.x_max_m, self.y_max_m)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"Box coordinates must be finite, got {vals}")
        if not (self.x_min_m < self.x_max_m and self.y_min_m < self.y_max_m):
            raise ValueError(f"Box must have x_min < x_max and y_min < y_max, got {vals}")

    @property
    def centre(self) -> tuple[float, float]:
        return 0.5 * (self.x_min_m + self.x_max_m), 0.5 * (self.y_min_m + self.y_max_m)

    @property
    def half_size(self) -> tuple[float, float]:
        return 0.5 * (self.x_max_m - self.x_min_m), 0.5 * (self.y_max_m - self.y_min_m)


@dataclass(frozen=True)
class Road:
    """The free space of a turnaround: -space_behind_m <= x <= space_ahead_m, 0 <= y <= width_m.

    The ego starts with its rear axle at (0, lane_width / 2) heading +x (yaw 0) in the lane
    nearest y = 0; the goal is the centre of the lane nearest y = width_m heading -x
    (yaw pi), at any x. Lanes have width ``width_m / (2 lanes_each_way)``.

    width_m: road width, kerb to kerb [m].
    lanes_each_way: lanes per direction (>= 1).
    space_ahead_m: free length ahead of the rear axle (A) [m].
    space_behind_m: free length behind the rear axle (B) [m].
    obstacles: boxes that block part of the rectangle (e.g. the blockage ahead).
    """

    width_m: float
    lanes_each_way: int = 1
    space_ahead_m: float = 30.0
    space_behind_m: float = 10.0
    obstacles: tuple[Box, ...] = ()

    def __post_init__(self) -> None:
        for name in ("width_m", "space_ahead_m", "space_behind_m"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"Road.{name} must be finite and > 0, got {v!r}")
        if not isinstance(self.lanes_each_way, int) or self.lanes_each_way < 1:
            raise ValueError(f"Road.lanes_each_way must be an integer >= 1, got {self.lanes_each_way!r}")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    @property
    def lane_width_m(self) -> float:
        """Width of one lane [m]."""
        return self.width_m / (2 * self.lanes_each_way)

    @property
    def start_y_m(self) -> float:
        """Centre of the ego lane [m]."""
        return 0.5 * self.lane_width_m

    @property
    def goal_y_m(self) -> float:
        """Centre of the furthest opposing lane [m]."""
        return self.width_m - 0.5 * self.lane_width_m

    @property
    def opposing_distance_m(self) -> float:
        """Lateral distance from the ego lane centre to the furthest opposing lane centre [m]."""
        return self.goal_y_m - self.start_y_m

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the rectangle [m]."""
        return (-self.space_behind_m, 0.0, self.space_ahead_m, self.width_m)

    def region(self) -> shapely.Geometry:
        """The drivable region: the rectangle minus the obstacle boxes (shapely)."""
        rect = shapely.box(*self.bounds)
        for b in self.obstacles:
            rect = rect.difference(shapely.box(b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m))
        return rect
