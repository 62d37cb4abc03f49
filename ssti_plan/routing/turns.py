"""Lengths of feasible paths at a minimum turn radius: Dubins turns and two-arc lane changes.

These give the lane graph's exit and lane-change edges a length a car can actually drive.
Headings are radians counter-clockwise from +x; radii and lengths metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ssti_plan.dubins import dubins_length as _dubins_length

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
    ``1 / radius_m`` (the Dubins path; one implementation for the whole system, in
    :mod:`ssti_plan.dubins`, which also samples the path)."""
    if radius_m <= 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    return _dubins_length(x0_m, y0_m, h0_rad, x1_m, y1_m, h1_rad, radius_m)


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
