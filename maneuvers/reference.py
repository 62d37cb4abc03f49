"""Reference centreline: a cubic spline through waypoints, with heading and curvature."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely


def _spline_second_derivs(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives at the knots of the cubic spline through (t, y) with parabolic
    run-out ends (m_0 = m_1, m_{n-1} = m_{n-2}): unlike natural ends, which force zero
    curvature at the first and last waypoint, a constant-curvature lane stays constant."""
    n = t.size
    h = np.diff(t)
    a = np.zeros((n, n))
    rhs = np.zeros(n)
    a[0, 0] = a[-1, -1] = 1.0
    a[0, 1] = a[-1, -2] = -1.0
    for i in range(1, n - 1):
        a[i, i - 1] = h[i - 1]
        a[i, i] = 2.0 * (h[i - 1] + h[i])
        a[i, i + 1] = h[i]
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    return np.linalg.solve(a, rhs)


def _spline_eval(t: np.ndarray, y: np.ndarray, m: np.ndarray, tq: np.ndarray):
    """Value, first and second derivative of the cubic spline at ``tq``."""
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    h = t[i + 1] - t[i]
    a = (t[i + 1] - tq) / h
    b = (tq - t[i]) / h
    val = a * y[i] + b * y[i + 1] + ((a**3 - a) * m[i] + (b**3 - b) * m[i + 1]) * h**2 / 6.0
    d1 = (y[i + 1] - y[i]) / h + (-(3 * a**2 - 1) * m[i] + (3 * b**2 - 1) * m[i + 1]) * h / 6.0
    d2 = a * m[i] + b * m[i + 1]
    return val, d1, d2


@dataclass(frozen=True, eq=False)
class ReferencePath:
    """A densely resampled centreline with arc length, heading and curvature.

    s_m: arc length of each sample from the first waypoint [m] (strictly increasing).
    x_m, y_m: sample positions [m].
    yaw_rad: tangent heading [rad] (unwrapped).
    kappa_1pm: signed curvature [1/m] (positive turning left).
    """

    s_m: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    kappa_1pm: np.ndarray

    @staticmethod
    def from_waypoints(waypoints: np.ndarray, spacing_m: float = 0.5) -> ReferencePath:
        """Cubic spline (parabolic run-out ends) through an (n, 2) array of waypoints [m], chord-parametrised.

        Consecutive duplicate waypoints are dropped; two waypoints give a straight line.
        Raises ValueError on fewer than two distinct or non-finite waypoints.
        """
        pts = np.asarray(waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"waypoints must be an (n, 2) array, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
            raise ValueError(f"waypoint {bad} is not finite: {pts[bad].tolist()}")
        if spacing_m <= 0:
            raise ValueError(f"spacing_m must be > 0, got {spacing_m}")
        keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9])
        pts = pts[keep]
        if pts.shape[0] < 2:
            raise ValueError("waypoints need at least two distinct points")
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        n_out = max(2, int(np.ceil(chord[-1] / spacing_m)) + 1)
        tq = np.linspace(0.0, chord[-1], n_out)
        if pts.shape[0] == 2:
            x = np.interp(tq, chord, pts[:, 0])
            y = np.interp(tq, chord, pts[:, 1])
            d = pts[1] - pts[0]
            yaw = np.full(n_out, np.arctan2(d[1], d[0]))
            kappa = np.zeros(n_out)
            s = tq.copy()
        else:
            mx = _spline_second_derivs(chord, pts[:, 0])
            my = _spline_second_derivs(chord, pts[:, 1])
            x, dx, ddx = _spline_eval(chord, pts[:, 0], mx, tq)
            y, dy, ddy = _spline_eval(chord, pts[:, 1], my, tq)
            speed = np.hypot(dx, dy)
            yaw = np.unwrap(np.arctan2(dy, dx))
            kappa = (dx * ddy - dy * ddx) / np.maximum(speed, 1e-9) ** 3
            # arc length by the trapezoid rule on |dp/dt|
            s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(tq))])
        return ReferencePath(s, x, y, yaw, kappa)

    @staticmethod
    def straight(length_m: float, spacing_m: float = 0.5) -> ReferencePath:
        """A straight reference along +x from the origin."""
        return ReferencePath.from_waypoints(np.array([[0.0, 0.0], [length_m, 0.0]]), spacing_m)

    @property
    def length_m(self) -> float:
        """Total arc length [m]."""
        return float(self.s_m[-1])

    def curvature(self, s_m: np.ndarray | float) -> np.ndarray:
        """Curvature at arc length(s) ``s_m`` [1/m] (held constant beyond the ends)."""
        return np.interp(s_m, self.s_m, self.kappa_1pm)

    def pose(self, s_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position and tangent heading at ``s_m``; extrapolated straight beyond the ends."""
        s = np.asarray(s_m, dtype=float)
        x = np.interp(s, self.s_m, self.x_m)
        y = np.interp(s, self.s_m, self.y_m)
        yaw = np.interp(s, self.s_m, self.yaw_rad)
        lo = s < self.s_m[0]
        hi = s > self.s_m[-1]
        x = np.where(lo, self.x_m[0] + (s - self.s_m[0]) * np.cos(self.yaw_rad[0]), x)
        y = np.where(lo, self.y_m[0] + (s - self.s_m[0]) * np.sin(self.yaw_rad[0]), y)
        x = np.where(hi, self.x_m[-1] + (s - self.s_m[-1]) * np.cos(self.yaw_rad[-1]), x)
        y = np.where(hi, self.y_m[-1] + (s - self.s_m[-1]) * np.sin(self.yaw_rad[-1]), y)
        return x, y, yaw

    def to_cartesian(
        self, s_m: np.ndarray, d_m: np.ndarray, mu_rad: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (x, y, yaw) of Frenet points (s, d, heading error mu); d > 0 is left."""
        x, y, yaw = self.pose(s_m)
        d = np.asarray(d_m, dtype=float)
        return x - d * np.sin(yaw), y + d * np.cos(yaw), yaw + np.asarray(mu_rad, dtype=float)

    def project(self, x_m: float, y_m: float) -> tuple[float, float]:
        """Frenet (s, d) of a world point: the nearest point of the sampled polyline."""
        px, py = self.x_m, self.y_m
        ax, ay = px[:-1], py[:-1]
        bx, by = px[1:] - ax, py[1:] - ay
        seg2 = np.maximum(bx**2 + by**2, 1e-12)
        u = np.clip(((x_m - ax) * bx + (y_m - ay) * by) / seg2, 0.0, 1.0)
        cx, cy = ax + u * bx, ay + u * by
        dist2 = (x_m - cx) ** 2 + (y_m - cy) ** 2
        i = int(np.argmin(dist2))
        s = self.s_m[i] + u[i] * (self.s_m[i + 1] - self.s_m[i])
        cross = bx[i] * (y_m - ay[i]) - by[i] * (x_m - ax[i])
        d = float(np.sign(cross) * np.sqrt(dist2[i]))
        return float(s), d

    def offset_polyline(self, d_m: float, s_from_m: float, s_to_m: float,
                        spacing_m: float = 0.5) -> np.ndarray:
        """Points of the curve at constant lateral offset ``d_m`` between two arc lengths."""
        n = max(2, int(np.ceil((s_to_m - s_from_m) / spacing_m)) + 1)
        s = np.linspace(s_from_m, s_to_m, n)
        x, y, _ = self.to_cartesian(s, np.full(n, d_m))
        return np.column_stack([x, y])

    def corridor_polygon(self, d_min_m: float, d_max_m: float, s_from_m: float,
                         s_to_m: float) -> shapely.Polygon:
        """The drivable band d_min <= d <= d_max between two arc lengths (shapely)."""
        right = self.offset_polyline(d_min_m, s_from_m, s_to_m)
        left = self.offset_polyline(d_max_m, s_from_m, s_to_m)
        return shapely.Polygon(np.vstack([right, left[::-1]]))
