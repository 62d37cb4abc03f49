"""Lengths of feasible paths at a minimum turn radius: Dubins turns and two-arc lane changes.

These give the lane graph's exit and lane-change edges a length a car can actually drive.
Headings are radians counter-clockwise from +x; radii and lengths metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TWO_PI = 2.0 * math.pi
_EPS = 1e-9  # tolerance on the words' feasibility tests (tangent cases round to -1e-16)


def _mod2pi(a: float) -> float:
    r = a - TWO_PI * math.floor(a / TWO_PI)
    return 0.0 if r > TWO_PI - _EPS else r  # -1e-17 is no full turn


def wrap_angle(a_rad: float) -> float:
    """``a`` wrapped to [-pi, pi) [rad]."""
    return (a_rad + math.pi) % TWO_PI - math.pi


def dubins_length(
    x0_m: float, y0_m: float, h0_rad: float, x1_m: float, y1_m: float, h1_rad: float,
    radius_m: float,
) -> float:
    """Length [m] of the shortest forward path from pose 0 to pose 1 with curvature at most
    ``1 / radius_m`` (the Dubins path: the best of the six words LSL, RSR, LSR, RSL, RLR, LRL).

    Written from the classical geometry (Dubins 1957; Shkel & Lumelsky 2001's normalised
    formulation with ``d = D / R`` and the start/end angles measured from the chord).
    """
    if radius_m <= 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    dx = x1_m - x0_m
    dy = y1_m - y0_m
    d = math.hypot(dx, dy) / radius_m
    th = math.atan2(dy, dx) if d > 0.0 else 0.0
    a = _mod2pi(h0_rad - th)
    b = _mod2pi(h1_rad - th)
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    cab = math.cos(a - b)
    best = math.inf

    # LSL
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= -_EPS:
        tmp = math.atan2(cb - ca, d + sa - sb)
        best = min(best, _mod2pi(tmp - a) + math.sqrt(max(p2, 0.0)) + _mod2pi(b - tmp))
    # RSR
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= -_EPS:
        tmp = math.atan2(ca - cb, d - sa + sb)
        best = min(best, _mod2pi(a - tmp) + math.sqrt(max(p2, 0.0)) + _mod2pi(tmp - b))
    # LSR
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= -_EPS:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        best = min(best, _mod2pi(tmp - a) + p + _mod2pi(tmp - b))
    # RSL
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= -_EPS:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        best = min(best, _mod2pi(a - tmp) + p + _mod2pi(b - tmp))
    # RLR
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(c) <= 1.0 + _EPS:
        p = _mod2pi(TWO_PI - math.acos(max(-1.0, min(1.0, c))))
        t = _mod2pi(a - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        best = min(best, t + p + _mod2pi(a - b - t + p))
    # LRL
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) <= 1.0 + _EPS:
        p = _mod2pi(TWO_PI - math.acos(max(-1.0, min(1.0, c))))
        t = _mod2pi(-a - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        best = min(best, t + p + _mod2pi(b - a - t + p))
    # never below the straight line (it is a lower bound; the words' cancellation
    # 2 + d^2 - 2 loses sub-micrometre distances)
    return max(best * radius_m, math.hypot(dx, dy))


@dataclass(frozen=True, slots=True)
class LaneChangeGeometry:
    """The minimal lane change: two opposite arcs at the minimum radius.

    lateral_m: the lateral offset covered; radius_m: the arc radius; angle_rad: the heading
    change of each arc; longitudinal_m: the distance along the road the two arcs take (the
    paper's "minimal lane change distance"); arc_length_m: the length driven on the arcs.
    """

    lateral_m: float
    radius_m: float
    angle_rad: float
    longitudinal_m: float
    arc_length_m: float

    def path_length_m(self, along_m: float) -> float:
        """Length [m] of a lane change spread over ``along_m`` >= ``longitudinal_m`` of road:
        straight driving for the surplus plus the two arcs."""
        return max(along_m - self.longitudinal_m, 0.0) + self.arc_length_m


def lane_change_geometry(lateral_m: float, radius_m: float) -> LaneChangeGeometry:
    """The two-arc lane change over ``|lateral_m|`` at ``radius_m``.

    Each arc turns by ``theta`` with ``2 R (1 - cos theta) = w``; the longitudinal extent is
    ``2 R sin theta`` and the arcs' length ``2 R theta``. An offset beyond ``2 R`` needs a
    straight piece at 90 degrees between the arcs.
    """
    if radius_m <= 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    w = abs(lateral_m)
    if w >= 2.0 * radius_m:
        return LaneChangeGeometry(w, radius_m, math.pi / 2.0, 2.0 * radius_m,
                                  math.pi * radius_m + (w - 2.0 * radius_m))
    theta = math.acos(1.0 - w / (2.0 * radius_m))
    return LaneChangeGeometry(w, radius_m, theta, 2.0 * radius_m * math.sin(theta),
                              2.0 * radius_m * theta)
