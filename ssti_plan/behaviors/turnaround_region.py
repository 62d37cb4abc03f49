"""The real road around the turnaround's straight rectangle: the drivable region near the
car in the map frame (``lanes_region``, ``turn_region``, ``lane_paths_region``; ``with_margin``
keeps a margin inside it), where a plan's swept footprint leaves it (``map_footprints``,
``footprint_outside`` -> :class:`RegionMiss`) and the part of the rectangle that stays inside
it (``straight_part`` -> :class:`StraightPart`).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import shapely

from maneuvers import Road, VehicleParams, footprint_corners
from maneuvers import Trajectory as ManeuverTrajectory
from ssti_plan.behaviors.turnaround_moves import RoadFrame
from ssti_plan.messages import EgoState

TURN_REGION_MARGIN_M = 0.5
"""``turn_region``'s default growth of the lane polygons [m]: the lane markings are not
walls (the simulator's road check allows 0.75 m, ``sim.road.drivable_region``); 0.25 m
of that is left to the controller's tracking error."""
REGION_TOLERANCE_M2 = 1e-4
"""A footprint or strip counts as inside the region when less than this lies outside [m^2]
(floating point at a shared edge)."""
REGION_POSES_PER_STEP = 4
"""Footprint poses per trajectory interval in the region check (linear in x, y, yaw)."""
STRIP_M = 0.1
"""The length of the road-frame strips that measure the straight part of the road [m]."""
JOIN_MAX_GAP_M = 15.0
"""``lanes_region``: centrelines further apart than this are not joined [m] (a turn spans
at most a few lanes)."""
JOIN_STEP_M = 1.0
"""``lanes_region``: the spacing of the samples joined to the neighbouring centreline [m]."""
START_SLACK_M = 0.3
"""``with_margin``: the ground this close to the car's footprint where it stands is usable
without the margin [m] (the turn starts where the car is)."""


class LaneAreas(Protocol):
    """What ``turn_region`` reads of a map: ``rndf.geometry.NetworkGeometry`` (from
    ``network_geometry(net, default_lane_width_m)``) has both."""

    def polygon(self, lane_id: Hashable) -> shapely.Geometry: ...

    def centerline(self, lane_id: Hashable) -> np.ndarray: ...


def _between(a: np.ndarray, b: np.ndarray, max_gap_m: float) -> shapely.Geometry | None:
    """The ground between centrelines ``a`` and ``b`` (N x 2 [m]) where ``b`` runs alongside
    ``a``: quads between ``a``'s samples (every ``JOIN_STEP_M``) and their projections on
    ``b``, where the projection is inside ``b`` and at most ``max_gap_m`` away."""
    if len(a) < 2 or len(b) < 2:
        return None
    la, lb = shapely.LineString(a), shapely.LineString(b)
    n = max(int(math.ceil(la.length / JOIN_STEP_M)), 1) + 1
    pa = shapely.line_interpolate_point(la, np.linspace(0.0, la.length, n))
    d = shapely.line_locate_point(lb, pa)
    xy = shapely.get_coordinates(pa)
    proj = shapely.get_coordinates(shapely.line_interpolate_point(lb, d))
    ok = (np.hypot(*(proj - xy).T) <= max_gap_m) & (d > 1e-6) & (d < lb.length - 1e-6)
    k = np.flatnonzero(ok[:-1] & ok[1:])
    if not len(k):
        return None
    rings = np.stack([xy[k], xy[k + 1], proj[k + 1], proj[k], xy[k]], axis=1)
    return shapely.union_all(shapely.make_valid(shapely.polygons(rings)))


def lanes_region(polygons: Sequence[shapely.Geometry], centerlines: Sequence[np.ndarray] = (),
                 margin_m: float = TURN_REGION_MARGIN_M, max_gap_m: float = JOIN_MAX_GAP_M
                 ) -> shapely.Geometry:
    """The drivable area of a few lanes (map frame): the union of their ``polygons``, the
    ground between every pair of ``centerlines`` (N x 2 [m] each; RNDF lanes of one road
    can lie further apart than their widths), grown by ``margin_m`` [m]."""
    if margin_m < 0 or not math.isfinite(margin_m):
        raise ValueError(f"lanes_region: margin_m must be finite and >= 0, got {margin_m}")
    parts = [p for p in polygons if not p.is_empty]
    lines = [np.asarray(c, dtype=float) for c in centerlines]
    for i in range(len(lines)):
        for j in range(len(lines)):
            if i != j:
                q = _between(lines[i], lines[j], max_gap_m)
                if q is not None:
                    parts.append(q)
    if not parts:
        raise ValueError("lanes_region: no lane polygon")
    return shapely.union_all(parts).buffer(margin_m)


def turn_region(geometry: LaneAreas, lane_ids: Sequence[Hashable],
                margin_m: float = TURN_REGION_MARGIN_M) -> shapely.Geometry:
    """The region to pass to ``TurnaroundBehavior.plan(..., region=...)``: the lanes the
    turn rectangle spans (the ego's lane and every opposing lane of its segment, and any
    lane between them), their polygons and the ground between their centrelines, grown by
    ``margin_m`` [m] (``lanes_region``). ``geometry``: the map's ``NetworkGeometry``."""
    ids = list(lane_ids)
    if not ids:
        raise ValueError("turn_region: no lane ids")
    return lanes_region([geometry.polygon(i) for i in ids],
                        [geometry.centerline(i) for i in ids], margin_m)


@dataclass(frozen=True)
class RegionMiss:
    """Where a plan's swept footprint leaves the region: ``area_m2`` outside, the outside
    part's centroid (``x_m``, ``y_m``, map frame) and the first sample time outside."""

    area_m2: float
    x_m: float
    y_m: float
    t_s: float

    def describe(self) -> str:
        return (f"the footprint leaves the drivable region by {self.area_m2:.2f} m2 near "
                f"({self.x_m:.1f}, {self.y_m:.1f}) at t {self.t_s:.1f} s")


def _centroid(g: shapely.Geometry) -> tuple[float, float]:
    c = g.centroid
    return float(c.x), float(c.y)


def map_footprints(tr: ManeuverTrajectory, frame: RoadFrame, vehicle: VehicleParams,
                   per_step: int = REGION_POSES_PER_STEP) -> tuple[np.ndarray, np.ndarray]:
    """(polygons, times [s]): the car's oriented box at ``per_step`` poses per interval of the
    road-frame trajectory ``tr`` (linear in x, y and unwrapped yaw), in the map frame."""
    n = len(tr.t_s)
    yaw = np.unwrap(np.asarray(tr.yaw_rad))
    if n > 1:
        f = np.arange(per_step) / per_step

        def lerp(a: np.ndarray) -> np.ndarray:
            a = np.asarray(a, dtype=float)
            return np.concatenate([(a[:-1, None] + f * np.diff(a)[:, None]).ravel(), a[-1:]])

        x, y, w, t = lerp(tr.x_m), lerp(tr.y_m), lerp(yaw), lerp(tr.t_s)
    else:
        x, y, w, t = (np.asarray(v, dtype=float) for v in (tr.x_m, tr.y_m, yaw, tr.t_s))
    mx, my = frame.to_map(x, y)
    c = footprint_corners(mx, my, w + frame.yaw_rad, vehicle)
    return shapely.polygons(np.concatenate([c, c[:, :1]], axis=1)), t


def footprint_outside(tr: ManeuverTrajectory, frame: RoadFrame, vehicle: VehicleParams,
                      region: shapely.Geometry) -> RegionMiss | None:
    """Where the swept footprint of ``tr`` (road frame) leaves ``region`` (map frame,
    prepared by the caller); None when it stays inside."""
    polys, t = map_footprints(tr, frame, vehicle)
    inside = shapely.covers(region, polys)
    if bool(np.all(inside)):
        return None
    idx = np.flatnonzero(~inside)
    out = shapely.difference(shapely.union_all(polys[idx]), region)
    if out.is_empty or out.area < REGION_TOLERANCE_M2:
        return None
    each = shapely.area(shapely.difference(polys[idx], region))
    sel = np.flatnonzero(each >= 0.1 * REGION_TOLERANCE_M2)
    first = idx[sel[0]] if len(sel) else idx[int(np.argmax(each))]
    x, y = _centroid(out)
    return RegionMiss(float(out.area), x, y, float(t[first]))


@dataclass(frozen=True)
class StraightPart:
    """The part of the rectangle that lies inside the region, where a turn planned in the
    rectangle stays on the road: road-frame ``x_min_m..x_max_m`` [m], a run of strips of
    ``STRIP_M`` (full width) inside the region, the one around the car, or when the
    rectangle leaves the region beside the car itself (``beside_xy``, map frame) the
    nearest one long enough for the car's diagonal, reached by a straight move (empty,
    ``x_min_m == x_max_m``, when there is none). ``behind_xy`` / ``ahead_xy``: where the
    rectangle leaves the region just behind / ahead of that part (map frame; None where it
    does not)."""

    x_min_m: float
    x_max_m: float
    behind_xy: tuple[float, float] | None
    ahead_xy: tuple[float, float] | None
    beside_xy: tuple[float, float] | None = None

    @property
    def empty(self) -> bool:
        return self.x_max_m <= self.x_min_m

    @property
    def at_car(self) -> bool:
        """The car stands in the part (the turn may start where it stands)."""
        return self.beside_xy is None and not self.empty

    def describe(self, road: Road) -> str:
        def at(x: float, xy: tuple[float, float]) -> str:
            return (f"{abs(x):.1f} m {'behind' if x < 0 else 'ahead of'} the rear axle, near "
                    f"({xy[0]:.1f}, {xy[1]:.1f})")

        where = []
        if self.beside_xy is not None:
            where.append(f"beside the car itself, near ({self.beside_xy[0]:.1f}, "
                         f"{self.beside_xy[1]:.1f})")
        for x, xy in ((self.x_min_m, self.behind_xy), (self.x_max_m, self.ahead_xy)):
            if xy is not None and not self.empty and xy != self.beside_xy:
                where.append(at(x, xy))
        text = (f"the {road.width_m:.1f} m wide turn rectangle leaves the drivable region "
                + (" and ".join(where) if where else "nowhere"))
        if self.empty:
            text += "; no part of it along the road inside the region holds the car's diagonal"
        elif self.beside_xy is not None:
            text += f"; the nearest part inside it is x {self.x_min_m:.1f}..{self.x_max_m:.1f} m"
        return text


GROWN_M = 1e-3
"""``grown_region``'s growth [m]: a 0.1 m strip inside it leaves the region by less than
about ``REGION_TOLERANCE_M2``."""


def grown_region(region: shapely.Geometry) -> shapely.Geometry:
    """``region`` grown by ``GROWN_M``, prepared (for ``straight_part``'s ``grown``)."""
    out = region.buffer(GROWN_M)
    shapely.prepare(out)
    return out


def straight_part(road: Road, frame: RoadFrame, vehicle: VehicleParams,
                  region: shapely.Geometry, x_lo_m: float, x_hi_m: float,
                  margin_m: float = 0.0, grown: shapely.Geometry | None = None
                  ) -> StraightPart:
    """How far behind and ahead of the car the rectangle (kerb to kerb, between ``x_lo_m``
    and ``x_hi_m``) stays inside ``region`` (map frame, prepared by the caller): the road is
    straight enough there for a turn planned in the rectangle to stay on it. Where the
    rectangle leaves the region beside the car, the nearest run of strips inside it at least
    the car's diagonal (with ``margin_m`` on every side) long. ``grown``: ``region`` grown by
    ``GROWN_M`` and prepared (``grown_region``): a strip inside it counts as inside (faster
    than measuring the area each strip leaves ``region`` by)."""
    n = max(int(math.ceil((x_hi_m - x_lo_m) / STRIP_M - 1e-9)), 1)
    e = np.linspace(x_lo_m, x_hi_m, n + 1)
    x0, x1 = e[:-1], e[1:]
    rx = np.stack([x0, x1, x1, x0, x0], axis=1)
    ry = np.broadcast_to(np.array([0.0, 0.0, road.width_m, road.width_m, 0.0]), rx.shape)
    mx, my = frame.to_map(rx, ry)
    strips = shapely.polygons(np.stack([mx, my], axis=-1))
    ok = shapely.covers(region if grown is None else grown, strips)
    if grown is None and not np.all(ok):
        bad = np.flatnonzero(~ok)
        ok[bad] = shapely.area(shapely.difference(strips[bad], region)) < REGION_TOLERANCE_M2

    def leaves(k: int) -> tuple[float, float] | None:
        return _centroid(shapely.difference(strips[k], region)) if 0 <= k < n else None

    car_lo, car_hi = -vehicle.rear_overhang_m, vehicle.front_length_m
    where = np.flatnonzero((x1 > car_lo) & (x0 < car_hi))
    if np.all(ok[where]):
        i0, i1 = int(where[0]), int(where[-1])
        while i0 > 0 and ok[i0 - 1]:
            i0 -= 1
        while i1 < n - 1 and ok[i1 + 1]:
            i1 += 1
        return StraightPart(float(e[i0]), float(e[i1 + 1]), leaves(i0 - 1), leaves(i1 + 1))
    beside = leaves(int(where[~ok[where]][0]))
    # the runs of strips inside the region, the nearest one that holds the diagonal
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    need = math.hypot(vehicle.length_m + 2 * margin_m, vehicle.width_m + 2 * margin_m)
    runs = [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)
            if e[b + 1] - e[a] >= need]
    if not runs:
        return StraightPart(0.0, 0.0, None, None, beside)
    a, b = min(runs, key=lambda r: max(e[r[0]] - car_hi, car_lo - e[r[1] + 1], 0.0))
    return StraightPart(float(e[a]), float(e[b + 1]), leaves(a - 1), leaves(b + 1), beside)


def with_margin(region: shapely.Geometry, margin_m: float, ego: EgoState,
                vehicle: VehicleParams) -> shapely.Geometry:
    """``region`` shrunk by ``margin_m`` [m], plus the part of it within ``START_SLACK_M`` of
    the car's footprint where it stands (a car parked near the edge may still turn from
    there, with less margin where it starts)."""
    c = footprint_corners(np.array([ego.x_m]), np.array([ego.y_m]), np.array([ego.yaw_rad]),
                          vehicle)
    near = shapely.Polygon(c[0]).buffer(START_SLACK_M).intersection(region)
    out = shapely.union_all([region.buffer(-margin_m), near])
    shapely.prepare(out)
    return out


def lane_paths_region(lanes: Sequence[tuple[np.ndarray, float]],
                      margin_m: float = TURN_REGION_MARGIN_M) -> shapely.Geometry:
    """The drivable area of a few lanes given as (smooth centreline N x 2 [m], width [m]):
    each centreline buffered by half its width (flat ends), the ground between the
    centrelines, grown by ``margin_m`` (``lanes_region``). With the corner-filleted lane
    paths the car drives (``DrivePlanner.lane_path``) this is the road the simulator checks
    (its outer edge in a bend follows the fillet, inside the polygon of the raw
    waypoints)."""
    if not lanes:
        raise ValueError("lane_paths_region: no lanes")
    polys, lines = [], []
    for xy, width in lanes:
        xy = np.asarray(xy, dtype=float)
        if len(xy) < 2 or not width > 0:
            continue
        polys.append(shapely.LineString(xy).buffer(0.5 * width, cap_style="flat"))
        lines.append(xy)
    return lanes_region(polys, lines, margin_m)
