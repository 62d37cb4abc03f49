"""The drive plan under construction (:mod:`ssti_plan.drive_plan`): its parameters, the points
of a run as they are laid down, each with the lane and station it lies on, and the marks
placed on them; and the error a route that cannot be made a path raises."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rndf import LaneId, WaypointId
from ssti_plan.messages import Gear

MPH_TO_MPS = 0.44704


@dataclass(frozen=True)
class DrivePlanParams:
    """How routes become paths.

    ds_m: path sample spacing [m]; default_speed_mps: where the MDF gives no limit [m/s];
    zone_speed_mps: cap inside zones [m/s]; spot_speed_mps: cap in and out of parking spots;
    reverse_arc_radius_factor: radius of the backward arc out of a spot / R_min;
    max_reverse_arc_rad: the most that arc turns; lat_accel_mps2: curve speed limit;
    max_lane_length_m / max_route_length_m: the longest lane and route a plan is built for
    (a plan holds a sample every ``ds_m``: beyond these a mistyped waypoint thousands of
    kilometres away would exhaust the memory); a longer one is a PlanError naming it;
    lead_in_max_m / lead_in_max_offset_m: a plan from the car's pose starts with the lane
    from the car to the route's first waypoint when the car stands on that lane at most this
    far behind it and this far beside it [m] (as far as RNDF waypoints lie apart on a
    straight road: the DARPA sample's 1.1.3 and 1.1.4 are 100 m apart, and a plan from a car
    between them had no lead-in, so its lane change had no room).
    """

    ds_m: float = 0.5
    default_speed_mps: float = 10.0 * MPH_TO_MPS
    zone_speed_mps: float = 4.0
    spot_speed_mps: float = 1.5
    reverse_arc_radius_factor: float = 1.4
    max_reverse_arc_rad: float = math.radians(150.0)
    lat_accel_mps2: float = 2.0
    turn_speed_mps: float = 6.0
    turn_radius_factor: float = 1.15
    smooth_sigma_m: float = 1.5
    zone_radius_factor: float = 1.3
    zone_edge_margin_m: float = 1.0
    max_lane_length_m: float = 100_000.0
    max_route_length_m: float = 300_000.0
    lead_in_max_m: float = 250.0
    lead_in_max_offset_m: float = 4.0


class PlanError(ValueError):
    """The route cannot be turned into a path (a map inconsistency); names the step."""


DEFAULT_DRIVE_PLAN_PARAMS = DrivePlanParams()


@dataclass
class _Point:
    x: float
    y: float
    lane: LaneId | None
    lane_s: float | None  # station on the lane's own centreline
    area: int
    cap: float


@dataclass
class _RunBuilder:
    gear: Gear
    pts: list[_Point] = field(default_factory=list)
    node_idx: list[tuple[WaypointId, int]] = field(default_factory=list)
    marks: list[tuple[int, str, str, int | None, str | None, float | None]] = field(
        default_factory=list)  # (point index, kind, label, end index, side, value)
    at: dict[int, tuple[float, float]] = field(default_factory=dict)  # mark -> map point

    def add(self, p: _Point) -> None:
        if self.pts and math.hypot(p.x - self.pts[-1].x, p.y - self.pts[-1].y) < 1e-6:
            return
        self.pts.append(p)

    @property
    def last(self) -> int:
        return len(self.pts) - 1
