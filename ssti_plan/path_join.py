"""A path that starts where the car is: a smooth join from its pose onto a planned path.

A plan is built on the lanes; the car that asks for it (after a turnaround, a back-up or a
stop off the centre line) stands beside the lane, at an angle to it, or behind the plan's
first waypoint. Tracking the lane from there makes the steering controller turn the wheels
to full lock at a standstill and swing the car across the road as it pulls away. Instead the
path is extended back along its start tangent to the car when the car stands behind it, and
its first metres are bent so that it starts at the car, with the car's heading, and merges
into the planned path: a quintic lateral offset d(s) in the path's Frenet frame with
d(0) = d0, d'(0) = tan(heading error), d''(0) = 0 and d = d' = d'' = 0 at the merge point.
The merge length is the shortest (from ``min_length_m``, growing by ``growth``) whose
curvature stays within ``max_curvature_1pm`` beyond the path's own, capped by
``max_length_m`` and by the path's length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers import wrap_angle_rad
from ssti_plan.path import FloatArray, PathError, ReferencePath


@dataclass(frozen=True)
class JoinParams:
    """min_offset_m / min_heading_rad: below both the car counts as on the path (no join);
    max_heading_rad: beyond this the car is not driving along the path (no join: that is a
    turn, not a merge); min_length_m, max_length_m, growth: the merge lengths tried [m];
    max_curvature_1pm: curvature allowed beyond the path's own [1/m]; max_behind_m: the
    farthest the car may stand behind the path's start for a straight extension [m]."""

    min_offset_m: float = 0.15
    min_heading_rad: float = 0.05
    max_heading_rad: float = math.radians(60.0)
    min_length_m: float = 6.0
    max_length_m: float = 40.0
    growth: float = 1.3
    max_curvature_1pm: float = 0.08
    max_behind_m: float = 80.0


@dataclass(frozen=True)
class Join:
    """The joined path and the station map between it and the original: the original's
    station ``s`` lies at ``new_station(s)`` on the joined path (stations behind the car map
    to 0)."""

    path: ReferencePath
    behind_m: float  # straight extension added before the original start
    s0_m: float  # the car's station on the extended path
    length_m: float  # merge length on the extended path
    merge_s_m: float  # the merge point's station on the joined path

    def new_station(self, s_old: float | FloatArray) -> FloatArray:
        s_ext = np.asarray(s_old, dtype=float) + self.behind_m
        end = self.s0_m + self.length_m
        inside = (s_ext - self.s0_m) * self.merge_s_m / self.length_m
        return np.maximum(np.where(s_ext <= end, inside, s_ext - end + self.merge_s_m), 0.0)

    def old_station(self, s_new: FloatArray) -> FloatArray:
        s_new = np.asarray(s_new, dtype=float)
        s_ext = np.where(s_new <= self.merge_s_m,
                         self.s0_m + s_new * self.length_m / self.merge_s_m,
                         s_new - self.merge_s_m + self.s0_m + self.length_m)
        return s_ext - self.behind_m


def _h0(u: FloatArray) -> FloatArray:
    return 1.0 - u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _h1(u: FloatArray) -> FloatArray:
    return u - 6.0 * u**3 + 8.0 * u**4 - 3.0 * u**5


def _extended(path: ReferencePath, x_m: float, y_m: float, limit_m: float
              ) -> tuple[ReferencePath, float] | None:
    """The path extended straight back along its start tangent to the car's along-track
    position when the car stands behind the start (and the extension length)."""
    c, s = math.cos(path.yaw_rad[0]), math.sin(path.yaw_rad[0])
    along = (x_m - path.x_m[0]) * c + (y_m - path.y_m[0]) * s
    if along >= -1e-3:
        return path, 0.0
    if -along > limit_m:
        return None
    ds = float(path.s_m[1] - path.s_m[0]) if len(path.s_m) > 1 else 0.5
    n = max(int(math.ceil(-along / ds)), 1)
    back = np.linspace(along, 0.0, n + 1)[:-1]
    ext = np.column_stack([path.x_m[0] + back * c, path.y_m[0] + back * s])
    joined, knots = ReferencePath.through(np.vstack([ext, path.xy]), ds_m=ds)
    return joined, float(knots[n])


def _blend(path: ReferencePath, s0: float, length: float, d0: float, slope: float
           ) -> tuple[ReferencePath, float]:
    """The path from station s0 on with the offset blended out over ``length``; returns it
    and the merge point's station on it."""
    ds = float(path.s_m[1] - path.s_m[0])
    s_end = s0 + length
    n = max(int(math.ceil(length / ds)), 4) + 1
    ss = np.linspace(s0, s_end, n)
    u = (ss - s0) / length
    d = d0 * _h0(u) + slope * length * _h1(u)
    x = np.interp(ss, path.s_m, path.x_m)
    y = np.interp(ss, path.s_m, path.y_m)
    yaw = np.interp(ss, path.s_m, path.yaw_rad)
    head = np.column_stack([x - d * np.sin(yaw), y + d * np.cos(yaw)])
    rest = path.s_m > s_end + 1e-6
    tail = np.column_stack([path.x_m[rest], path.y_m[rest]])
    joined, knots = ReferencePath.through(np.vstack([head, tail]), ds_m=ds)
    return joined, float(knots[n - 1])


def join_path(path: ReferencePath, x_m: float, y_m: float, yaw_rad: float,
              params: JoinParams = JoinParams()) -> Join | None:
    """``path`` starting at the car's pose (x, y, yaw) and merging into it; None when the
    car is on it, stands across it, or too far behind it."""
    ext = _extended(path, x_m, y_m, params.max_behind_m)
    if ext is None:
        return None
    base, behind = ext
    proj = base.project(x_m, y_m)
    d0 = proj.lateral_m
    err = wrap_angle_rad(yaw_rad - proj.heading_error_rad)  # Projection holds the path's yaw
    if abs(d0) < params.min_offset_m and abs(err) < params.min_heading_rad and behind == 0.0:
        return None
    if abs(err) > params.max_heading_rad:
        return None
    s0 = proj.s_m
    room = base.length_m - s0
    slope = math.tan(err)
    length = params.min_length_m
    best: Join | None = None
    while length <= min(params.max_length_m, 0.8 * room):
        try:
            joined, merge_s = _blend(base, s0, length, d0, slope)
        except PathError:
            return None
        seg = joined.s_m <= merge_s
        own = np.abs(np.interp(s0 + joined.s_m[seg] * length / merge_s, base.s_m,
                               base.kappa_1pm))
        best = Join(joined, behind, s0, length, merge_s)
        if float(np.max(np.abs(joined.kappa_1pm[seg]) - own)) <= params.max_curvature_1pm:
            break
        length *= params.growth
    return best
