"""2. The strict road: each lane's centreline buffered by exactly half its width, intersections
as hulls, zones as their perimeters; the footprint area outside it, lane membership (own,
opposing, none) and the road metrics."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from rndf import LaneId, RoadNetwork
from ssti_plan.collision import VehicleDims, swept_boxes
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.perception.types import box_corners_xy
from ssti_plan.sim.metrics.results import (
    _COL,
    AREA_EPS_M2,
    AUTHORISED_BEHAVIOURS,
    CHUNK_PAD_M,
    LANE_EVERY,
    PIECE_SAMPLES,
    FloatArray,
    RoadMetrics,
)
from ssti_plan.sim.metrics.signal import _dt, _episodes
from ssti_plan.sim.road import between_lanes


@dataclass(frozen=True)
class StrictRoad:
    """The map's road with no margin (built once per run by :func:`strict_road`).

    region: lane strips (each lane's corner-rounded centreline buffered by half its width, flat
    ends), intersection hulls, zones and the ground between neighbouring lanes (prepared);
    areas: intersection hulls and zones only (prepared); the lane strips again in short pieces
    (PIECE_SAMPLES path samples) for the point-in-lane queries, each with its lane and
    direction."""

    region: shapely.Geometry
    areas: shapely.Geometry
    lane_ids: tuple[LaneId, ...]
    piece_lane: np.ndarray  # (P,) index into lane_ids of each piece of a lane strip
    piece_dir: np.ndarray  # (P, 2) unit direction of the piece's lane
    tree: shapely.STRtree  # over the pieces


def _corner(pu: FloatArray, hu: float, pv: FloatArray, hv: float) -> FloatArray | None:
    """Where the line out of ``pu`` along ``hu`` meets the line into ``pv`` along ``hv``
    (None when they are parallel or meet behind)."""
    d0 = np.array([math.cos(hu), math.sin(hu)])
    d1 = np.array([math.cos(hv), math.sin(hv)])
    m = np.column_stack([d0, -d1])
    if abs(np.linalg.det(m)) < 1e-6:
        return None
    a, c = np.linalg.solve(m, pv - pu)
    chord = float(np.hypot(*(pv - pu)))
    return pu + a * d0 if 0.0 <= a <= 2 * chord + 20 and -2 * chord - 20 <= c <= 0.0 else None


def _strict_hull(paths: DrivePlanner, u: Any, v: Any, half_m: float) -> shapely.Geometry:
    """An intersection: the hull of the exit, the entry and the corner where their lanes meet
    (when both are lane points), buffered by half a lane width: the lanes' edges, no margin."""
    pu, pv = np.array(paths.node_xy(u)), np.array(paths.node_xy(v))
    pts = [pu, pv]
    hu, hv = paths.node_heading_rad(u), paths.node_heading_rad(v)
    if hu is not None and hv is not None:
        c = _corner(pu, hu, pv, hv)
        if c is not None:
            pts.append(c)
    return shapely.MultiPoint(pts).convex_hull.buffer(half_m)


def strict_road(net: RoadNetwork, paths: DrivePlanner, default_width_m: float) -> StrictRoad:
    """Build the strict road of a map (see :class:`StrictRoad`)."""
    lanes = [ln for ln in net.lanes() if len(ln.waypoints) >= 2]
    halves = np.array([0.5 * (ln.width_m or default_width_m) for ln in lanes])
    xys = [paths.lane_path(ln.id)[0].xy for ln in lanes]
    strips = shapely.buffer(np.array([shapely.LineString(xy) for xy in xys], dtype=object),
                            halves, cap_style="flat", quad_segs=4)
    # pieces of PIECE_SAMPLES segments, each overlapping the next by one segment (so the flat
    # ends of two pieces are square to the same segment: no wedge between them on a bend)
    p_xy, p_lane, p_dir = [], [], []
    for k, xy in enumerate(xys):
        i0 = np.arange(0, max(len(xy) - 1, 1), PIECE_SAMPLES)
        for a in i0:
            seg = xy[a:min(a + PIECE_SAMPLES + 2, len(xy))]
            p_xy.append(seg)
            p_lane.append(k)
            p_dir.append(seg[-1] - seg[0])
    pieces = shapely.buffer(np.array([shapely.LineString(q) for q in p_xy], dtype=object),
                            halves[p_lane], cap_style="flat", quad_segs=2)
    half_of = {ln.id: h for ln, h in zip(lanes, halves, strict=True)}
    areas = []
    for ln in lanes:
        for e in ln.exits:
            to_half = half_of.get(e.to_id.lane_id, 0.5 * default_width_m) \
                if e.to_id.b != 0 else 0.5 * default_width_m
            areas.append(_strict_hull(paths, e.from_id, e.to_id, max(half_of[ln.id], to_half)))
    for zone in net.zones:
        pts = [(w.x_m, w.y_m) for w in zone.perimeter.points]
        if len(pts) >= 3:
            areas.append(shapely.make_valid(shapely.Polygon(pts)))
        for e in zone.perimeter.exits:
            areas.append(_strict_hull(paths, e.from_id, e.to_id,
                                      half_of.get(e.to_id.lane_id, 0.5 * default_width_m)))
    area_u = shapely.union_all(areas) if areas else shapely.Polygon()
    between = between_lanes(net, paths, default_width_m)
    region = shapely.union_all([*strips, area_u, *between])
    shapely.prepare(region)
    shapely.prepare(area_u)
    d = np.array(p_dir, float).reshape(-1, 2)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    return StrictRoad(region, area_u, tuple(ln.id for ln in lanes), np.array(p_lane), d,
                      shapely.STRtree(pieces))


def outside_areas(x: FloatArray, y: FloatArray, yaw: FloatArray, dims: VehicleDims,
                  region: shapely.Geometry, chunk: int = 20) -> FloatArray:
    """Footprint area outside ``region`` [m^2] per pose. Chunks of ``chunk`` poses are covered
    by swept boxes (ssti_plan.collision.swept_boxes: every footprint in the chunk is inside the
    box); a chunk whose box is inside the region is inside at every pose, the others are
    computed pose by pose (an exact difference against the region clipped to the chunk)."""
    n = len(x)
    out = np.zeros(n)
    if n == 0:
        return out
    off = dims.centre_offset_m
    starts = np.arange(0, n, chunk)
    ends = np.minimum(starts + chunk, n)  # chunk k covers poses [start, end] (end shared)
    last = np.minimum(ends, n - 1)
    idx = np.stack([starts, np.minimum(starts + (last - starts) // 2, n - 1), last], axis=1)
    # three poses per chunk, the cover of all footprints between them (linear interpolation)
    bx = swept_boxes(x[idx], y[idx], np.unwrap(yaw)[idx], dims.length_m, dims.width_m, off,
                     CHUNK_PAD_M)
    polys = shapely.polygons(box_corners_xy(*bx[..., :5].reshape(-1, 5).T))
    inside = shapely.contains(region, polys).reshape(len(starts), -1).all(axis=1)
    todo = np.flatnonzero(~inside)
    if not len(todo):
        return out
    c, s = np.cos(yaw), np.sin(yaw)
    for k in todo:
        i0, i1 = int(starts[k]), int(last[k]) + 1
        cx, cy = x[i0:i1] + off * c[i0:i1], y[i0:i1] + off * s[i0:i1]
        fp = shapely.polygons(box_corners_xy(cx, cy, yaw[i0:i1], dims.length_m, dims.width_m))
        lo = shapely.bounds(fp).min(axis=0)
        hi = shapely.bounds(fp).max(axis=0)
        local = shapely.clip_by_rect(region, lo[0] - 1, lo[1] - 1, hi[2] + 1, hi[3] + 1)
        out[i0:i1] = np.maximum(out[i0:i1], shapely.area(shapely.difference(fp, local)))
    return out


def lane_membership(road: StrictRoad, x: FloatArray, y: FloatArray, yaw: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per point (heading ``yaw``): the index of a lane it is in that runs its way (-1: none),
    whether it is in a lane running the other way (and none running its way), in any lane, in
    an intersection or zone."""
    n = len(x)
    pi, qi = road.tree.query(shapely.points(x, y), predicate="within")
    own = np.full(n, -1)
    in_lane = np.zeros(n, bool)
    against = np.zeros(n, bool)
    d = road.piece_dir[qi]
    same = d[:, 0] * np.cos(yaw[pi]) + d[:, 1] * np.sin(yaw[pi]) >= 0.0
    in_lane[pi] = True
    own[pi[same]] = road.piece_lane[qi[same]]
    against[pi[~same]] = True
    in_area = shapely.contains_xy(road.areas, x, y) if not road.areas.is_empty \
        else np.zeros(n, bool)
    return own, against & (own < 0), in_lane, in_area


def road_metrics(trace: FloatArray, road: StrictRoad, dims: VehicleDims,
                 behaviors: Sequence[str], every: int = LANE_EVERY) -> tuple[RoadMetrics, FloatArray]:
    """The footprint against the strict region at every sample; the centre's lane at every
    ``every``-th sample. Returns the metrics and each sample's own lane index (-1: none)."""
    m, samples = road_samples(trace, road, dims, behaviors, every)
    return m, samples["own_lane"]


def road_samples(trace: FloatArray, road: StrictRoad, dims: VehicleDims,
                 behaviors: Sequence[str], every: int = LANE_EVERY
                 ) -> tuple[RoadMetrics, dict[str, FloatArray]]:
    """:func:`road_metrics` and its per-sample arrays: own_lane (index, -1: none),
    offroad_area [m^2], opposing_lane, opposing_unauthorised and no_lane (bool)."""
    t, x, y, yaw = (trace[:, _COL[k]] for k in ("t", "x", "y", "yaw"))
    n = len(t)
    dt = _dt(t)
    area = outside_areas(x, y, yaw, dims, road.region)
    out_flag = area > AREA_EPS_M2
    _, n_out = _episodes(out_flag)
    own = np.full(n, -1)
    if n == 0:
        empty = np.zeros(0, bool)
        return RoadMetrics(0.0, 0.0, 0, 0.0, 0.0, 0.0), {
            "own_lane": own, "offroad_area": area, "opposing_lane": empty,
            "opposing_unauthorised": empty, "no_lane": empty}
    sel = np.arange(0, n, every)
    o, opp, in_lane, in_area = lane_membership(road, x[sel], y[sel], yaw[sel])
    # each sample takes the state of the last evaluated one
    fill = np.minimum(np.arange(n) // every, len(sel) - 1)
    own, opp, in_lane, in_area = o[fill], opp[fill], in_lane[fill], in_area[fill]
    opposing = opp & ~in_area
    no_lane = ~in_lane & ~in_area
    beh = trace[:, _COL["behavior"]].astype(int)
    ok_beh = np.array([b in AUTHORISED_BEHAVIOURS for b in behaviors] or [False])[beh]
    (st, en), _ = _episodes(opposing)
    unauth = 0.0
    unauth_flag = np.zeros(n, bool)
    if len(st):
        csum = np.concatenate(([0], np.cumsum(ok_beh)))
        tsum = np.concatenate(([0.0], np.cumsum(dt)))
        bad = csum[en] - csum[st] == 0
        unauth = float((tsum[en] - tsum[st])[bad].sum())
        for a, b in zip(st[bad], en[bad], strict=True):
            unauth_flag[a:b] = True
    return RoadMetrics(
        max_outside_area_m2=float(area.max()), time_outside_s=float(dt[out_flag].sum()),
        outside_episodes=n_out, opposing_lane_s=float(dt[opposing].sum()),
        opposing_unauthorised_s=unauth, no_lane_s=float(dt[no_lane].sum())), {
            "own_lane": own, "offroad_area": area, "opposing_lane": opposing,
            "opposing_unauthorised": unauth_flag, "no_lane": no_lane}
