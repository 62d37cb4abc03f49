"""Lengths of feasible paths at a minimum turn radius: Dubins turns and lane changes (the one
lane-change model of :mod:`maneuvers.lane_change_length`: the quintic, shortest where its peak
curvature is 1 / R_min).

These give the lane graph's exit and lane-change edges a length a car can actually drive.
Headings are radians counter-clockwise from +x; radii and lengths metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from maneuvers import quintic_path_length_m, shortest_lane_change_m
from ssti_plan.dubins import dubins_length as _dubins_length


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
    """The shortest lane change a car can drive: the quintic (minimum-jerk) lateral offset
    whose peak path curvature is 1 / R_min -- the same model the drive plan drives and the
    CIM and the NMPC plan with (:func:`maneuvers.lane_change_length`; its minimal length at
    any speed is at least this, so a route's lane change can always be driven by slowing
    down).

    lateral_m: the lateral offset covered; radius_m: R_min; angle_rad: the largest heading
    change along it; longitudinal_m: the distance along the road it takes (the paper's
    "minimal lane change distance", ``sqrt(5.774 h R_min)``); arc_length_m: the length driven.
    """

    lateral_m: float
    radius_m: float
    angle_rad: float
    longitudinal_m: float
    arc_length_m: float

    def path_length_m(self, along_m: float) -> float:
        """Length [m] of the lane change spread over ``along_m`` (>= ``longitudinal_m``) of
        road, as the drive plan blends the lanes."""
        return quintic_path_length_m(self.lateral_m, max(along_m, self.longitudinal_m))


def lane_change_geometry(lateral_m: float, radius_m: float) -> LaneChangeGeometry:
    """The shortest lane change over ``|lateral_m|`` at ``radius_m`` (see
    :class:`LaneChangeGeometry`): peak heading ``atan(1.875 h / L)``."""
    if radius_m <= 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    w = abs(lateral_m)
    L = shortest_lane_change_m(w, radius_m)
    return LaneChangeGeometry(w, radius_m, math.atan(1.875 * w / L) if L > 0 else 0.0, L,
                              quintic_path_length_m(w, L))
