"""Path-tracking steering for forward and reverse driving (LQR on lateral and heading error).

Model (rear-axle kinematic bicycle, travelled distance sigma, gear d = +-1): with lateral error
``e`` (left of the path positive), heading error ``th = yaw - yaw_path`` and steering curvature
``u = tan(steer) / L``, linearised about the path:

    de/dsigma = d * th,       dth/dsigma = d * (u - kappa_path)

so ``e'' = w`` with ``w = u - kappa_path``: a double integrator in arc length, the same in both
gears once the heading error is mapped through ``e' = d * th``. The LQR for
``int (q_e e^2 + q_h e'^2 + w^2) dsigma`` has the closed-form gain

    k_e = sqrt(q_e),   k_h = sqrt(q_h + 2 sqrt(q_e))

and the command is ``u = kappa_path - k_e e - d k_h th`` (curvature feed-forward plus state
feedback), then converted to a steering angle and limited in angle and rate. ``q_e`` is
scheduled with speed so that the closed loop has the characteristic length
``max(min_length_m, preview_time_s * |v|)``: fast enough at parking speeds, gentle in time at
road speeds (where the steer-rate limit would otherwise make it oscillate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.path import TrackPath, wrap_angle_rad

__all__ = ["SteeringCommand", "SteeringController", "SteeringParams", "lqr_gains"]


@dataclass(frozen=True)
class SteeringParams:
    """Vehicle geometry, actuator limits and gains.

    wheelbase_m [m]; max_steer_rad: front-wheel angle limit [rad] (default: R_min = 6 m);
    max_steer_rate_radps [rad/s]; min_length_m: closed-loop characteristic length at low
    speed [m]; preview_time_s: at speed the length is ``preview_time_s * |v|`` [s];
    heading_weight: extra heading-error weight q_h (0 = Butterworth damping);
    search_window_m: how far around the last reference point the projection searches [m];
    cusp_switch_speed_mps / cusp_switch_distance_m: a move counts as finished (switch to the
    next one) when the car is within this distance of its cusp and slower than this speed.
    steer_settle_tol_rad: the command counts as settled within this angle of its goal [rad].
    """

    wheelbase_m: float = 2.8
    max_steer_rad: float = math.atan(2.8 / 6.0)
    max_steer_rate_radps: float = 0.7
    min_length_m: float = 3.0
    preview_time_s: float = 0.8
    heading_weight: float = 0.0
    search_window_m: float = 10.0
    cusp_switch_speed_mps: float = 0.3
    cusp_switch_distance_m: float = 0.5
    steer_settle_tol_rad: float = 0.05

    def __post_init__(self) -> None:
        for name in (
            "wheelbase_m",
            "max_steer_rad",
            "max_steer_rate_radps",
            "min_length_m",
            "preview_time_s",
            "search_window_m",
            "cusp_switch_speed_mps",
            "cusp_switch_distance_m",
            "steer_settle_tol_rad",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SteeringParams.{name} = {value} must be finite and > 0")
        if self.max_steer_rad >= math.pi / 2:
            raise ValueError(f"SteeringParams.max_steer_rad = {self.max_steer_rad} must be < pi/2")
        if self.heading_weight < 0.0:
            raise ValueError(f"SteeringParams.heading_weight = {self.heading_weight} must be >= 0")

    @property
    def min_turn_radius_m(self) -> float:
        """Smallest rear-axle turning radius [m]."""
        return self.wheelbase_m / math.tan(self.max_steer_rad)


def lqr_gains(characteristic_length_m: float, heading_weight: float = 0.0) -> tuple[float, float]:
    """Closed-form LQR gains (k_e [1/m^2], k_h [1/m]) of the arc-length double integrator with
    ``q_e = 1 / length^4`` and ``q_h = heading_weight / length^2`` (control weight 1)."""
    length = characteristic_length_m
    k_e = 1.0 / (length * length)
    k_h = math.sqrt(heading_weight / (length * length) + 2.0 * k_e)
    return k_e, k_h


@dataclass(frozen=True)
class SteeringCommand:
    """One steering tick.

    steer_rad: commanded front-wheel angle [rad] (after angle and rate limits);
    steer_unlimited_rad: before the limits [rad]; saturated: a limit was active;
    lateral_error_m [m] (left of the path positive), heading_error_rad [rad];
    index: path sample at or before the reference point; s_m: its arc length [m];
    segment: current move; direction: its gear (+1/-1);
    at_segment_end: the car is at the move's end (cusp or path end).
    steer_settled: the rate limit no longer holds the wheels back from the wanted angle (at a
        cusp, hold the car until this is true: turning the wheels at standstill keeps the
        next move from starting with the wrong lock).
    """

    steer_rad: float
    steer_unlimited_rad: float
    saturated: bool
    lateral_error_m: float
    heading_error_rad: float
    index: int
    s_m: float
    segment: int
    direction: int
    at_segment_end: bool
    steer_settled: bool = True


class SteeringController:
    """Tracks a :class:`TrackPath` move by move (cusp to cusp), forward and in reverse."""

    def __init__(self, path: TrackPath, params: SteeringParams | None = None) -> None:
        self.params = params if params is not None else SteeringParams()
        self.path = path
        self._segment = 0
        self._index = path.segments[0][0]
        self._steer = 0.0
        # per-sample segment tangents for the projection
        self._dx = np.diff(path.x_m)
        self._dy = np.diff(path.y_m)
        self._len2 = np.maximum(self._dx**2 + self._dy**2, 1e-18)

    @property
    def segment(self) -> int:
        return self._segment

    def reset(self, steer_rad: float = 0.0, segment: int = 0,
              s_hint_m: float | None = None) -> None:
        """Start over at move ``segment`` with the wheels at ``steer_rad``; the projection
        searches around station ``s_hint_m`` (default: the move's start). A path replaced
        under a car that is already part-way along it needs the hint: the search window
        (``search_window_m``) around the start held the reference point 4 m behind a car 14 m
        along, and the car under-steered a bend by 0.5 m."""
        self._segment = segment
        first, last = self.path.segments[segment]
        self._index = first
        if s_hint_m is not None:
            i = int(np.searchsorted(self.path.s_m, s_hint_m)) - 1
            self._index = min(max(i, first), last - 1)
        self._steer = steer_rad

    def _project(self, x: float, y: float) -> tuple[int, float]:
        """Nearest point on the current move near the last one: (segment index i, fraction)."""
        path = self.path
        first, last = path.segments[self._segment]
        s = path.s_m
        lo = int(np.searchsorted(s, s[self._index] - self.params.search_window_m))
        hi = int(np.searchsorted(s, s[self._index] + self.params.search_window_m))
        lo = min(max(lo, first), last - 1)
        hi = min(max(hi, lo + 1), last)
        i = np.arange(lo, hi)
        px = x - path.x_m[i]
        py = y - path.y_m[i]
        f = (px * self._dx[i] + py * self._dy[i]) / self._len2[i]
        f_in = np.clip(f, 0.0, 1.0)
        d2 = (px - f_in * self._dx[i]) ** 2 + (py - f_in * self._dy[i]) ** 2
        k = int(np.argmin(d2))
        fk = float(f[k])
        # inside the move the point is on the polyline; before its start or past its end the
        # end tangent is extended (the car may run past a cusp)
        if not ((i[k] == first and fk < 0.0) or (i[k] == last - 1 and fk > 1.0)):
            fk = float(f_in[k])
        return int(i[k]), fk

    def step(
        self,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        speed_mps: float,
        dt_s: float,
        gear: int | None = None,
    ) -> SteeringCommand:
        """Steering command for the rear-axle pose (x [m], y [m], yaw [rad]) at ``speed_mps``
        [m/s] (its sign is ignored: the gear comes from the path) over the next ``dt_s`` [s].

        The controller moves on to the next move (past a cusp) when the car is slow and, if
        ``gear`` (the gear the speed profile drives now, +1/-1) is given, that gear is the next
        move's and not the current one's; without ``gear``, when the car is within
        ``cusp_switch_distance_m`` of the cusp.
        """
        p = self.params
        path = self.path
        if not all(math.isfinite(v) for v in (x_m, y_m, yaw_rad, speed_mps, dt_s)) or dt_s <= 0:
            raise ValueError(
                f"SteeringController.step: non-finite input or dt_s <= 0 "
                f"(x={x_m}, y={y_m}, yaw={yaw_rad}, v={speed_mps}, dt={dt_s})"
            )
        if gear is not None and gear not in (1, -1):
            raise ValueError(f"SteeringController.step: gear = {gear} must be +1, -1 or None")
        i, f = self._project(x_m, y_m)
        first, last = path.segments[self._segment]
        s_ref = path.s_m[i] + f * (path.s_m[i + 1] - path.s_m[i])
        at_end = path.s_m[last] - s_ref <= p.cusp_switch_distance_m
        slow = abs(speed_mps) <= p.cusp_switch_speed_mps
        has_next = self._segment + 1 < len(path.segments)
        if gear is None:
            switch = slow and at_end and has_next
        else:
            # the speed profile knows when the next move starts: follow its gear
            switch = (
                slow
                and has_next
                and gear != path.segment_direction(self._segment)
                and gear == path.segment_direction(self._segment + 1)
            )
        if switch:
            self._segment += 1
            self._index = path.segments[self._segment][0]
            i, f = self._project(x_m, y_m)
            first, last = path.segments[self._segment]
            s_ref = path.s_m[i] + f * (path.s_m[i + 1] - path.s_m[i])
            at_end = path.s_m[last] - s_ref <= p.cusp_switch_distance_m
        self._index = i
        d = path.segment_direction(self._segment)
        fc = min(max(f, 0.0), 1.0)
        xr = path.x_m[i] + f * self._dx[i]
        yr = path.y_m[i] + f * self._dy[i]
        yaw_r = path.yaw_rad[i] + fc * wrap_angle_rad(path.yaw_rad[i + 1] - path.yaw_rad[i])
        k_here = path.curvature_1pm[i]
        if i == first and self._segment > 0:
            # the cusp sample carries the curvature of the move that ends there
            k_here = path.curvature_1pm[i + 1]
        kappa = k_here + fc * (path.curvature_1pm[i + 1] - k_here)
        e = -(x_m - xr) * math.sin(yaw_r) + (y_m - yr) * math.cos(yaw_r)
        th = wrap_angle_rad(yaw_rad - yaw_r)
        length = max(p.min_length_m, p.preview_time_s * abs(speed_mps))
        k_e, k_h = lqr_gains(length, p.heading_weight)
        # sin(th) keeps the heading term bounded for large errors (exact for the kinematics)
        u = kappa - k_e * e - d * k_h * math.sin(th)
        steer_raw = math.atan(p.wheelbase_m * u)
        steer_goal = min(max(steer_raw, -p.max_steer_rad), p.max_steer_rad)
        max_delta = p.max_steer_rate_radps * dt_s
        steer = min(max(steer_goal, self._steer - max_delta), self._steer + max_delta)
        self._steer = steer
        return SteeringCommand(
            steer_rad=steer,
            steer_unlimited_rad=steer_raw,
            saturated=abs(steer - steer_raw) > 1e-12,
            lateral_error_m=e,
            heading_error_rad=th,
            index=i,
            s_m=float(s_ref),
            segment=self._segment,
            direction=d,
            at_segment_end=bool(at_end),
            steer_settled=abs(steer - steer_goal) <= p.steer_settle_tol_rad,
        )
