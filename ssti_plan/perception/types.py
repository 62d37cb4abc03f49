"""Data types of the perception pipeline: poses, world obstacles, scans, clusters, box fits,
tracked objects.

All types are frozen dataclasses; numpy arrays held by them are made read-only on construction
(`_frozen_array`) so that a ``Scan`` handed to several consumers cannot be altered by one of them.
Frames: the world frame is the local metric map frame (x east, y north, metres); yaw is measured
counter-clockwise from +x in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from controllers import wrap_angle_rad

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def _frozen_array(values: object, dtype: type = np.float64) -> NDArray:
    """A read-only copy of ``values`` as a numpy array of ``dtype``."""
    arr = np.array(values, dtype=dtype, copy=True)
    arr.flags.writeable = False
    return arr


def box_corners_xy(
    x_m: FloatArray, y_m: FloatArray, yaw_rad: FloatArray, length_m: FloatArray, width_m: FloatArray
) -> FloatArray:
    """Corners (..., 4, 2) [m] of boxes given by centre, yaw and full extents (broadcast
    arrays), counter-clockwise: front-left, rear-left, rear-right, front-right."""
    c = np.cos(yaw_rad)[..., None]
    s = np.sin(yaw_rad)[..., None]
    hl = 0.5 * np.asarray(length_m)[..., None] * np.array([1.0, -1.0, -1.0, 1.0])
    hw = 0.5 * np.asarray(width_m)[..., None] * np.array([1.0, 1.0, -1.0, -1.0])
    x = np.asarray(x_m)[..., None] + c * hl - s * hw
    y = np.asarray(y_m)[..., None] + s * hl + c * hw
    return np.stack((x, y), axis=-1)


class BoxLike(Protocol):
    """What the placement on the lanes (``ssti_plan.cim.observe``) reads of an object: an id,
    an oriented box (centre [m], yaw [rad], full length and width [m]) and a world-frame
    velocity [m/s]. ``TrackedObject`` and ``ObstacleBox`` both are; an ``is_moving``
    attribute, when the object has one, is its static/moving class."""

    @property
    def id(self) -> int | str: ...
    @property
    def x_m(self) -> float: ...
    @property
    def y_m(self) -> float: ...
    @property
    def yaw_rad(self) -> float: ...
    @property
    def length_m(self) -> float: ...
    @property
    def width_m(self) -> float: ...
    @property
    def vx_mps(self) -> float: ...
    @property
    def vy_mps(self) -> float: ...


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: position [m] and yaw [rad] in the world frame."""

    x_m: float
    y_m: float
    yaw_rad: float

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "yaw_rad"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"Pose2D.{name} must be finite, got {getattr(self, name)!r}")

    def compose(self, local: Pose2D) -> Pose2D:
        """The world pose of ``local`` given in this pose's frame."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return Pose2D(
            self.x_m + c * local.x_m - s * local.y_m,
            self.y_m + s * local.x_m + c * local.y_m,
            float(wrap_angle_rad(self.yaw_rad + local.yaw_rad)),
        )


@dataclass(frozen=True)
class ObstacleBox:
    """An oriented-box obstacle in the world.

    id: unique name. x_m, y_m: centre of the box [m]. yaw_rad: direction of the length axis.
    length_m, width_m: full extents [m] (> 0). vx_mps, vy_mps: world-frame velocity [m/s]
    (zero for a static obstacle).
    """

    id: str
    x_m: float
    y_m: float
    yaw_rad: float
    length_m: float
    width_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "yaw_rad", "vx_mps", "vy_mps"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"ObstacleBox {self.id!r}: {name} must be finite")
        if not (self.length_m > 0.0 and self.width_m > 0.0):
            raise ValueError(
                f"ObstacleBox {self.id!r}: length_m and width_m must be > 0, "
                f"got {self.length_m}, {self.width_m}"
            )

    @property
    def speed_mps(self) -> float:
        """Speed [m/s]."""
        return math.hypot(self.vx_mps, self.vy_mps)

    @property
    def is_moving(self) -> bool:
        """True when the obstacle has a non-zero velocity."""
        return self.vx_mps != 0.0 or self.vy_mps != 0.0

    def corners_xy(self) -> FloatArray:
        """The four corners (4, 2) [m], counter-clockwise: front-left, rear-left, rear-right,
        front-right."""
        return box_corners_xy(
            np.float64(self.x_m),
            np.float64(self.y_m),
            np.float64(self.yaw_rad),
            np.float64(self.length_m),
            np.float64(self.width_m),
        )

    def at_time(self, dt_s: float) -> ObstacleBox:
        """The box after ``dt_s`` seconds of constant-velocity motion."""
        return ObstacleBox(
            self.id,
            self.x_m + self.vx_mps * dt_s,
            self.y_m + self.vy_mps * dt_s,
            self.yaw_rad,
            self.length_m,
            self.width_m,
            self.vx_mps,
            self.vy_mps,
        )


@dataclass(frozen=True)
class ObstaclePolygon:
    """A polygonal obstacle (a simple polygon, e.g. a building corner or a barrier).

    vertices_xy: (N, 2) vertices [m], N >= 3, in either winding order.
    vx_mps, vy_mps: world-frame velocity of the whole polygon [m/s].
    """

    id: str
    vertices_xy: FloatArray
    vx_mps: float = 0.0
    vy_mps: float = 0.0

    def __post_init__(self) -> None:
        v = _frozen_array(self.vertices_xy)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise ValueError(
                f"ObstaclePolygon {self.id!r}: vertices_xy must be (N>=3, 2), got {v.shape}"
            )
        if not np.all(np.isfinite(v)):
            raise ValueError(f"ObstaclePolygon {self.id!r}: vertices_xy must be finite")
        object.__setattr__(self, "vertices_xy", v)

    @property
    def is_moving(self) -> bool:
        """True when the polygon has a non-zero velocity."""
        return self.vx_mps != 0.0 or self.vy_mps != 0.0

    def at_time(self, dt_s: float) -> ObstaclePolygon:
        """The polygon after ``dt_s`` seconds of constant-velocity motion."""
        shift = np.array([self.vx_mps, self.vy_mps]) * dt_s
        return ObstaclePolygon(self.id, self.vertices_xy + shift, self.vx_mps, self.vy_mps)


Obstacle = ObstacleBox | ObstaclePolygon


def obstacle_outline_xy(obstacle: Obstacle) -> FloatArray:
    """The closed outline of an obstacle as (N, 2) vertices [m] (not repeated at the end)."""
    if isinstance(obstacle, ObstacleBox):
        return obstacle.corners_xy()
    return np.asarray(obstacle.vertices_xy)


@dataclass(frozen=True)
class Scan:
    """One LIDAR sweep.

    t_s: time stamp [s]. sensor_pose: pose of the scanner in the world frame.
    angles_rad: (B,) beam angles relative to the scanner heading [rad], increasing.
    ranges_m: (B,) measured ranges [m]; ``inf`` where the beam returned nothing.
    hit: (B,) True where the beam hit an obstacle within range.
    points_xy: (B, 2) hit points in the world frame [m]; NaN where ``hit`` is False.
    hit_ids: (B,) index into the scanned obstacle list of the obstacle each beam hit, -1 if none
    (simulation ground truth, used by tests and for scoring; never by the tracker).
    wraps: True when the field of view is a full circle (first and last beam are neighbours).
    """

    t_s: float
    sensor_pose: Pose2D
    angles_rad: FloatArray
    ranges_m: FloatArray
    hit: BoolArray
    points_xy: FloatArray
    hit_ids: IntArray
    wraps: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "angles_rad", _frozen_array(self.angles_rad))
        object.__setattr__(self, "ranges_m", _frozen_array(self.ranges_m))
        object.__setattr__(self, "hit", _frozen_array(self.hit, np.bool_))
        object.__setattr__(self, "points_xy", _frozen_array(self.points_xy))
        object.__setattr__(self, "hit_ids", _frozen_array(self.hit_ids, np.int64))
        n = self.angles_rad.shape[0]
        for name in ("ranges_m", "hit", "hit_ids"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"Scan.{name} must have shape ({n},)")
        if self.points_xy.shape != (n, 2):
            raise ValueError(f"Scan.points_xy must have shape ({n}, 2)")

    @property
    def n_beams(self) -> int:
        """Number of beams."""
        return int(self.angles_rad.shape[0])


@dataclass(frozen=True)
class Cluster:
    """A group of scan points believed to come from one object.

    points_xy: (N, 2) points in the world frame [m], in beam order. beam_indices: (N,) their
    beams. sensor_xy: the scanner position when they were measured [m] (for the box fit: which
    sides of a box are visible). beam_step_rad: angle between neighbouring beams [rad] (0 when
    unknown); lets the box fit place an object's ends between the last hit and the next beam.
    start_occluded, end_occluded: the beam just before the first point (after the last point)
    hit something closer, so the object may continue hidden behind it.
    """

    points_xy: FloatArray
    beam_indices: IntArray
    sensor_xy: tuple[float, float]
    beam_step_rad: float = 0.0
    start_occluded: bool = False
    end_occluded: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "points_xy", _frozen_array(self.points_xy))
        object.__setattr__(self, "beam_indices", _frozen_array(self.beam_indices, np.int64))
        if self.points_xy.ndim != 2 or self.points_xy.shape[1] != 2 or len(self.points_xy) < 1:
            raise ValueError(f"Cluster.points_xy must be (N>=1, 2), got {self.points_xy.shape}")

    @property
    def n_points(self) -> int:
        """Number of points."""
        return int(self.points_xy.shape[0])

    @property
    def centroid_xy(self) -> tuple[float, float]:
        """Mean of the points [m]."""
        c = self.points_xy.mean(axis=0)
        return float(c[0]), float(c[1])


@dataclass(frozen=True)
class BoxFit:
    """An oriented box fitted to a cluster.

    x_m, y_m: box centre [m]. yaw_rad: direction of the length axis, in [-pi/2, pi/2) (a box
    is symmetric, so a fit alone cannot tell front from back). length_m >= width_m [m].
    visible_length_m, visible_width_m: extents actually covered by points before any prior
    extension [m], centred at visible_center_xy [m]. shape: ``"L"`` when two sides were seen,
    ``"I"`` when one side (or a point) was seen and the hidden depth came from the prior.
    length_seen, width_seen: the visible extent along that axis is a measurement of the whole
    side (not thin, not seen at a grazing angle, not cut by an occluder).
    grow_length_xy, grow_width_xy: world unit vectors along the length / width axis pointing to
    where the hidden part of the box lies (away from the scanner, or towards an occluded end).
    n_points: points of the cluster.
    """

    x_m: float
    y_m: float
    yaw_rad: float
    length_m: float
    width_m: float
    visible_length_m: float
    visible_width_m: float
    shape: str
    n_points: int
    visible_center_xy: tuple[float, float]
    length_seen: bool
    width_seen: bool
    grow_length_xy: tuple[float, float]
    grow_width_xy: tuple[float, float]
    cluster: Cluster | None = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class TrackedObject:
    """A tracked object, as reported to the rest of the system.

    id: stable track number. x_m, y_m: box centre [m]. yaw_rad: heading [rad] (the velocity
    direction for movers; the box axis, modulo pi, for static objects). length_m, width_m:
    box extents [m]. vx_mps, vy_mps: estimated velocity [m/s]. speed_mps: its norm.
    is_moving: static/moving classification (with hysteresis). age_s: time since the first
    detection [s]. hits: number of associated detections. misses: consecutive scans without a
    detection. pos_std_m: 1-sigma position uncertainty (sqrt of the mean of the x/y variances).
    """

    id: int
    x_m: float
    y_m: float
    yaw_rad: float
    length_m: float
    width_m: float
    vx_mps: float
    vy_mps: float
    speed_mps: float
    is_moving: bool
    age_s: float
    hits: int
    misses: int
    pos_std_m: float

    def corners_xy(self) -> FloatArray:
        """The four box corners (4, 2) [m]."""
        return ObstacleBox(
            str(self.id), self.x_m, self.y_m, self.yaw_rad, self.length_m, self.width_m
        ).corners_xy()

    def as_obstacle(self) -> ObstacleBox:
        """The track as an ``ObstacleBox`` with its estimated velocity (for prediction and
        collision checking)."""
        return ObstacleBox(
            f"track{self.id}",
            self.x_m,
            self.y_m,
            self.yaw_rad,
            self.length_m,
            self.width_m,
            self.vx_mps if self.is_moving else 0.0,
            self.vy_mps if self.is_moving else 0.0,
        )
