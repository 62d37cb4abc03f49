"""A path to track: poses of the rear-axle centre with curvature and gear, cusps allowed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["TrackPath", "wrap_angle_rad"]


def wrap_angle_rad(angle_rad: float | np.ndarray, period_rad: float = 2.0 * math.pi
                   ) -> float | np.ndarray:
    """Angle(s) wrapped to [-period/2, period/2) [rad]: [-pi, pi) by default; ``period_rad=pi``
    for an axis without direction, ``pi/2`` for a box's axes. The one angle-wrap helper of
    the project (``ssti_plan`` uses it too; ``rndf`` and ``maneuvers`` need none)."""
    half_rad = 0.5 * period_rad
    return (angle_rad + half_rad) % period_rad - half_rad


@dataclass(frozen=True, eq=False)
class TrackPath:
    """Reference poses of the rear-axle centre (arrays of equal length n >= 2).

    x_m, y_m: position [m]; yaw_rad: vehicle heading [rad] (the way the car faces, also when
    reversing); curvature_1pm: steering curvature tan(steer) / wheelbase [1/m] (positive
    turns left, same sign convention forward and in reverse, as ``maneuvers`` produces it);
    direction: +1 forward, -1 reverse per sample (a cusp is where it changes; the cusp sample
    belongs to the move that ends there).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    curvature_1pm: np.ndarray
    direction: np.ndarray

    def __post_init__(self) -> None:
        n = None
        for name in ("x_m", "y_m", "yaw_rad", "curvature_1pm"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"TrackPath.{name} must be 1-D, got shape {arr.shape}")
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ValueError(f"TrackPath.{name} has {arr.size} samples, x_m has {n}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"TrackPath.{name} must be finite")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        assert n is not None
        if n < 2:
            raise ValueError(f"TrackPath needs at least 2 samples, got {n}")
        d = np.asarray(self.direction, dtype=int)
        if d.shape != (n,) or not np.all(np.isin(d, (1, -1))):
            raise ValueError(f"TrackPath.direction must be {n} values of +1 or -1")
        d.setflags(write=False)
        object.__setattr__(self, "direction", d)

    @classmethod
    def from_poses(
        cls, x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, direction: np.ndarray
    ) -> TrackPath:
        """Builds the curvature from the heading change per travelled distance."""
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        yaw = np.unwrap(np.asarray(yaw_rad, dtype=float))
        d = np.asarray(direction, dtype=int)
        ds = np.hypot(np.diff(x), np.diff(y))
        dyaw = np.diff(yaw)
        with np.errstate(divide="ignore", invalid="ignore"):
            k_seg = np.where(ds > 1e-9, dyaw / ds, 0.0) * d[1:]
        k = np.concatenate((k_seg[:1], 0.5 * (k_seg[1:] + k_seg[:-1]), k_seg[-1:]))
        return cls(x, y, yaw, k, d)

    @property
    def n(self) -> int:
        return int(self.x_m.size)

    @cached_property
    def s_m(self) -> np.ndarray:
        """Travelled arc length at each sample [m] (grows in reverse too)."""
        ds = np.hypot(np.diff(self.x_m), np.diff(self.y_m))
        return np.concatenate(([0.0], np.cumsum(ds)))

    @cached_property
    def segments(self) -> tuple[tuple[int, int], ...]:
        """(first, last) sample index of each constant-direction move; consecutive moves share
        the cusp sample."""
        d = self.direction
        # the cusp sample belongs to the move ending there, so a change between i and i + 1
        # makes sample i the last of one move and the first of the next
        changes = np.flatnonzero(d[1:] != d[:-1])
        bounds = [0, *(int(c) for c in changes), self.n - 1]
        return tuple((bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1))

    def segment_direction(self, segment: int) -> int:
        """The gear of move ``segment``."""
        first, last = self.segments[segment]
        return int(self.direction[min(first + 1, last)])

    @property
    def cusp_indices(self) -> np.ndarray:
        """Sample indices of the cusps (direction reversals)."""
        return np.array([last for _, last in self.segments[:-1]], dtype=int)
