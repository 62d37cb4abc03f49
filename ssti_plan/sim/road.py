"""The drivable region of a map for the simulator's road-edge check: the lanes' strips, the
ground between neighbouring lanes, the intersections' hulls and the zones (the strict version
the post-hoc metrics use is ``ssti_plan.sim.metrics.strict_road``)."""

from __future__ import annotations

import math

import numpy as np
import shapely

from rndf import RoadNetwork, WaypointId, network_geometry
from ssti_plan.drive_plan import DrivePlanner

INTERSECTION_REACH_M = 12.0
"""How far up each lane an intersection's drivable hull extends from its exit/entry point."""


def drivable_region(net: RoadNetwork, paths: DrivePlanner, default_width_m: float,
                    margin_m: float = 0.75) -> shapely.Geometry:
    """The drivable region of a map: every lane's corner-rounded centreline buffered by half
    its width (plus ``margin_m``: the lane markings are not walls), every exit's
    intersection hull (exit point, entry point and the corner where their lanes meet,
    buffered likewise), and every zone's perimeter."""
    parts = []
    for lane in net.lanes():
        if len(lane.waypoints) < 2:
            continue
        half = 0.5 * (lane.width_m or default_width_m) + margin_m
        path, _ = paths.lane_path(lane.id)
        parts.append(shapely.LineString(path.xy).buffer(half, cap_style="flat"))
        for e in lane.exits:
            into_zone = e.to_id.b == 0
            # an intersection is wider than the lane strips leading into it: half a lane
            # width more around its hull
            parts.append(_exit_hull(paths, e.from_id, e.to_id,
                                    default_width_m + margin_m if into_zone
                                    else half + 0.5 * (lane.width_m or default_width_m)))
    parts.extend(between_lanes(net, paths, default_width_m))
    for zone in net.zones:
        pts = [(w.x_m, w.y_m) for w in zone.perimeter.points]
        if len(pts) >= 3:
            parts.append(shapely.Polygon(pts).buffer(margin_m + 1.0))
        for e in zone.perimeter.exits:
            # a zone exit has no lane on one side: allow a full lane width around it
            parts.append(_exit_hull(paths, e.from_id, e.to_id, default_width_m + margin_m))
    return shapely.union_all(parts).buffer(0)


def between_lanes(net: RoadNetwork, paths: DrivePlanner, default_width_m: float
                   ) -> list[shapely.Geometry]:
    """The ground between neighbouring lanes of a segment (same-direction neighbours, and
    opposing lanes without a median: centres at most 1.6 lane widths apart), which is road
    however far apart the RNDF puts the centrelines (Victorville's lanes are 5.3 m apart with
    3.66 m widths: a lane change crossed a sliver outside every lane strip): the quads
    between each lane's samples and their projections on the neighbour, where the neighbour
    runs alongside."""
    geo = network_geometry(net, default_width_m)
    out = []
    done: set[frozenset] = set()
    for lane in net.lanes():
        if len(lane.waypoints) < 2:
            continue
        nb = geo.neighbors(lane.id)
        w = lane.width_m or default_width_m
        others = [o for o in (nb.left, nb.right) if o is not None] + [
            o for o in nb.opposing if abs(nb.offsets_m.get(o, math.inf)) <= 1.6 * w]
        if not others:
            continue
        path, _ = paths.lane_path(lane.id)
        xy = path.xy[:: max(len(path.xy) // 400, 1)]
        for o in others:
            if frozenset((o, lane.id)) in done:
                continue
            done.add(frozenset((o, lane.id)))
            line = shapely.LineString(paths.lane_path(o)[0].xy).simplify(0.05)
            d = shapely.line_locate_point(line, shapely.points(xy))
            proj = shapely.get_coordinates(shapely.line_interpolate_point(line, d))
            ok = (np.hypot(*(proj - xy).T) <= 1.6 * w) & (d > 1e-6) & (d < line.length - 1e-6)
            k = np.flatnonzero(ok[:-1] & ok[1:])
            if len(k):
                rings = np.stack([xy[k], xy[k + 1], proj[k + 1], proj[k], xy[k]], axis=1)
                quads = shapely.make_valid(shapely.polygons(rings))
                out.append(shapely.union_all(quads).buffer(0.05))
    return out


def _exit_hull(paths: DrivePlanner, u: WaypointId, v: WaypointId, half_m: float
               ) -> shapely.Geometry:
    pu, pv = paths.node_xy(u), paths.node_xy(v)
    pts = [pu, pv]
    # the intersection box reaches a little up the lanes on both sides (a turn may start
    # before the exit waypoint and end after the entry waypoint)
    for w, sign in ((u, -1.0), (v, 1.0)):
        if paths.is_lane_waypoint(w):
            lane_path, s_w = paths.waypoint_station(w)
            x, y, _, _ = lane_path.sample(s_w + sign * INTERSECTION_REACH_M)
            pts.append((x, y))
    hu, hv = paths.node_heading_rad(u), paths.node_heading_rad(v)
    if hu is not None and hv is not None:
        d0 = np.array([math.cos(hu), math.sin(hu)])
        d1 = np.array([math.cos(hv), math.sin(hv)])
        a = np.column_stack([d0, -d1])
        if abs(np.linalg.det(a)) > 1e-6:
            t, w = np.linalg.solve(a, np.array(pv) - np.array(pu))
            chord = math.dist(pu, pv)
            if 0 <= t <= 2 * chord + 20 and -2 * chord - 20 <= w <= 0:
                pts.append(tuple(np.array(pu) + t * d0))
    return shapely.MultiPoint(pts).convex_hull.buffer(half_m)
