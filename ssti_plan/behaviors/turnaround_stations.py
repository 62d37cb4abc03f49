"""Elsewhere along the lane (issue 15.2/15.3): when no turn fits where the car stands, the
places along the ego lane where one fits, best first (``turn_stations`` -> :class:`TurnStation`:
the rectangle aligned with the lane there, cut to the region and before the blockage, rated by
the geometric construction's moves and the drive there), and that drive along the lane
(``approach_path``, checked by ``_approach_blocked``: clear of the static obstacles, inside the
region).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely

from maneuvers import Road, TurnaroundConfig, VehicleParams, construct, footprint_corners
from ssti_plan.behaviors.turnaround_moves import road_for
from ssti_plan.behaviors.turnaround_options import (
    STATIC_MAX_SPEED_MPS,
    _clip,
    turn_area_boxes,
    usable_range,
)
from ssti_plan.behaviors.turnaround_region import (
    REGION_TOLERANCE_M2,
    grown_region,
    straight_part,
)
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.messages import EgoState
from ssti_plan.path import ReferencePath
from ssti_plan.perception.types import ObstacleBox

STATION_STEP_M = 1.0
"""The spacing of the places along the lane that ``turn_stations`` rates [m]."""
STATION_SPREAD_M = 3.0
"""Places closer together than this along the lane are not both tried [m]."""
MOVE_COST_S = 6.0
"""``turn_stations``' rating: the time one more move of the turn costs, against the drive
to the place at ``APPROACH_SPEED_MPS`` [s]."""
STATION_ROOM_M = 25.0
"""The longest space ahead of a place along the lane that ``turn_stations`` rates [m] (a
K-turn needs far less)."""
APPROACH_SPEED_MPS = 1.0
"""The average speed of the drive to a place along the lane [m/s] (the rating's)."""
APPROACH_BLEND_M = 8.0
"""The drive to a place along the lane leaves the car's own line for the lane's centreline
over at most this length [m]."""
APPROACH_MAX_CURVATURE_SHARE = 0.9
"""The drive to a place along the lane curves at most this share of 1 / R_min."""
APPROACH_CLEAR_M = 0.3
"""The drive to a place along the lane keeps this far from static obstacles [m]."""


@dataclass(frozen=True)
class TurnStation:
    """A place along the lane to turn at: the car drives ``distance_m`` back along the lane
    (negative: ahead) on ``path`` (in the direction of travel) and turns from the pose
    (``x_m``, ``y_m``, ``yaw_rad``: the lane's centre and heading there) with ``request``'s
    rectangle; the geometric construction needs ``moves`` there."""

    distance_m: float
    x_m: float
    y_m: float
    yaw_rad: float
    path: ReferencePath
    request: TurnaroundRequest
    moves: int

    @property
    def name(self) -> str:
        how = "backing up" if self.distance_m > 0 else "driving ahead"
        return f"{abs(self.distance_m):.0f} m {how} along the lane first"


def approach_path(lane: ReferencePath, ego: EgoState, distance_m: float
                  ) -> ReferencePath | None:
    """The drive from the car's pose ``distance_m`` [m] back along ``lane`` (negative: ahead)
    in the direction of travel: it leaves the car's own line (its heading, straight back or
    ahead) for the lane's centreline with a smoothstep blend over at most
    ``APPROACH_BLEND_M`` and ends on the centreline. None when that place is off the lane's
    ends."""
    s0 = lane.project(ego.x_m, ego.y_m).s_m
    sign = 1.0 if distance_m > 0 else -1.0
    length = abs(distance_m)
    s1 = s0 - sign * length
    if length < 0.5 or s1 < 0.0 or s1 > lane.length_m:
        return None
    u = np.linspace(0.0, length, max(int(math.ceil(length / 0.25)), 2) + 1)
    s = s0 - sign * u
    lx, ly = np.interp(s, lane.s_m, lane.x_m), np.interp(s, lane.s_m, lane.y_m)
    c, sn = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
    cx, cy = ego.x_m - sign * c * u, ego.y_m - sign * sn * u
    t = np.clip(u / min(APPROACH_BLEND_M, length), 0.0, 1.0)
    w = t * t * (3.0 - 2.0 * t)
    pts = np.column_stack([(1.0 - w) * cx + w * lx, (1.0 - w) * cy + w * ly])
    return ReferencePath.from_points(pts, ds_m=0.25)


def _approach_blocked(path: ReferencePath, reverse: bool, vehicle: VehicleParams,
                      region: shapely.Geometry, statics: shapely.Geometry | None) -> bool:
    """Whether the drive along ``path`` curves too sharply, leaves ``region`` or comes within
    ``APPROACH_CLEAR_M`` of ``statics``."""
    if float(np.max(np.abs(path.kappa_1pm))) > \
            APPROACH_MAX_CURVATURE_SHARE / vehicle.min_turn_radius_m:
        return True
    yaw = np.asarray(path.yaw_rad) + (math.pi if reverse else 0.0)
    c = footprint_corners(np.asarray(path.x_m), np.asarray(path.y_m), yaw, vehicle)
    polys = shapely.polygons(np.concatenate([c, c[:, :1]], axis=1))
    outside = shapely.area(shapely.difference(polys, region))
    if float(np.max(outside)) >= REGION_TOLERANCE_M2:
        return True
    return statics is not None and bool(np.any(shapely.intersects(polys, statics)))


def _station_request(request: TurnaroundRequest, distance_m: float) -> TurnaroundRequest:
    """``request`` for a turn ``distance_m`` back along the lane: the space ahead grows by the
    distance (at most ``STATION_ROOM_M``; the blockage's boxes and the region cut it)."""
    ahead = min(request.space_ahead_m + distance_m, max(STATION_ROOM_M, request.space_ahead_m))
    return replace(request, space_ahead_m=max(ahead, 1.0))


def turn_stations(request: TurnaroundRequest, ego: EgoState, obstacles: Sequence[ObstacleBox],
                  region: shapely.Geometry, lane: ReferencePath, vehicle: VehicleParams,
                  config: TurnaroundConfig, max_backup_m: float, max_ahead_m: float
                  ) -> list[TurnStation]:
    """The places along ``lane`` (every ``STATION_STEP_M`` up to ``max_backup_m`` back and
    ``max_ahead_m`` ahead) where a turn fits, best first: the rectangle of ``request``,
    aligned with the lane there (its space ahead grown by the distance backed up), is cut to
    the part of it inside ``region`` and before / after the static obstacles across it
    (``usable_range``, ``straight_part``); the geometric construction must reach the
    opposing heading in that room within ``phase_limit`` moves, and the drive there must be
    clear (``approach_path``, ``_approach_blocked``). Rated by moves x ``MOVE_COST_S`` plus
    the drive's length at ``APPROACH_SPEED_MPS``; places closer than ``STATION_SPREAD_M``
    to a better one are dropped."""
    s0 = lane.project(ego.x_m, ego.y_m).s_m
    statics = [ob for ob in obstacles if ob.speed_mps <= STATIC_MAX_SPEED_MPS]
    static_area = shapely.union_all([shapely.Polygon(ob.corners_xy()) for ob in statics]
                                    ).buffer(APPROACH_CLEAR_M) if statics else None
    m = config.edge_margin_m
    grown = grown_region(region)
    rated: list[tuple[float, float, float, int]] = []
    n_back = int(max_backup_m // STATION_STEP_M)
    n_ahead = int(max_ahead_m // STATION_STEP_M)
    for k in [*range(1, n_back + 1), *(-j for j in range(1, n_ahead + 1))]:
        d = k * STATION_STEP_M
        s1 = s0 - d
        if s1 < 0.0 or s1 > lane.length_m:
            continue
        x, y, yaw, _ = lane.sample(s1)
        req = _station_request(request, d)
        try:
            road, frame = road_for(req, replace(ego, x_m=x, y_m=y, yaw_rad=yaw))
        except ValueError:
            continue
        x_lo, x_hi, boxes = usable_range(road, turn_area_boxes(statics, road, frame), vehicle)
        part = straight_part(road, frame, vehicle, region, x_lo, x_hi, m, grown)
        if not part.at_car:
            continue
        lo, hi = part.x_min_m, part.x_max_m
        if hi <= vehicle.front_length_m + m or -lo <= vehicle.rear_overhang_m + m:
            continue
        room = Road(road.width_m, road.lanes_each_way, hi, -lo, _clip(boxes, lo, hi, 0.0))
        geo = construct(room, vehicle, margin_m=m, max_moves=2 * config.phase_limit)
        if not geo.reached_heading or geo.n_moves > config.phase_limit:
            continue
        cost = geo.n_moves * MOVE_COST_S + abs(d) / APPROACH_SPEED_MPS
        rated.append((cost, d, yaw, geo.n_moves))
    rated.sort()
    out: list[TurnStation] = []
    for _cost, d, yaw, moves in rated:
        if any(abs(d - o.distance_m) < STATION_SPREAD_M for o in out):
            continue
        path = approach_path(lane, ego, d)
        if path is None or _approach_blocked(path, d > 0, vehicle, region, static_area):
            continue
        req = _station_request(request, d)
        out.append(TurnStation(d, float(path.x_m[-1]), float(path.y_m[-1]), yaw, path, req,
                               moves))
    return out
