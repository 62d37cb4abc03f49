"""GeoJSON (RFC 7946) export of a road network.

Features (``properties.kind``): ``lane`` (polygon from the lane width), ``centerline``
(LineString), ``waypoint``, ``stop``, ``checkpoint`` (Points), ``exit`` (LineString from the exit
to the entry point), ``zone`` (perimeter polygon), ``perimeter_point``, ``spot`` (polygon from the
spot width along its two waypoints). Every feature carries its RNDF id; lanes carry width,
boundaries and direction (mean heading and the segment's direction group: lanes of a segment
with the same ``direction_group`` run the same way).

Coordinates are WGS84 longitude/latitude as GeoJSON requires (``frame="wgs84"``, the file's own
lat/lon for points, polygons mapped back from the local frame), or the planner's local metric
frame (``frame="local"``, x east / y north metres; not standard GeoJSON CRS, so the collection
carries a ``frame`` member describing it). A local x/y file (no geodetic anchor) can only be
exported with ``frame="local"``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import shapely
from shapely.geometry.polygon import orient

from rndf.geometry import network_geometry
from rndf.ids import LaneId
from rndf.model import RoadNetwork

ExportFrame = Literal["wgs84", "local"]

DEFAULT_SPOT_WIDTH_M = 3.0
"""Spot width used when the file gives none [m]."""


def direction_groups(net: RoadNetwork, default_lane_width_m: float = 3.66) -> dict[LaneId, int]:
    """Per lane, 0 or 1: lanes of a segment with the same number run the same way (group 0 is
    the group of the segment's first lane). Lanes whose direction is undetermined get their own
    comparison with the first lane's group by heading."""
    geo = network_geometry(net, default_lane_width_m)
    out: dict[LaneId, int] = {}
    for seg in net.segments:
        if not seg.lanes:
            continue
        ref = seg.lanes[0].id
        out[ref] = 0
        nb = geo.neighbors(ref)
        same = set(nb.same_direction)
        for lane in seg.lanes[1:]:
            if lane.id in same:
                out[lane.id] = 0
            elif lane.id in nb.opposing:
                out[lane.id] = 1
            else:
                h0 = _mean_heading(geo.headings_rad(ref))
                h1 = _mean_heading(geo.headings_rad(lane.id))
                out[lane.id] = 0 if np.cos(h1 - h0) >= 0 else 1
    return out


def _mean_heading(h: np.ndarray) -> float:
    return float(np.arctan2(np.sin(h).sum(), np.cos(h).sum()))


class _Coords:
    """Maps local metric coordinates to the output frame."""

    def __init__(self, net: RoadNetwork, frame: ExportFrame) -> None:
        if frame not in ("wgs84", "local"):
            raise ValueError(f"frame must be 'wgs84' or 'local', got {frame!r}")
        if frame == "wgs84" and not net.frame.is_geodetic:
            raise ValueError(
                f"RNDF {net.name!r} is in local x/y metres and has no WGS84 anchor; "
                "export it with frame 'local'"
            )
        self.net = net
        self.frame = frame

    def arr(self, xy: np.ndarray) -> list[list[float]]:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.frame == "local":
            return np.round(xy, 3).tolist()
        lat, lon = self.net.frame.to_wgs84(xy[:, 0], xy[:, 1])
        return np.round(np.column_stack([lon, lat]), 8).tolist()

    def point(self, w) -> list[float]:
        if self.frame == "local" or w.lat_deg is None:
            return [round(w.x_m, 3), round(w.y_m, 3)]
        return [w.lon_deg, w.lat_deg]

    def polygon(self, poly: shapely.Polygon) -> dict[str, Any] | None:
        if poly.is_empty:
            return None
        if poly.geom_type == "MultiPolygon":
            poly = max(poly.geoms, key=lambda g: g.area)
        poly = orient(poly, 1.0)   # RFC 7946: exterior counter-clockwise
        rings = [self.arr(np.asarray(poly.exterior.coords))]
        rings += [self.arr(np.asarray(r.coords)) for r in poly.interiors]
        return {"type": "Polygon", "coordinates": rings}


def _feature(geometry: dict[str, Any] | None, **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def to_geojson(net: RoadNetwork, frame: ExportFrame = "wgs84",
               default_lane_width_m: float = 3.66) -> dict[str, Any]:
    """The network as a GeoJSON FeatureCollection (a JSON-serialisable dict).

    Raises ValueError for ``frame="wgs84"`` on a local x/y network.
    """
    c = _Coords(net, frame)
    geo = network_geometry(net, default_lane_width_m)
    groups = direction_groups(net, default_lane_width_m)
    feats: list[dict[str, Any]] = []
    for seg in net.segments:
        for lane in seg.lanes:
            lg = geo.lane(lane.id)
            nb = geo.neighbors(lane.id)
            heading = _mean_heading(lg.headings_rad)
            props = dict(
                id=str(lane.id), segment=seg.id, segment_name=seg.name,
                width_m=round(lg.width_m, 4), width_ft=lane.width_ft,
                width_from_file=lg.width_from_file,
                left_boundary=lane.left_boundary, right_boundary=lane.right_boundary,
                length_m=round(lg.length_m, 3),
                heading_deg=round(float(np.degrees(heading)), 2),
                direction_group=groups[lane.id],
                left_lane=str(nb.left) if nb.left else None,
                right_lane=str(nb.right) if nb.right else None,
                same_direction=[str(x) for x in nb.same_direction],
                opposing=[str(x) for x in nb.opposing],
            )
            feats.append(_feature(c.polygon(lg.polygon), kind="lane", **props))
            line = {"type": "LineString", "coordinates": [c.point(w) for w in lane.waypoints]}
            feats.append(_feature(line, kind="centerline", id=str(lane.id),
                                  direction_group=groups[lane.id],
                                  heading_deg=props["heading_deg"]))
            stops = set(lane.stops)
            cps = {cp.waypoint_id: cp.checkpoint_id for cp in lane.checkpoints}
            for w in lane.waypoints:
                feats.append(_feature({"type": "Point", "coordinates": c.point(w)},
                                      kind="waypoint", id=str(w.id), lane=str(lane.id),
                                      stop=w.id in stops, checkpoint=cps.get(w.id)))
            for s in lane.stops:
                feats.append(_feature({"type": "Point", "coordinates": c.point(net.waypoint(s))},
                                      kind="stop", id=str(s), lane=str(lane.id)))
            for cp in lane.checkpoints:
                w = net.waypoint(cp.waypoint_id)
                feats.append(_feature({"type": "Point", "coordinates": c.point(w)},
                                      kind="checkpoint", id=str(cp.waypoint_id),
                                      checkpoint_id=cp.checkpoint_id))
    for e in net.exits():
        a, b = net.waypoint(e.from_id), net.waypoint(e.to_id)
        feats.append(_feature({"type": "LineString", "coordinates": [c.point(a), c.point(b)]},
                              kind="exit", id=f"{e.from_id}->{e.to_id}", from_id=str(e.from_id),
                              to_id=str(e.to_id)))
    for zone in net.zones:
        feats.append(_feature(c.polygon(geo.zone_polygon(zone.id)), kind="zone", id=zone.id,
                              name=zone.name, spots=len(zone.spots),
                              perimeter_points=len(zone.perimeter.points)))
        for p in zone.perimeter.points:
            feats.append(_feature({"type": "Point", "coordinates": c.point(p)},
                                  kind="perimeter_point", id=str(p.id), zone=zone.id))
        for spot in zone.spots:
            width_m = spot.width_m or DEFAULT_SPOT_WIDTH_M
            xy = np.array([(w.x_m, w.y_m) for w in spot.waypoints])
            shape = shapely.LineString(xy) if xy.shape[0] >= 2 else shapely.Point(xy[0])
            poly = shapely.buffer(shape, width_m / 2.0, cap_style="flat")
            feats.append(_feature(
                c.polygon(poly), kind="spot", id=str(spot.id), zone=zone.id,
                width_m=round(width_m, 4), width_ft=spot.width_ft,
                width_from_file=spot.width_m is not None,
                checkpoints=[cp.checkpoint_id for cp in spot.checkpoints],
                waypoints=[str(w.id) for w in spot.waypoints],
            ))
            for cp in spot.checkpoints:
                w = net.waypoint(cp.waypoint_id)
                feats.append(_feature({"type": "Point", "coordinates": c.point(w)},
                                      kind="checkpoint", id=str(cp.waypoint_id),
                                      checkpoint_id=cp.checkpoint_id))
    out: dict[str, Any] = {"type": "FeatureCollection", "name": net.name, "features": feats}
    if frame == "local":
        out["frame"] = {
            "kind": net.frame.kind, "units": "m", "axes": "x east, y north",
            "lat0_deg": net.frame.lat0_deg, "lon0_deg": net.frame.lon0_deg,
            "proj": net.frame.proj_string, "description": net.frame.describe(),
        }
    return out


__all__ = ["DEFAULT_SPOT_WIDTH_M", "direction_groups", "to_geojson"]
