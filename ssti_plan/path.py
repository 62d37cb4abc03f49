"""Reference paths: smooth, arc-length parametrised curves through map points.

A :class:`ReferencePath` is what Basic Mobility hands to Vehicle Path and the controller: dense
samples (``ds_m`` apart) of position, heading and curvature over arc length ``s``. It is built
by a chord-length parametrised cubic spline through the given points (lane waypoints, turn
curves, lane-change blends), then resampled uniformly in arc length, so curvature is continuous
along a lane. Projection of a point onto the path is a windowed nearest-segment search around a
hint station, so a closed-loop tick costs O(window), not O(path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from controllers import wrap_angle_rad

FloatArray = NDArray[np.float64]


class PathError(ValueError):
    """A path cannot be built from the given points (too few, duplicates only, non-finite)."""


@dataclass(frozen=True)
class Projection:
    """A point seen from the path: station, signed lateral offset (left +), heading error."""

    s_m: float
    lateral_m: float
    heading_error_rad: float
    index: int


@dataclass(frozen=True, eq=False)
class ReferencePath:
    """Uniform arc-length samples of a smooth planar curve (arrays of equal length)."""

    s_m: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    kappa_1pm: FloatArray

    def __post_init__(self) -> None:
        n = len(self.s_m)
        for name in ("x_m", "y_m", "yaw_rad", "kappa_1pm"):
            if len(getattr(self, name)) != n:
                raise PathError(f"ReferencePath.{name} has {len(getattr(self, name))} samples, "
                                f"s_m has {n}")
        if n < 2:
            raise PathError("a reference path needs at least 2 samples")

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def xy(self) -> FloatArray:
        return np.column_stack([self.x_m, self.y_m])

    @classmethod
    def from_points(cls, points_xy: FloatArray, ds_m: float = 0.5,
                    spline: bool = True) -> ReferencePath:
        """A smooth path through ``points_xy`` (N x 2), resampled every ``ds_m`` metres.

        Consecutive duplicate points are dropped. With two points (or ``spline=False``) the
        path is the polyline itself (curvature zero on straight pieces).
        """
        return cls.through(points_xy, ds_m, spline)[0]

    @classmethod
    def through(cls, points_xy: FloatArray, ds_m: float = 0.5,
                spline: bool = True) -> tuple[ReferencePath, FloatArray]:
        """Like :meth:`from_points`, plus the station [m] of every input point on the path
        (a repeated point gets the station of its first copy)."""
        pts = np.asarray(points_xy, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise PathError(f"points must be an N x 2 array, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise PathError("points contain NaN or infinity")
        if not ds_m > 0:
            raise PathError(f"ds_m must be > 0, got {ds_m}")
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6
        owner = np.cumsum(keep) - 1  # input point -> index of the kept point it equals
        pts = pts[keep]
        if len(pts) < 2:
            raise PathError("a path needs at least two distinct points")
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if len(pts) == 2 or not spline:
            return cls._from_polyline(pts, chord, ds_m), chord[owner]
        cs = CubicSpline(chord, pts, bc_type="not-a-knot")
        # integrate the true arc length of the spline on a fine grid, then resample uniformly
        fine = np.linspace(0.0, chord[-1], max(int(chord[-1] / (ds_m / 4.0)), 8) + 1)
        d1 = cs(fine, 1)
        speed = np.linalg.norm(d1, axis=1)
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(fine))])
        n = max(int(math.ceil(arc[-1] / ds_m)), 1) + 1
        s = np.linspace(0.0, arc[-1], n)
        u = np.interp(s, arc, fine)
        p, d1, d2 = cs(u), cs(u, 1), cs(u, 2)
        yaw = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        denom = np.maximum(np.linalg.norm(d1, axis=1) ** 3, 1e-12)
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / denom
        knots = np.interp(chord, fine, arc)[owner]
        return cls(s, p[:, 0].copy(), p[:, 1].copy(), yaw, kappa), knots

    @classmethod
    def _from_polyline(cls, pts: FloatArray, chord: FloatArray, ds_m: float) -> ReferencePath:
        n = max(int(math.ceil(chord[-1] / ds_m)), 1) + 1
        s = np.linspace(0.0, chord[-1], n)
        x = np.interp(s, chord, pts[:, 0])
        y = np.interp(s, chord, pts[:, 1])
        seg_yaw = np.unwrap(np.arctan2(np.diff(pts[:, 1]), np.diff(pts[:, 0])))
        idx = np.clip(np.searchsorted(chord, s, side="right") - 1, 0, len(seg_yaw) - 1)
        return cls(s, x, y, seg_yaw[idx], np.zeros(n))

    @classmethod
    def filleted(cls, points_xy: FloatArray, max_radius_m: float = 60.0, ds_m: float = 0.5
                 ) -> tuple[ReferencePath, FloatArray]:
        """A tangent-continuous path along a polyline whose corners are rounded by circular
        arcs: at each interior point the arc has radius ``max_radius_m`` unless its tangent
        length would exceed half of an adjacent segment, then the largest radius that fits.

        Unlike an interpolating spline this never overshoots between sparse waypoints (RNDF
        lanes mix 40 m straights with 5 m corners). Returns the path and the station of the
        projection of every input point (monotone).
        """
        pts = np.asarray(points_xy, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise PathError("points must be a finite N x 2 array")
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6
        owner = np.cumsum(keep) - 1
        q = pts[keep]
        if len(q) < 2:
            raise PathError("a path needs at least two distinct points")
        seg = np.diff(q, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        unit = seg / seg_len[:, None]
        out = [q[0]]
        for i in range(1, len(q) - 1):
            d_in, d_out = unit[i - 1], unit[i]
            cross = d_in[0] * d_out[1] - d_in[1] * d_out[0]
            theta = math.atan2(cross, float(d_in @ d_out))
            if abs(theta) < 1e-4:
                out.append(q[i])
                continue
            tan_half = math.tan(abs(theta) / 2.0)
            tangent = min(max_radius_m * tan_half, 0.5 * seg_len[i - 1], 0.5 * seg_len[i])
            radius = tangent / tan_half
            a = q[i] - tangent * d_in
            sgn = 1.0 if theta > 0 else -1.0
            centre = a + radius * sgn * np.array([-d_in[1], d_in[0]])
            a0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
            n = max(int(abs(theta) * radius / ds_m), 2)
            ang = a0 + sgn * np.linspace(0.0, abs(theta), n + 1)
            out.extend(centre + radius * np.column_stack([np.cos(ang), np.sin(ang)]))
        out.append(q[-1])
        # densify the straight pieces so the interpolating spline has nothing to bulge into
        dense = [out[0]]
        for a, b in zip(out[:-1], out[1:], strict=True):
            n = int(math.hypot(b[0] - a[0], b[1] - a[1]) / ds_m)
            if n > 1:
                dense.extend(np.linspace(a, b, n + 1)[1:-1])
            dense.append(b)
        path = cls.through(np.array(dense), ds_m=ds_m)[0]
        knots = np.empty(len(q))
        hint = 0.0
        for k, (x, y) in enumerate(q):
            hint = max(path.project(float(x), float(y), hint_s_m=hint, window_m=
                                    float(seg_len[k - 1]) + 5.0 if k else 5.0).s_m, hint)
            knots[k] = hint
        knots[-1] = path.length_m
        return path, knots[owner]

    def concat(self, other: ReferencePath) -> ReferencePath:
        """This path followed by ``other`` (its first sample dropped if it repeats our last)."""
        gap = math.hypot(other.x_m[0] - self.x_m[-1], other.y_m[0] - self.y_m[-1])
        start = 1 if gap < 1e-6 else 0
        s_other = other.s_m[start:] - other.s_m[0] + self.s_m[-1] + (gap if start == 0 else 0.0)
        yaw_other = other.yaw_rad[start:]
        # keep yaw continuous (unwrapped) across the joint
        k = round((self.yaw_rad[-1] - yaw_other[0]) / (2 * math.pi)) if len(yaw_other) else 0
        return ReferencePath(
            np.concatenate([self.s_m, s_other]),
            np.concatenate([self.x_m, other.x_m[start:]]),
            np.concatenate([self.y_m, other.y_m[start:]]),
            np.concatenate([self.yaw_rad, yaw_other + 2 * math.pi * k]),
            np.concatenate([self.kappa_1pm, other.kappa_1pm[start:]]),
        )

    def slice(self, s0_m: float, s1_m: float) -> ReferencePath:
        """The part between stations s0 and s1 (s0 < s1), re-based to start at s = 0; the end
        points are interpolated exactly."""
        s0 = float(np.clip(s0_m, 0.0, self.s_m[-1]))
        s1 = float(np.clip(s1_m, 0.0, self.s_m[-1]))
        if s1 - s0 < 1e-6:
            raise PathError(f"empty slice [{s0_m}, {s1_m}] of a {self.length_m:.2f} m path")
        inner = (self.s_m > s0 + 1e-6) & (self.s_m < s1 - 1e-6)
        ss = np.concatenate([[s0], self.s_m[inner], [s1]])
        return ReferencePath(
            ss - s0,
            np.interp(ss, self.s_m, self.x_m),
            np.interp(ss, self.s_m, self.y_m),
            np.interp(ss, self.s_m, self.yaw_rad),
            np.interp(ss, self.s_m, self.kappa_1pm),
        )

    def index_at(self, s_m: float) -> int:
        return min(max(int(np.searchsorted(self.s_m, s_m)), 0), len(self.s_m) - 1)

    def sample(self, s_m: float) -> tuple[float, float, float, float]:
        """(x, y, yaw, kappa) at station ``s_m`` (clamped to the path), linear interpolation."""
        # scalar min/max: np.clip on a scalar costs more than the rest of the call
        s = min(max(float(s_m), 0.0), float(self.s_m[-1]))
        i = min(max(int(np.searchsorted(self.s_m, s)) - 1, 0), len(self.s_m) - 2)
        s0, s1 = self.s_m[i], self.s_m[i + 1]
        w = 0.0 if s1 <= s0 else (s - s0) / (s1 - s0)

        def lerp(a: FloatArray) -> float:
            return float(a[i] + w * (a[i + 1] - a[i]))

        return lerp(self.x_m), lerp(self.y_m), lerp(self.yaw_rad), lerp(self.kappa_1pm)

    def project(self, x_m: float, y_m: float, hint_s_m: float | None = None,
                window_m: float = 30.0) -> Projection:
        """Nearest point of the path to (x, y); searched within ``window_m`` of the hint."""
        if hint_s_m is None:
            lo, hi = 0, len(self.s_m) - 1
        else:
            lo = max(self.index_at(hint_s_m - window_m) - 1, 0)
            hi = min(self.index_at(hint_s_m + window_m) + 1, len(self.s_m) - 1)
        if hi <= lo:
            lo, hi = max(hi - 1, 0), max(hi, 1)
        ax, ay = self.x_m[lo:hi], self.y_m[lo:hi]
        bx, by = self.x_m[lo + 1:hi + 1], self.y_m[lo + 1:hi + 1]
        dx, dy = bx - ax, by - ay
        seg2 = np.maximum(dx * dx + dy * dy, 1e-18)
        t = np.clip(((x_m - ax) * dx + (y_m - ay) * dy) / seg2, 0.0, 1.0)
        px, py = ax + t * dx, ay + t * dy
        d2 = (x_m - px) ** 2 + (y_m - py) ** 2
        j = int(np.argmin(d2))
        i = lo + j
        s = float(self.s_m[i] + t[j] * (self.s_m[i + 1] - self.s_m[i]))
        yaw = float(self.yaw_rad[i] + t[j] * (self.yaw_rad[i + 1] - self.yaw_rad[i]))
        cross = dx[j] * (y_m - ay[j]) - dy[j] * (x_m - ax[j])
        lateral = math.copysign(math.sqrt(float(d2[j])), cross) if d2[j] > 0 else 0.0
        return Projection(s_m=s, lateral_m=lateral, heading_error_rad=yaw, index=i)


def hermite_turn(p0: tuple[float, float], yaw0_rad: float, p1: tuple[float, float],
                 yaw1_rad: float, n: int = 24, tangent_scale: float = 0.9) -> FloatArray:
    """Points of a cubic Hermite curve from p0 heading yaw0 to p1 heading yaw1 (N x 2).

    Used for turns through intersections (exit waypoint to entry waypoint). The tangent
    length is ``tangent_scale`` times the chord, which for a right-angle turn gives a curve
    close to a circular arc (a scale of about 0.55 * pi/2 * sqrt(2) ~ 1.1 is the arc's; a
    little less keeps the peak curvature away from the ends).
    """
    chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
    m = tangent_scale * chord
    t0 = np.array([math.cos(yaw0_rad), math.sin(yaw0_rad)]) * m
    t1 = np.array([math.cos(yaw1_rad), math.sin(yaw1_rad)]) * m
    u = np.linspace(0.0, 1.0, n)[:, None]
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    return h00 * np.asarray(p0) + h10 * t0 + h01 * np.asarray(p1) + h11 * t1


def smoothstep5(u: FloatArray) -> FloatArray:
    """Quintic smoothstep on [0, 1]: zero first and second derivatives at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


def fillet(p0: tuple[float, float], h0: float, p1: tuple[float, float], h1: float,
           r_min_m: float) -> tuple[float, float, float] | None:
    """The corner fillet of a turn: two straight lines (through p0 heading h0, through p1
    heading h1) joined by a circular arc of radius >= ``r_min_m``.

    Returns (retract_m, extend_m, radius_m): how far before p0 the arc must start (0 if it
    starts at or after p0), how far after p1 it ends (0 if at or before), and its radius (the
    largest that needs no retraction or extension, but at least ``r_min_m``). None when the
    lines do not make a corner (nearly straight, a reversal, or a corner behind p0 / past p1).
    """
    dh = wrap_angle_rad(h1 - h0)
    if abs(dh) < math.radians(15.0) or abs(dh) > math.radians(165.0):
        return None
    d0 = np.array([math.cos(h0), math.sin(h0)])
    d1 = np.array([math.cos(h1), math.sin(h1)])
    a = np.column_stack([d0, -d1])
    if abs(np.linalg.det(a)) < 1e-9:
        return None
    t, u = np.linalg.solve(a, np.array(p1) - np.array(p0))
    if t < -2.0 * r_min_m or u > 2.0 * r_min_m:
        return None
    tan_half = math.tan(abs(dh) / 2.0)
    natural = min(t, -u) / tan_half if t > 0 and u < 0 else 0.0
    radius = max(natural, r_min_m)
    tangent = radius * tan_half
    return max(0.0, tangent - t), max(0.0, u + tangent), radius


def max_curvature(pts: FloatArray) -> float:
    """Largest discrete curvature (turning angle per mean step) of a polyline [1/m]."""
    d = np.diff(pts, axis=0)
    step = np.hypot(d[:, 0], d[:, 1])
    ang = np.abs(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))
    mean = 0.5 * (step[1:] + step[:-1])
    return float(np.max(ang / np.maximum(mean, 1e-9))) if len(ang) else 0.0
