"""The collision checks' vocabulary: the vehicle footprint (``VehicleDims``), the trajectory to
check (rear-axle poses over time), moving obstacles predicted on the tick's time grid, and the
results (``Contact``, ``CollisionResult``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssti_plan.perception.types import FloatArray, ObstacleBox, _frozen_array


@dataclass(frozen=True)
class VehicleDims:
    """Vehicle footprint: overall length and width [m], rear overhang = rear axle to rear
    bumper [m]. Trajectories give the rear-axle pose."""

    length_m: float = 4.8
    width_m: float = 1.9
    rear_overhang_m: float = 1.0

    def __post_init__(self) -> None:
        if not (self.length_m > 0.0 and self.width_m > 0.0):
            raise ValueError(
                f"VehicleDims: length_m and width_m must be > 0, got {self.length_m}, "
                f"{self.width_m}"
            )
        if not 0.0 <= self.rear_overhang_m < self.length_m:
            raise ValueError(
                f"VehicleDims.rear_overhang_m must be in [0, length_m), got {self.rear_overhang_m}"
            )

    @property
    def centre_offset_m(self) -> float:
        """Rear axle to footprint centre, forward [m]."""
        return 0.5 * self.length_m - self.rear_overhang_m

    @property
    def max_corner_radius_m(self) -> float:
        """Largest distance from the rear axle to a footprint corner [m]."""
        return math.hypot(
            max(self.length_m - self.rear_overhang_m, self.rear_overhang_m), 0.5 * self.width_m
        )


@dataclass(frozen=True)
class Trajectory:
    """Rear-axle poses over time: t_s [s] (strictly increasing), x_m, y_m [m], yaw_rad [rad],
    each (N,), N >= 1."""

    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray

    def __post_init__(self) -> None:
        n = None
        for name in ("t_s", "x_m", "y_m", "yaw_rad"):
            a = _frozen_array(getattr(self, name))
            if a.ndim != 1 or a.size == 0:
                raise ValueError(f"Trajectory.{name} must be a non-empty 1-D array")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"Trajectory.{name} must be finite")
            if n is not None and a.size != n:
                raise ValueError(f"Trajectory.{name} has {a.size} samples, t_s has {n}")
            n = a.size
            object.__setattr__(self, name, a)
        if np.any(np.diff(self.t_s) <= 0.0):
            raise ValueError("Trajectory.t_s must be strictly increasing")

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.size)


@dataclass(frozen=True)
class PredictedObstacle:
    """A moving obstacle's predicted box on the tick's time grid: id, full extents [m], and the
    box centre x_m, y_m [m] and yaw_rad [rad] at each grid time, each (N,)."""

    id: str
    length_m: float
    width_m: float
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray

    def __post_init__(self) -> None:
        if not (self.length_m > 0.0 and self.width_m > 0.0):
            raise ValueError(f"PredictedObstacle {self.id!r}: extents must be > 0")
        n = None
        for name in ("x_m", "y_m", "yaw_rad"):
            a = _frozen_array(getattr(self, name))
            if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
                raise ValueError(f"PredictedObstacle {self.id!r}: {name} must be finite, 1-D")
            if n is not None and a.size != n:
                raise ValueError(f"PredictedObstacle {self.id!r}: {name} length differs")
            n = a.size
            object.__setattr__(self, name, a)

    @staticmethod
    def constant_velocity(box: ObstacleBox, times_s: FloatArray, t0_s: float = 0.0
                          ) -> PredictedObstacle:
        """Predict ``box`` (observed at ``t0_s``) with its velocity over ``times_s``."""
        dt = np.asarray(times_s, dtype=float) - t0_s
        return PredictedObstacle(
            box.id,
            box.length_m,
            box.width_m,
            box.x_m + box.vx_mps * dt,
            box.y_m + box.vy_mps * dt,
            np.full(dt.shape, box.yaw_rad),
        )


@dataclass(frozen=True)
class Contact:
    """The first contact along a trajectory.

    obstacle_id: what is hit. interval_index: the trajectory interval [k, k+1] whose swept box
    touches the (margin-inflated) obstacle. time_s: earliest time of contact, refined by
    bisection on the interpolated pose (the interval start when the sample itself collides).
    between_samples: neither the footprint at sample k nor at k+1 collides; only the sweep does.
    """

    obstacle_id: str
    interval_index: int
    time_s: float
    between_samples: bool


@dataclass(frozen=True)
class CollisionResult:
    """Result of ``check``.

    collides: some swept footprint comes within the safety margin of an obstacle.
    first_contact: the earliest such contact (None when ``collides`` is False).
    min_distance_m: smallest distance between the un-inflated swept footprint and any
    obstacle [m] (a moving obstacle counts with its swept box over the same interval; 0 when
    they overlap; inf without obstacles). closest_obstacle_id: which.
    n_candidates: (interval or tree group, obstacle) pairs the separating-axis pruning /
    tree broadphase passed to the fcl narrowphase (diagnostics).
    """

    collides: bool
    first_contact: Contact | None
    min_distance_m: float
    closest_obstacle_id: str | None
    n_candidates: int

    @property
    def first_contact_time_s(self) -> float:
        """Time of the first contact [s], inf when there is none."""
        return self.first_contact.time_s if self.first_contact is not None else math.inf

    @property
    def first_contact_index(self) -> int:
        """Interval index of the first contact, -1 when there is none."""
        return self.first_contact.interval_index if self.first_contact is not None else -1
