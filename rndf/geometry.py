"""Derived lane geometry in the local metric frame: centrelines, headings, stations, lengths,
lane polygons, and which lanes of a segment run the same way (and in which left/right order).

Everything is computed once per network in a few vectorised numpy/shapely calls
(:class:`NetworkGeometry`, cached on the network by :func:`network_geometry`). Conventions: x east,
y north [m]; headings [rad] counter-clockwise from +x in (-pi, pi]; a lateral offset is positive
to the *left* of the direction of travel.

Heading at a waypoint: the direction of the bisector of the incoming and outgoing segments (the
outgoing segment at the first waypoint, the incoming one at the last); zero-length segments
(repeated points) take the direction of the nearest non-degenerate segment of the lane.

Lane polygon: the centreline buffered by half the lane width with flat end caps and round joins.
The width is the file's ``lane_width`` (feet, converted to metres) or ``default_lane_width_m``
when the file gives none (or 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely

from rndf._gc import gc_paused
from rndf.frame import LocalFrame, looks_local_xy
from rndf.ids import LaneId, SegmentId
from rndf.model import Lane, RoadNetwork

__all__ = [
    "LaneGeometry",
    "LaneNeighbors",
    "LocalFrame",
    "NetworkGeometry",
    "PolylineProjection",
    "looks_local_xy",
    "project_to_polyline",
]

#: a same-direction lane further away than this many lane widths is not "adjacent"
ADJACENT_WIDTHS = 2.5
#: |mean cos(angle)| below this: lanes neither clearly same-direction nor opposing
DIRECTION_THRESHOLD = 0.3
@dataclass(frozen=True)
class PolylineProjection:
    """Points projected onto a polyline (arrays of length = number of points).

    station_m: arc length along the polyline of the closest point [m].
    lateral_m: signed offset of each point from the polyline [m], positive to the left.
    distance_m: unsigned distance to the closest point [m].
    segment: index of the polyline segment holding the closest point.
    heading_rad: direction of that segment [rad].
    interior: True where the closest point is not one of the polyline's two end points (the
        point lies "beside" the polyline rather than beyond one of its ends).
    """

    station_m: np.ndarray
    lateral_m: np.ndarray
    distance_m: np.ndarray
    segment: np.ndarray
    heading_rad: np.ndarray
    interior: np.ndarray


def project_to_polyline(points_m: np.ndarray, polyline_m: np.ndarray,
                        chunk: int = 4096) -> PolylineProjection:
    """Project points (K x 2) [m] onto a polyline (N x 2, N >= 2) [m], vectorised.

    Brute force over all segments (K x (N-1) work, in chunks of ``chunk`` points), which is
    exact and fast for lane-sized polylines.
    """
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    line = np.asarray(polyline_m, dtype=float)
    if line.ndim != 2 or line.shape[0] < 2:
        raise ValueError("polyline needs at least two points")
    a = line[:-1]
    d = line[1:] - a
    seg_len2 = np.einsum("ij,ij->i", d, d)
    seg_len = np.sqrt(seg_len2)
    stations = np.concatenate(([0.0], np.cumsum(seg_len)))
    safe = np.where(seg_len2 > 0, seg_len2, 1.0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    out_s, out_l, out_d, out_k, out_i = [], [], [], [], []
    last = a.shape[0] - 1
    for lo in range(0, pts.shape[0], chunk):
        p = pts[lo : lo + chunk]
        rel = p[:, None, :] - a[None, :, :]                       # K x S x 2
        t = np.clip(np.einsum("ksj,sj->ks", rel, d) / safe, 0.0, 1.0)
        t = np.where(seg_len2 > 0, t, 0.0)
        foot = a[None, :, :] + t[:, :, None] * d[None, :, :]
        diff = p[:, None, :] - foot
        dist2 = np.einsum("ksj,ksj->ks", diff, diff)
        k = np.argmin(dist2, axis=1)
        rows = np.arange(p.shape[0])
        tk = t[rows, k]
        dk = d[k]
        rk = rel[rows, k]
        cross = dk[:, 0] * rk[:, 1] - dk[:, 1] * rk[:, 0]
        dist = np.sqrt(dist2[rows, k])
        sign = np.where(cross >= 0, 1.0, -1.0)
        out_s.append(stations[k] + tk * seg_len[k])
        out_l.append(sign * dist)
        out_d.append(dist)
        out_k.append(k)
        out_i.append(~(((k == 0) & (tk <= 0.0)) | ((k == last) & (tk >= 1.0))))
    if not out_s:
        empty = np.zeros(0)
        return PolylineProjection(empty, empty, empty, np.zeros(0, dtype=int), empty,
                                  np.zeros(0, dtype=bool))
    k_all = np.concatenate(out_k)
    return PolylineProjection(
        station_m=np.concatenate(out_s),
        lateral_m=np.concatenate(out_l),
        distance_m=np.concatenate(out_d),
        segment=k_all,
        heading_rad=heading[k_all],
        interior=np.concatenate(out_i),
    )


@dataclass(frozen=True)
class LaneGeometry:
    """The geometry of one lane (arrays are read-only).

    centerline_m: waypoint positions, N x 2 [m].
    headings_rad: heading at each waypoint [rad].
    stations_m: arc length from the first waypoint to each waypoint [m].
    length_m: total centreline length [m].
    width_m: the width used for the polygon [m]; width_from_file tells whether the file gave it.
    polygon: the lane area (shapely Polygon).
    """

    lane_id: LaneId
    centerline_m: np.ndarray
    headings_rad: np.ndarray
    stations_m: np.ndarray
    length_m: float
    width_m: float
    width_from_file: bool
    polygon: shapely.Polygon

    @property
    def linestring(self) -> shapely.LineString:
        """The centreline as a shapely LineString (a point for a one-waypoint lane)."""
        if self.centerline_m.shape[0] < 2:
            return shapely.LineString(np.vstack([self.centerline_m, self.centerline_m]))
        return shapely.LineString(self.centerline_m)


@dataclass(frozen=True)
class LaneNeighbors:
    """Other lanes of the same segment as seen from ``lane_id``, derived from geometry.

    left / right: the adjacent same-direction lane on that side (None when there is none within
        ``ADJACENT_WIDTHS`` lane widths).
    same_direction_left / same_direction_right: all same-direction lanes on that side,
        nearest first.
    opposing: lanes running the other way, nearest first.
    undetermined: lanes whose direction could not be classified (crossing or degenerate).
    offsets_m: signed lateral offset [m] (left positive) of each other lane: the mean offset of
        sampled waypoints of each lane from the other's centreline, both views merged so that
        the relation is antisymmetric for same-direction lanes (symmetric for opposing ones).
    left / right links are mutual: ``neighbors(A).left == B`` exactly when
    ``neighbors(B).right == A``.
    """

    lane_id: LaneId
    left: LaneId | None
    right: LaneId | None
    same_direction_left: tuple[LaneId, ...]
    same_direction_right: tuple[LaneId, ...]
    opposing: tuple[LaneId, ...]
    undetermined: tuple[LaneId, ...]
    offsets_m: dict[LaneId, float]

    @property
    def same_direction(self) -> tuple[LaneId, ...]:
        """All same-direction lanes, left ones then right ones, nearest first on each side."""
        return self.same_direction_left + self.same_direction_right


#: waypoints sampled per lane when comparing two lanes' directions and offsets
RELATION_SAMPLES = 24
#: upper bound on the elements of one batched sample x vertex distance array
BATCH_ELEMENTS = 2_000_000


@lru_cache(maxsize=1024)
def _samples(n: int) -> np.ndarray:
    """Up to RELATION_SAMPLES waypoint indices spread evenly over a lane of n waypoints."""
    idx = np.arange(n) if n <= RELATION_SAMPLES else np.unique(
        np.linspace(0, n - 1, RELATION_SAMPLES).round().astype(np.intp))
    return _readonly(idx)   # cached and shared: never written


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _bucket(n: int) -> int:
    """The next power of two >= n (batch padding size)."""
    return 1 << max(int(n) - 1, 0).bit_length()


def _batch_pair_means(groups: list[list[LaneGeometry]]) -> tuple[np.ndarray, np.ndarray]:
    """Pair statistics for a batch of segments with the same number of lanes L.

    For every segment b and every ordered lane pair (i, j): the mean cosine of the heading
    difference between i's sampled waypoints and j's closest polyline segment, and the mean
    signed lateral offset [m] of those samples in j's frame; samples whose closest point lies
    strictly inside j are used when there are any. Arrays are padded to common sizes (vertices
    at infinity never win a nearest-vertex search; padded samples get zero weight) so the whole
    batch is a handful of numpy calls. Returns (cos_m, lat_m), each B x L x L, indexed
    [b, i (samples), j (target lane)].
    """
    n_b = len(groups)
    n_l = len(groups[0])
    ks = [[_samples(g.centerline_m.shape[0]) for g in grp] for grp in groups]
    k_max = max(sum(x.shape[0] for x in row) for row in ks)
    if n_b == 1:
        # one segment: lanes packed one after the other
        starts = np.concatenate(([0], np.cumsum([g.centerline_m.shape[0] for g in groups[0]])))
        width = 0
    else:
        # several segments: every lane padded to the longest lane of the batch, so lane li is
        # the same vertex range [li * width, (li + 1) * width) in every segment
        width = max(g.centerline_m.shape[0] for grp in groups for g in grp)
        starts = np.arange(n_l + 1) * width
    v_max = int(starts[-1])
    p = np.zeros((n_b, k_max, 2))
    h = np.zeros((n_b, k_max))
    own = np.full((n_b, k_max), -1, dtype=np.intp)
    v = np.full((n_b, v_max, 2), np.inf)
    first = np.zeros((n_b, n_l), dtype=np.intp)
    last = np.zeros((n_b, n_l), dtype=np.intp)
    for b, grp in enumerate(groups):
        ko = 0
        for li, g in enumerate(grp):
            idx = ks[b][li]
            c = g.centerline_m
            p[b, ko : ko + idx.shape[0]] = c[idx]
            h[b, ko : ko + idx.shape[0]] = g.headings_rad[idx]
            own[b, ko : ko + idx.shape[0]] = li
            ko += idx.shape[0]
            vo = int(starts[li])
            v[b, vo : vo + c.shape[0]] = c
            first[b, li] = vo
            last[b, li] = vo + c.shape[0] - 1
    # contiguous coordinate planes and in-place squares: 3x faster than strided broadcasting
    px, py = np.ascontiguousarray(p[..., 0]), np.ascontiguousarray(p[..., 1])
    vx, vy = np.ascontiguousarray(v[..., 0]), np.ascontiguousarray(v[..., 1])
    with np.errstate(invalid="ignore", over="ignore"):
        d2 = px[:, :, None] - vx[:, None, :]                            # B x K x V
        d2 *= d2
        dy = py[:, :, None] - vy[:, None, :]
        dy *= dy
        d2 += dy
    near = np.empty((n_b, k_max, n_l), dtype=np.intp)
    for li in range(n_l):
        f, g = int(starts[li]), int(starts[li + 1])
        near[:, :, li] = f + d2[:, :, f:g].argmin(axis=2)     # padding (inf) never wins
    lo = first[:, None, :]
    hi = last[:, None, :] - 1
    s0 = np.clip(np.stack([near - 1, near]), lo, hi)                    # 2 x B x K x L
    base = (np.arange(n_b) * v_max)[None, :, None, None]
    vf = v.reshape(-1, 2)
    a = vf[s0 + base]
    d = vf[s0 + 1 + base] - a
    rel = p[None, :, :, None, :] - a
    l2 = d[..., 0] ** 2 + d[..., 1] ** 2
    t = np.clip((rel[..., 0] * d[..., 0] + rel[..., 1] * d[..., 1]) / np.where(l2 > 0, l2, 1.0),
                0.0, 1.0)
    ex = rel[..., 0] - t * d[..., 0]
    ey = rel[..., 1] - t * d[..., 1]
    dd = ex * ex + ey * ey
    second = dd[1] < dd[0]                                              # B x K x L
    pick = lambda x: np.where(second, x[1], x[0])  # noqa: E731 - local selector
    best_s, best_t, best_d2, l2b = pick(s0), pick(t), pick(dd), pick(l2)
    dbx, dby = pick(d[..., 0]), pick(d[..., 1])
    rbx, rby = pick(rel[..., 0]), pick(rel[..., 1])
    lateral = np.where(dbx * rby - dby * rbx >= 0, 1.0, -1.0) * np.sqrt(best_d2)
    seg_len = np.sqrt(l2b)
    cos = (np.cos(h)[..., None] * dbx + np.sin(h)[..., None] * dby) / np.where(
        seg_len > 0, seg_len, np.inf)
    interior = ~(((best_s == lo) & (best_t <= 0.0)) | ((best_s == hi) & (best_t >= 1.0)))
    onehot = (own[..., None] == np.arange(n_l)).astype(float)           # B x K x L(owner)
    w = interior * onehot.any(axis=2)[..., None]                        # padded rows: 0
    n_int = np.einsum("bka,bkc->bac", onehot, w)
    n_all = onehot.sum(axis=1)[:, :, None]
    use = n_int > 0
    wsum = lambda x: np.einsum("bka,bkc->bac", onehot, x)  # noqa: E731
    den = np.where(use, n_int, np.maximum(n_all, 1.0))
    cos_m = np.where(use, wsum(w * cos), wsum(cos)) / den
    lat_m = np.where(use, wsum(w * lateral), wsum(lateral)) / den
    return cos_m, lat_m


class NetworkGeometry:
    """Lane geometry of a whole network, computed once in vectorised passes.

    Use :func:`network_geometry` (cached) rather than constructing this directly.
    """

    def __init__(self, net: RoadNetwork, default_lane_width_m: float = 3.66) -> None:
        if not (default_lane_width_m > 0 and np.isfinite(default_lane_width_m)):
            raise ValueError(f"default_lane_width_m must be > 0, got {default_lane_width_m}")
        self.net = net
        self.default_lane_width_m = float(default_lane_width_m)
        lanes = list(net.lanes())
        self._lanes: dict[LaneId, LaneGeometry] = {}
        self._neighbors: dict[LaneId, LaneNeighbors] = {}
        if lanes:
            self._compute_lanes(lanes)
        dirs, offs = self._pair_statistics(lanes)
        for seg in net.segments:
            self._classify(seg.id, [la.id for la in seg.lanes], dirs, offs)

    # ---- construction --------------------------------------------------------------------
    def _compute_lanes(self, lanes: list[Lane]) -> None:
        counts = np.fromiter((len(la.waypoints) for la in lanes), dtype=np.intp, count=len(lanes))
        total = int(counts.sum())
        xy = np.fromiter(
            (c for la in lanes for w in la.waypoints for c in (w.x_m, w.y_m)),
            dtype=float, count=2 * total,
        ).reshape(total, 2)
        starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
        ends = starts + counts
        # segment vectors, with the cross-lane ones masked out
        d = np.diff(xy, axis=0)
        seg_len = np.hypot(d[:, 0], d[:, 1]) if total > 1 else np.zeros(0)
        valid = np.ones(max(total - 1, 0), dtype=bool)
        valid[(ends[:-1] - 1)] = False
        seg_len = np.where(valid, seg_len, 0.0)
        csum = np.concatenate(([0.0], np.cumsum(seg_len)))
        stations = csum - np.repeat(csum[starts], counts)
        lengths = csum[ends - 1] - csum[starts]
        # unit directions (zero-length segments fixed per lane below)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = d / seg_len[:, None] if total > 1 else np.zeros((0, 2))
        degenerate = ~(seg_len > 0) & valid
        if degenerate.any():
            for li in np.unique(np.searchsorted(ends, np.nonzero(degenerate)[0], side="right")):
                s, e = int(starts[li]), int(ends[li]) - 1   # segments s .. e-1
                good = np.nonzero(seg_len[s:e] > 0)[0]
                if good.size == 0:
                    u[s:e] = (1.0, 0.0)
                    continue
                idx = np.arange(e - s)
                nearest = good[np.abs(idx[:, None] - good[None, :]).argmin(axis=1)]
                u[s:e] = u[s + nearest]
        # heading per waypoint: bisector of incoming and outgoing directions
        incoming = np.zeros_like(xy)
        outgoing = np.zeros_like(xy)
        if total > 1:
            outgoing[:-1] = u
            incoming[1:] = u
        first = starts
        last = ends - 1
        incoming[first] = 0.0
        outgoing[last] = 0.0
        s = incoming + outgoing
        norm = np.hypot(s[:, 0], s[:, 1])
        flip = norm < 1e-9          # reversal (or single point): fall back to outgoing/incoming
        s[flip] = np.where((np.hypot(outgoing[flip, 0], outgoing[flip, 1]) > 0)[:, None],
                           outgoing[flip], incoming[flip])
        single = counts == 1
        s[first[single]] = (1.0, 0.0)
        headings = np.arctan2(s[:, 1], s[:, 0])
        widths = np.array([la.width_m if la.width_m else self.default_lane_width_m
                           for la in lanes])
        # polygons: one vectorised buffer call over all lanes
        lines = np.empty(len(lanes), dtype=object)
        multi = ~single
        if multi.any():
            mask_pts = np.repeat(multi, counts)
            line_idx = np.repeat(np.arange(int(multi.sum())), counts[multi])
            lines[multi] = shapely.linestrings(xy[mask_pts], indices=line_idx)
        if single.any():
            lines[single] = shapely.points(xy[first[single]])
        self._lines = dict(zip((la.id for la in lanes), lines, strict=True))
        polys = shapely.buffer(lines, widths / 2.0, cap_style="flat", join_style="round",
                               quad_segs=4)
        for i, la in enumerate(lanes):
            sl = slice(int(starts[i]), int(ends[i]))
            self._lanes[la.id] = LaneGeometry(
                lane_id=la.id,
                centerline_m=_readonly(xy[sl].copy()),
                headings_rad=_readonly(headings[sl].copy()),
                stations_m=_readonly(stations[sl].copy()),
                length_m=float(lengths[i]),
                width_m=float(widths[i]),
                width_from_file=bool(la.width_m),
                polygon=polys[i],
            )

    def _pair_statistics(self, lanes: list[Lane]):
        """Direction agreement and lateral offset of every ordered pair of lanes sharing a
        segment.

        Returns (dirs, offs): dirs[(A, B)] is the mean cosine of the heading difference between
        A's sampled waypoints and B's centreline at their closest points (averaged with B's view
        of A); offs[(A, B)] is the mean signed lateral offset [m] of B's sampled waypoints in
        A's frame (left positive). Only samples beside the other lane (not beyond its ends) are
        used when there are any.
        """
        by_seg: dict[SegmentId, list[LaneId]] = {}
        for la in lanes:
            if self._lanes[la.id].centerline_m.shape[0] >= 2:
                by_seg.setdefault(la.id.segment, []).append(la.id)
        dirs: dict[tuple[LaneId, LaneId], float] = {}
        offs: dict[tuple[LaneId, LaneId], float] = {}
        # batch segments of equal lane count and similar size (padding at most doubles them)
        buckets: dict[tuple[int, int, int], list[list[LaneId]]] = {}
        for ids in by_seg.values():
            if len(ids) < 2:
                continue
            nw = max(self._lanes[lid].centerline_m.shape[0] for lid in ids)
            nk = sum(_samples(self._lanes[lid].centerline_m.shape[0]).shape[0] for lid in ids)
            key = (len(ids), _bucket(nw), _bucket(nk)) if len(ids) == 2 else (len(ids), -1, -1)
            buckets.setdefault(key, []).append(ids)
        for (_, w_pad, _), segs in buckets.items():
            # two-lane segments are batched (B x K x 2W work bounded); segments with more lanes
            # go one by one, packed without padding
            per = 1 if w_pad < 0 else max(1, BATCH_ELEMENTS // (w_pad * 2 * RELATION_SAMPLES * 2))
            for lo in range(0, len(segs), per):
                chunk = segs[lo : lo + per]
                cos_m, lat_m = _batch_pair_means([[self._lanes[x] for x in ids] for ids in chunk])
                for b, ids in enumerate(chunk):
                    for i, src in enumerate(ids):
                        for j, dst in enumerate(ids):
                            if i == j:
                                continue
                            # direction agreement, averaged over both views
                            dirs[(src, dst)] = float(0.5 * (cos_m[b, i, j] + cos_m[b, j, i]))
                            # src's samples on dst's centreline: src's offset seen from dst
                            offs[(dst, src)] = float(lat_m[b, i, j])
        return dirs, offs

    def _classify(self, sid: SegmentId, lane_ids: list[LaneId], dirs, offs) -> None:
        """Sort each lane's segment mates into left/right same-direction and opposing lanes.

        The relations are consistent by construction: the two views of a pair are merged into
        one signed offset (B left of A <=> A right of B for same-direction lanes; opposing lanes
        are on the same side of each other), and ``left``/``right`` links are kept only when
        mutual (A.left == B exactly when B.right == A).
        """
        rows: dict[LaneId, tuple[list, list, list, list, dict]] = {}
        for lid in lane_ids:
            left: list[tuple[float, LaneId]] = []
            right: list[tuple[float, LaneId]] = []
            opposing: list[tuple[float, LaneId]] = []
            undetermined: list[LaneId] = []
            offsets: dict[LaneId, float] = {}
            for other in lane_ids:
                if other == lid:
                    continue
                c = dirs.get((lid, other))
                if c is None or abs(c) < DIRECTION_THRESHOLD:
                    undetermined.append(other)
                    continue
                mine, theirs = offs[(lid, other)], offs[(other, lid)]
                off = 0.5 * (mine - theirs) if c >= 0 else 0.5 * (mine + theirs)
                offsets[other] = off
                if c < 0:
                    opposing.append((abs(off), other))
                elif off > 0:
                    left.append((off, other))
                else:
                    right.append((-off, other))
            left.sort()
            right.sort()
            opposing.sort()
            rows[lid] = (left, right, opposing, undetermined, offsets)
        near_left = {lid: self._adjacent(lid, r[0]) for lid, r in rows.items()}
        near_right = {lid: self._adjacent(lid, r[1]) for lid, r in rows.items()}
        for lid, (left, right, opposing, undetermined, offsets) in rows.items():
            lft, rgt = near_left[lid], near_right[lid]
            self._neighbors[lid] = LaneNeighbors(
                lane_id=lid,
                left=lft if lft is not None and near_right[lft] == lid else None,
                right=rgt if rgt is not None and near_left[rgt] == lid else None,
                same_direction_left=tuple(x for _, x in left),
                same_direction_right=tuple(x for _, x in right),
                opposing=tuple(x for _, x in opposing),
                undetermined=tuple(undetermined),
                offsets_m=offsets,
            )

    def _adjacent(self, lid: LaneId, side: list[tuple[float, LaneId]]) -> LaneId | None:
        """The nearest lane on one side if it is within ADJACENT_WIDTHS lane widths."""
        if not side:
            return None
        dist, other = side[0]
        limit = ADJACENT_WIDTHS * max(self._lanes[lid].width_m, self._lanes[other].width_m)
        return other if dist <= limit else None

    # ---- queries -------------------------------------------------------------------------
    def lane(self, lane_id: LaneId) -> LaneGeometry:
        """The geometry of lane ``lane_id`` (KeyError when absent)."""
        try:
            return self._lanes[lane_id]
        except KeyError:
            raise KeyError(f"no lane {lane_id} in RNDF {self.net.name!r}") from None

    def centerline(self, lane_id: LaneId) -> np.ndarray:
        """Waypoint positions of the lane, N x 2 [m] (read-only)."""
        return self.lane(lane_id).centerline_m

    def headings_rad(self, lane_id: LaneId) -> np.ndarray:
        """Heading at each waypoint [rad]."""
        return self.lane(lane_id).headings_rad

    def length_m(self, lane_id: LaneId) -> float:
        """Centreline length [m]."""
        return self.lane(lane_id).length_m

    def polygon(self, lane_id: LaneId) -> shapely.Polygon:
        """The lane area."""
        return self.lane(lane_id).polygon

    def neighbors(self, lane_id: LaneId) -> LaneNeighbors:
        """Same-direction (left/right order) and opposing lanes of the lane's segment."""
        try:
            return self._neighbors[lane_id]
        except KeyError:
            raise KeyError(f"no lane {lane_id} in RNDF {self.net.name!r}") from None

    def lanes(self) -> list[LaneGeometry]:
        """All lane geometries, in file order."""
        return list(self._lanes.values())

    def zone_polygon(self, zone_id: int) -> shapely.Polygon:
        """The zone's perimeter polygon [m] (empty when the zone has fewer than 3 points)."""
        pts = self.net.zone(zone_id).perimeter.points
        if len(pts) < 3:
            return shapely.Polygon()
        return shapely.Polygon([(p.x_m, p.y_m) for p in pts])

    def bounds_m(self) -> tuple[float, float, float, float]:
        """(min_x, min_y, max_x, max_y) of all points [m]."""
        xy = np.array([(p.x_m, p.y_m) for p in self.net.all_points()])
        if xy.size == 0:
            return (0.0, 0.0, 0.0, 0.0)
        return (float(xy[:, 0].min()), float(xy[:, 1].min()),
                float(xy[:, 0].max()), float(xy[:, 1].max()))


def network_geometry(net: RoadNetwork, default_lane_width_m: float = 3.66) -> NetworkGeometry:
    """The derived lane geometry of ``net``, computed once per ``default_lane_width_m`` [m]
    and cached on the network."""
    width_m = float(default_lane_width_m)

    def build() -> NetworkGeometry:
        with gc_paused():
            return NetworkGeometry(net, default_lane_width_m=width_m)

    return net.derived(("geometry", width_m), build)
