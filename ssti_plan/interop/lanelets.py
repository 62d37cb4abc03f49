"""A lanelet map (Lanelet2 or CommonRoad) as the planner's road-network model.

Both formats describe roads the same way: *lanelets*, each a left and a right bound with a
direction of travel, linked to their successors and to their neighbours beside them. The two
readers (:mod:`ssti_plan.interop.lanelet2_map`, :mod:`ssti_plan.interop.commonroad_map`)
describe every drivable lanelet (one per direction: a two-way Lanelet2 lanelet gives two) as a
format-neutral :class:`LaneletSpec`; :func:`build_network` turns them into an
:class:`rndf.RoadNetwork`, the model routing, the MLR, the CIM, the simulator and the service
consume, plus the side tables the RNDF model has no place for (:class:`ImportedMap`).

Mapping (docs/interop.md):

* a lanelet is a lane; its waypoints are its centreline vertices (repeats within
  :data:`MIN_STEP_M` dropped); its width is the mean distance between its bounds; the bounds
  themselves are kept in :attr:`ImportedMap.bounds`;
* a segment is a cross-section of road: the lanelets linked by left/right neighbourhood, same
  direction or opposing (connected components), numbered in the readers' order;
* a successor is an exit from the lanelet's last waypoint to the successor's first (the same
  point: routing counts such a join as its straight distance, see ``routing/graph.py``);
* a lane change is allowed only where the source format allows it (Lanelet2's traffic rules,
  CommonRoad's neighbour and marking data): the network lists them (``lane_change_to``
  extensions, :func:`ssti_plan.routing.graph.listed_lane_changes`) instead of routing deriving
  them from geometry; the RNDF boundary markings say the same to a reader of the file
  (``broken_white`` where a change is allowed, ``solid_white`` beside a same-direction lane
  where not, ``double_yellow`` beside an opposing lane);
* stop lines, traffic lights and yield regulations are stops at the waypoint nearest the
  stop position (:attr:`ImportedMap.stop_reasons` says which);
* speed limits per segment (the lowest of its lanes) in :attr:`ImportedMap.speed_limits_mps`,
  as an MDF would give them (:meth:`ImportedMap.mission`);
* drivable areas (Lanelet2 parking areas) are zones with their outer bound as the perimeter.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import shapely

from rndf import (
    Checkpoint,
    Exit,
    Extension,
    Lane,
    LaneId,
    LocalFrame,
    Mission,
    Perimeter,
    RoadNetwork,
    Segment,
    SpeedLimit,
    Waypoint,
    WaypointId,
    Zone,
)
from rndf.model import MPH_TO_MPS
from ssti_plan.interop.errors import ImportFileError

LaneletKey = str
"""A lanelet of the source map in one direction: its id, with ``"~"`` appended for the
inverted direction of a two-way Lanelet2 lanelet (``"45012"``, ``"45012~"``)."""

SourceFormat = Literal["lanelet2", "commonroad"]

MIN_STEP_M = 0.01
"""Centreline vertices closer than this to the previous kept one are dropped [m]."""

LANE_CHANGES_KEYWORD = "lane_changes"
"""Network extension ``lane_changes listed``: only the listed lane changes are allowed."""
LANE_CHANGE_TO_KEYWORD = "lane_change_to"
"""Lane extension ``lane_change_to M.N``: a lane change from this lane onto lane ``M.N``."""

CHECKPOINT_SNAP_M = 0.5
"""A checkpoint lands on a centreline vertex within this distance of where it was asked for,
else on a vertex inserted there [m]."""

StopReason = Literal["stop_line", "traffic_light", "yield", "stop_sign"]


@dataclass(frozen=True, eq=False)
class LaneletSpec:
    """One drivable lanelet in one direction, in the local frame [m].

    key: its :data:`LaneletKey`; source_id: the lanelet's id in the file.
    centre_m / left_m / right_m: (N, 2) centreline and bounds, in the direction of travel.
    successors: lanelets one may drive into from its end.
    change_left / change_right: the neighbour a lane change onto is allowed (None: none).
    adjacent_left / adjacent_right: the same-direction neighbour beside it, allowed or not.
    opposing: lanelets beside it running the other way.
    stops: (station along the centreline [m], reason) of each place to stop.
    speed_limit_mps: the lanelet's speed limit [m/s], None when the map gives none.
    subtype: the source's lanelet kind (``road``, ``highway``, ``urban``...), for reports.
    """

    key: LaneletKey
    source_id: int
    centre_m: np.ndarray
    left_m: np.ndarray
    right_m: np.ndarray
    successors: tuple[LaneletKey, ...] = ()
    change_left: LaneletKey | None = None
    change_right: LaneletKey | None = None
    adjacent_left: LaneletKey | None = None
    adjacent_right: LaneletKey | None = None
    opposing: tuple[LaneletKey, ...] = ()
    stops: tuple[tuple[float, StopReason], ...] = ()
    speed_limit_mps: float | None = None
    subtype: str = ""


@dataclass(frozen=True, eq=False)
class AreaSpec:
    """A drivable area (a Lanelet2 parking area): its outer bound (N, 2) [m]."""

    source_id: int
    outline_m: np.ndarray
    subtype: str = ""


@dataclass(frozen=True, eq=False)
class LaneBounds:
    """The real left and right bounds of a lane, (N, 2) each [m], in its direction of travel."""

    left_m: np.ndarray
    right_m: np.ndarray

    def polygon(self) -> shapely.Polygon:
        """The lane's area between its bounds (valid: self-touching rings repaired)."""
        ring = np.vstack([self.left_m, self.right_m[::-1]])
        poly = shapely.Polygon(ring)
        return poly if poly.is_valid else shapely.make_valid(poly).buffer(0)


@dataclass(frozen=True, eq=False)
class ImportedMap:
    """A road network imported from a lanelet map, with what the RNDF model has no field for.

    network: the planner's model. source_format / source: where it came from.
    lane_of / lanelet_of: lanelet key <-> lane id. zone_of_area: area id -> zone id.
    bounds: every lane's real bounds. stop_reasons: why each stop waypoint is a stop.
    speed_limits_mps: per segment id [m/s] (segments without a limit omitted).
    projection: how the file's coordinates became local metres (the origin).
    counts: element counts of the source (lanelets, areas, regulatory elements, ...).
    """

    network: RoadNetwork
    source_format: SourceFormat
    source: str
    lane_of: Mapping[LaneletKey, LaneId]
    lanelet_of: Mapping[LaneId, LaneletKey]
    bounds: Mapping[LaneId, LaneBounds]
    stop_reasons: Mapping[WaypointId, StopReason]
    speed_limits_mps: Mapping[int, float]
    zone_of_area: Mapping[int, int] = field(default_factory=dict)
    projection: str = ""
    counts: Mapping[str, int] = field(default_factory=dict)

    def with_counts(self, **more: int) -> ImportedMap:
        """A copy with more source counts (the load time, ...); this one is left as it is."""
        return replace(self, counts={**self.counts, **more})

    def mission(self, checkpoints: Sequence[int] = (), name: str = "imported") -> Mission:
        """A mission over this map with its speed limits (MDF semantics: mph, 0 = none)."""
        limits = tuple(SpeedLimit(sid, 0.0, v / MPH_TO_MPS)
                       for sid, v in sorted(self.speed_limits_mps.items()))
        return Mission(name=name, rndf_name=self.network.name,
                       checkpoints=tuple(checkpoints), speed_limits=limits,
                       source=self.source)

    def lanelets_of_route(self, nodes: Sequence[WaypointId]) -> tuple[LaneletKey, ...]:
        """The lanelets a route's nodes pass through, in order (each once per visit)."""
        out: list[LaneletKey] = []
        for w in nodes:
            key = self.lanelet_of.get(w.lane_id)
            if key is not None and (not out or out[-1] != key):
                out.append(key)
        return tuple(out)

    def lane_polygon(self, lane: LaneId) -> shapely.Polygon:
        """The area between the lane's real bounds."""
        return self.bounds[lane].polygon()

    def drivable_region(self) -> shapely.Geometry:
        """The union of every lane's area between its real bounds and every zone."""
        parts = [b.polygon() for b in self.bounds.values()]
        for zone in self.network.zones:
            pts = [(p.x_m, p.y_m) for p in zone.perimeter.points]
            if len(pts) >= 3:
                parts.append(shapely.Polygon(pts).buffer(0))
        return shapely.union_all(parts)


def _thin(xy: np.ndarray) -> np.ndarray:
    """Drop vertices within MIN_STEP_M of the previous kept one (the last one stays)."""
    keep = [0]
    for i in range(1, len(xy)):
        if math.dist(xy[i], xy[keep[-1]]) >= MIN_STEP_M:
            keep.append(i)
    if len(keep) == 1 and len(xy) > 1:
        keep.append(len(xy) - 1)
    elif keep[-1] != len(xy) - 1 and len(keep) > 1:
        keep[-1] = len(xy) - 1   # end exactly where the successor starts
    return np.asarray(xy, dtype=float)[keep]


def _with_vertex_at(xy: np.ndarray, s_m: float, within_m: float) -> np.ndarray:
    """The polyline with a vertex inserted at station ``s_m`` unless one is within
    ``within_m`` of it (a checkpoint lands where it was asked for, not on a sparse vertex)."""
    d = np.hypot(*np.diff(xy, axis=0).T)
    st = np.concatenate(([0.0], np.cumsum(d)))
    if len(xy) < 2 or np.min(np.abs(st - s_m)) <= within_m or not 0.0 < s_m < st[-1]:
        return xy
    k = int(np.searchsorted(st, s_m)) - 1
    t = (s_m - st[k]) / d[k] if d[k] > 0 else 0.0
    return np.vstack([xy[: k + 1], xy[k] + t * (xy[k + 1] - xy[k]), xy[k + 1:]])


def _width_m(spec: LaneletSpec) -> float:
    """Mean distance between the bounds at the centreline vertices [m]."""
    left = shapely.LineString(spec.left_m) if len(spec.left_m) > 1 else shapely.Point(spec.left_m[0])
    right = (shapely.LineString(spec.right_m) if len(spec.right_m) > 1
             else shapely.Point(spec.right_m[0]))
    pts = shapely.points(spec.centre_m)
    w = shapely.distance(pts, left) + shapely.distance(pts, right)
    return float(np.mean(w)) if len(w) else 0.0


def _segments(specs: Sequence[LaneletSpec]) -> list[list[LaneletSpec]]:
    """Connected components of the beside relations (adjacent and opposing), in input order."""
    by_key = {s.key: i for i, s in enumerate(specs)}
    parent = list(range(len(specs)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, s in enumerate(specs):
        for other in (s.adjacent_left, s.adjacent_right, *s.opposing):
            j = by_key.get(other) if other is not None else None
            if j is not None:
                parent[find(i)] = find(j)
    groups: dict[int, list[LaneletSpec]] = {}
    for i, s in enumerate(specs):
        groups.setdefault(find(i), []).append(s)
    return sorted(groups.values(), key=lambda g: by_key[g[0].key])


def _marking(spec: LaneletSpec, side: Literal["left", "right"]) -> str | None:
    change = spec.change_left if side == "left" else spec.change_right
    adjacent = spec.adjacent_left if side == "left" else spec.adjacent_right
    if change is not None:
        return "broken_white"
    if adjacent is not None:
        return "solid_white"
    if side == "left" and spec.opposing:
        return "double_yellow"
    return None


def build_network(
    name: str,
    specs: Sequence[LaneletSpec],
    *,
    source: str,
    source_format: SourceFormat,
    areas: Sequence[AreaSpec] = (),
    projection: str = "",
    counts: Mapping[str, int] | None = None,
    checkpoints_at: Sequence[tuple[LaneletKey, float]] = (),
) -> ImportedMap:
    """The road network of the lanelets ``specs`` (see the module docstring for the mapping).

    checkpoints_at: (lanelet, station [m]) of checkpoints to number 1, 2, ... in this order
    (a mission's goals), each at a waypoint within :data:`CHECKPOINT_SNAP_M` of the station
    (inserted into the centreline when no vertex is that near).
    Raises :class:`ImportFileError` naming ``source`` when no lanelet is usable.
    """
    usable = [s for s in specs if len(s.centre_m) >= 2]
    if not usable:
        raise ImportFileError(f"no drivable lanelet in {source_format} map {name!r}",
                              file=source)
    groups = _segments(usable)
    lane_of: dict[LaneletKey, LaneId] = {}
    for si, group in enumerate(groups, start=1):
        for li, s in enumerate(group, start=1):
            lane_of[s.key] = LaneId(si, li)
    # waypoints first: exits and lane changes refer to other lanes' first waypoints
    points: dict[LaneletKey, tuple[Waypoint, ...]] = {}
    stations: dict[LaneletKey, np.ndarray] = {}
    for s in usable:
        lid = lane_of[s.key]
        xy = _thin(s.centre_m)
        for key, s_m in checkpoints_at:
            if key == s.key:
                xy = _with_vertex_at(xy, s_m, CHECKPOINT_SNAP_M)
        points[s.key] = tuple(
            Waypoint(WaypointId(lid.segment, lid.lane, k + 1), None, None, float(x), float(y))
            for k, (x, y) in enumerate(xy.tolist()))
        d = np.hypot(*np.diff(xy, axis=0).T)
        stations[s.key] = np.concatenate(([0.0], np.cumsum(d)))

    def nearest(key: LaneletKey, s_m: float) -> WaypointId:
        k = int(np.argmin(np.abs(stations[key] - s_m)))
        return points[key][k].id

    stop_reasons: dict[WaypointId, StopReason] = {}
    cps: dict[LaneletKey, list[Checkpoint]] = {}
    for n, (key, s_m) in enumerate(checkpoints_at, start=1):
        if key not in points:
            raise ImportFileError(f"checkpoint {n}: lanelet {key} is not a drivable lanelet",
                                  file=source)
        cps.setdefault(key, []).append(Checkpoint(n, nearest(key, s_m)))
    segments: list[Segment] = []
    bounds: dict[LaneId, LaneBounds] = {}
    limits: dict[int, float] = {}
    for si, group in enumerate(groups, start=1):
        lanes: list[Lane] = []
        for s in group:
            lid = lane_of[s.key]
            wps = points[s.key]
            exits = tuple(Exit(wps[-1].id, points[t][0].id)
                          for t in s.successors if t in points)
            stops: list[WaypointId] = []
            for s_m, why in s.stops:
                w = nearest(s.key, s_m)
                if w not in stop_reasons:
                    stops.append(w)
                    stop_reasons[w] = why
            ext = tuple(Extension(LANE_CHANGE_TO_KEYWORD, (str(lane_of[t]),))
                        for t in (s.change_left, s.change_right) if t is not None and t in lane_of)
            lanes.append(Lane(
                id=lid, waypoints=wps, width_m=round(_width_m(s), 3) or None,
                left_boundary=_marking(s, "left"), right_boundary=_marking(s, "right"),
                checkpoints=tuple(cps.get(s.key, ())), stops=tuple(stops), exits=exits,
                extensions=ext))
            bounds[lid] = LaneBounds(np.asarray(s.left_m, dtype=float),
                                     np.asarray(s.right_m, dtype=float))
            if s.speed_limit_mps:
                limits[si] = min(limits.get(si, math.inf), float(s.speed_limit_mps))
        segments.append(Segment(si, None, tuple(lanes)))
    zones: list[Zone] = []
    zone_of_area: dict[int, int] = {}
    for a in areas:
        outline = _thin(np.asarray(a.outline_m, dtype=float))
        if len(outline) > 1 and math.dist(outline[0], outline[-1]) < MIN_STEP_M:
            outline = outline[:-1]
        if len(outline) < 3:
            continue
        zid = len(segments) + len(zones) + 1
        pts = tuple(Waypoint(WaypointId(zid, 0, k + 1), None, None, float(x), float(y))
                    for k, (x, y) in enumerate(outline.tolist()))
        zones.append(Zone(zid, f"area {a.source_id} ({a.subtype})" if a.subtype
                          else f"area {a.source_id}", Perimeter(zid, pts)))
        zone_of_area[a.source_id] = zid
    net = RoadNetwork(
        name=name, format_version=None, creation_date=None, segments=tuple(segments),
        zones=tuple(zones), frame=LocalFrame.local_xy(), source=source,
        extensions=(Extension(LANE_CHANGES_KEYWORD, ("listed",)),))
    return ImportedMap(
        network=net, source_format=source_format, source=source, lane_of=lane_of,
        lanelet_of={v: k for k, v in lane_of.items()}, bounds=bounds,
        stop_reasons=stop_reasons, speed_limits_mps=limits, zone_of_area=zone_of_area,
        projection=projection, counts=dict(counts or {}))
