"""Lane centrelines as polylines through their waypoints, and the lateral relations of the lanes
of a segment (left/right same-direction neighbours, opposing lanes).

The routing graph measures lengths on the waypoint polyline (the RNDF's own description of the
lane), so this module works on the raw waypoints rather than on a smoothed centreline.

Relations are decided per segment against one reference lane (its longest): every other lane is
projected onto it and classified by the mean agreement of headings (same direction when the
cosine is positive) and ordered by its median signed lateral offset (left positive). Ordering all
lanes against one reference makes "my left's right is me" hold by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers import wrap_angle_rad
from rndf import Lane, LaneId, RoadNetwork, WaypointId

#: a lane whose median offset from another is below this is not beside it [m]
MIN_SIDE_OFFSET_M = 0.3
#: neighbours further apart than this many lane widths are not adjacent for a lane change
MAX_NEIGHBOUR_WIDTHS = 2.5
#: lanes of a segment whose centrelines come within this distance may run alongside [m]
MAX_ALONGSIDE_M = 15.0
#: largest angle between lanes that run alongside (parallel or antiparallel) [rad]
MAX_PARALLEL_RAD = math.radians(30.0)


@dataclass(frozen=True, slots=True)
class Projection:
    """A point projected onto a polyline.

    s_m: station of the foot point [m]; lateral_m: signed offset, left of the travel direction
    positive [m]; index: the polyline piece (from vertex ``index`` to ``index + 1``);
    distance_m: Euclidean distance to the foot [m]; heading_rad: the piece's heading;
    clamped: True when the foot is an end of the polyline (the point is before or beyond it).
    """

    s_m: float
    lateral_m: float
    index: int
    distance_m: float
    heading_rad: float
    clamped: bool


#: point x piece pairs up to which projections compare every pair (beyond: a k-d tree)
_DENSE_PAIRS = 200_000


def _fill_empty_pieces(heading: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Headings of zero-length pieces (a waypoint repeating the one before it) taken from the
    nearest non-empty piece, the one before first: ``atan2(0, 0)`` would say east."""
    empty = seg <= 1e-9
    if not empty.any() or empty.all():
        return heading
    idx = np.where(~empty, np.arange(len(seg)), -1)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(~empty))
    idx[idx < 0] = first
    return heading[idx]


class LanePolyline:
    """The centreline of one lane through its waypoints (immutable after construction).

    xy: (N, 2) positions [m]; stations: (N,) cumulative arc length [m]; piece_heading: (N-1,)
    heading of each piece [rad]; width_m: lane width [m].
    """

    __slots__ = ("lane_id", "ids", "xy", "stations", "piece_heading", "heading_out_all",
                 "width_m", "_d", "_len2", "_seg", "_inv_len2", "_pos", "_tree", "box_lo", "box_hi")

    def __init__(self, lane_id: LaneId, ids: tuple[WaypointId, ...], xy: np.ndarray,
                 width_m: float) -> None:
        self.lane_id: LaneId = lane_id
        self.ids: tuple[WaypointId, ...] = tuple(ids)
        self.xy = np.array(xy, dtype=float).reshape(-1, 2)
        if len(self.xy) != len(self.ids) or len(self.ids) == 0:
            raise ValueError(f"lane {lane_id}: need one position per waypoint (and at least one)")
        self.xy.setflags(write=False)
        d = np.diff(self.xy, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        self.stations = np.concatenate(([0.0], np.cumsum(seg)))
        self.stations.setflags(write=False)
        self.piece_heading = _fill_empty_pieces(np.arctan2(d[:, 1], d[:, 0]), seg)
        #: (N,) heading leaving each waypoint (the last piece's at the last waypoint) [rad]
        self.heading_out_all = (np.concatenate((self.piece_heading, self.piece_heading[-1:]))
                                if len(self.piece_heading) else np.zeros(len(self.xy)))
        self._d = d
        self._len2 = seg * seg
        self._seg = seg
        self._inv_len2 = np.where(self._len2 > 0, 1.0 / np.where(self._len2 > 0, self._len2, 1.0),
                                  0.0)
        self.width_m = float(width_m)
        self._pos: dict[WaypointId, int] | None = None
        self._tree: Any = None  # scipy cKDTree of the waypoints, built on first large query
        #: the bounding box of the waypoints [m]
        self.box_lo = self.xy.min(axis=0)
        self.box_hi = self.xy.max(axis=0)

    @classmethod
    def of_lane(cls, lane: Lane, default_width_m: float) -> LanePolyline:
        """The polyline of an RNDF lane (``default_width_m`` where the file gives no width)."""
        xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints], dtype=float).reshape(-1, 2)
        return cls(lane.id, lane.waypoint_ids, xy,
                   float(lane.width_m) if lane.width_m else float(default_width_m))

    @property
    def length_m(self) -> float:
        return float(self.stations[-1])

    def __len__(self) -> int:
        return len(self.ids)

    def index_of(self, wid: WaypointId) -> int:
        """The position of waypoint ``wid`` in the lane's list (file order; ids need not be
        numbered 1..N). KeyError for a waypoint of another lane."""
        pos = self._pos
        if pos is None:
            pos = self._pos = {w: i for i, w in enumerate(self.ids)}
        try:
            return pos[wid]
        except KeyError:
            raise KeyError(f"waypoint {wid} is not on lane {self.lane_id}") from None

    def apart(self, lo: np.ndarray, hi: np.ndarray, gap_m: float) -> bool:
        """True when the box ``lo``..``hi`` lies more than ``gap_m`` from this lane's box in x
        or y: then no point in it projects within ``gap_m`` of the lane (a cheap exact skip
        before :meth:`project_many`)."""
        return bool((lo[0] - self.box_hi[0] > gap_m) or (self.box_lo[0] - hi[0] > gap_m)
                    or (lo[1] - self.box_hi[1] > gap_m) or (self.box_lo[1] - hi[1] > gap_m))

    def heading_in(self, i: int) -> float:
        """Heading arriving at waypoint ``i`` [rad] (the first piece's heading at ``i = 0``)."""
        if len(self.piece_heading) == 0:
            return 0.0
        return float(self.piece_heading[max(i - 1, 0)])

    def heading_out(self, i: int) -> float:
        """Heading leaving waypoint ``i`` [rad] (the last piece's heading at the last point)."""
        if len(self.piece_heading) == 0:
            return 0.0
        return float(self.piece_heading[min(i, len(self.piece_heading) - 1)])

    def project_many(self, pts: np.ndarray) -> tuple[np.ndarray, ...]:
        """Vectorised projection of (K, 2) points: (s_m, lateral_m, index, distance_m, clamped).
        """
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if len(self.xy) < 2:
            diff = pts - self.xy[0]
            dist = np.hypot(diff[:, 0], diff[:, 1])
            z = np.zeros(len(pts))
            return z, z.copy(), z.astype(int), dist, np.ones(len(pts), dtype=bool)
        m = len(self._seg)
        if len(pts) * m <= _DENSE_PAIRS:
            # every point against every piece: (K, M) arrays
            dx, dy = self._d[:, 0], self._d[:, 1]
            rx = pts[:, 0:1] - self.xy[None, :-1, 0]  # offsets from each piece's start
            ry = pts[:, 1:2] - self.xy[None, :-1, 1]
            t = (rx * dx + ry * dy) * self._inv_len2
            tc = np.clip(t, 0.0, 1.0)
            ex = rx - tc * dx
            ey = ry - tc * dy
            dist2 = ex * ex + ey * ey
            k = np.argmin(dist2, axis=1)
            rows = np.arange(len(pts))
            t_k, rx_k, ry_k, d2_k = t[rows, k], rx[rows, k], ry[rows, k], dist2[rows, k]
        else:
            k, t_k, rx_k, ry_k, d2_k = self._nearest_pieces(pts)
        tk = np.clip(t_k, 0.0, 1.0)
        seg = self._seg[k]
        s = self.stations[k] + tk * seg
        cross = self._d[k, 0] * ry_k - self._d[k, 1] * rx_k
        lateral = np.where(seg > 0, cross / np.where(seg > 0, seg, 1.0), 0.0)
        dist = np.sqrt(d2_k)
        sign = np.where(lateral >= 0, 1.0, -1.0)
        clamped = ((k == 0) & (t_k < 0.0)) | ((k == m - 1) & (t_k > 1.0))
        return s, np.where(clamped, sign * dist, lateral), k, dist, clamped

    def _nearest_pieces(self, pts: np.ndarray) -> tuple[np.ndarray, ...]:
        """The nearest piece of each point without the (K, M) arrays: a point of a piece of
        length L is within L/2 of one of its ends, so every piece closer to ``q`` than q's
        nearest waypoint d has an end within d + L_max/2 of q. Only the pieces at the
        waypoints a k-d tree finds in that ball are compared; ties go to the lower piece
        index, as in the dense comparison. Returns (piece, t, rx, ry, dist2) per point."""
        from scipy.spatial import cKDTree

        tree = self._tree
        if tree is None:
            tree = self._tree = cKDTree(self.xy)
        d_v, _ = tree.query(pts)
        radius = d_v + 0.5 * float(self._seg.max()) + 1e-9
        balls = tree.query_ball_point(pts, radius)
        counts = np.fromiter(map(len, balls), dtype=np.intp, count=len(pts))
        verts = np.fromiter((j for b in balls for j in b), dtype=np.intp, count=int(counts.sum()))
        owner = np.repeat(np.arange(len(pts)), counts)
        m = len(self._seg)
        # the pieces on either side of each waypoint found
        piece = np.concatenate((verts - 1, np.minimum(verts, m - 1)))
        owner = np.concatenate((owner, owner))
        keep = piece >= 0
        piece, owner = piece[keep], owner[keep]
        dx, dy = self._d[piece, 0], self._d[piece, 1]
        rx = pts[owner, 0] - self.xy[piece, 0]
        ry = pts[owner, 1] - self.xy[piece, 1]
        t = (rx * dx + ry * dy) * self._inv_len2[piece]
        tc = np.clip(t, 0.0, 1.0)
        ex = rx - tc * dx
        ey = ry - tc * dy
        dist2 = ex * ex + ey * ey
        order = np.lexsort((piece, dist2, owner))
        first = order[np.r_[True, owner[order][1:] != owner[order][:-1]]]
        return piece[first], t[first], rx[first], ry[first], dist2[first]

    def project(self, x_m: float, y_m: float) -> Projection:
        """Project one point (see :class:`Projection`)."""
        s, lat, k, dist, cl = self.project_many(np.array([[x_m, y_m]]))
        i = int(k[0])
        head = float(self.piece_heading[i]) if len(self.piece_heading) else 0.0
        return Projection(float(s[0]), float(lat[0]), i, float(dist[0]), head, bool(cl[0]))

    def point_at(self, s_m: float) -> tuple[float, float]:
        """The point at station ``s_m`` (clamped to the lane) [m]."""
        if len(self.xy) < 2:
            return float(self.xy[0, 0]), float(self.xy[0, 1])
        s = min(max(s_m, 0.0), self.length_m)
        k = int(np.searchsorted(self.stations, s, side="right") - 1)
        k = min(max(k, 0), len(self.xy) - 2)
        seg = self.stations[k + 1] - self.stations[k]
        t = (s - self.stations[k]) / seg if seg > 0 else 0.0
        p = self.xy[k] + t * self._d[k]
        return float(p[0]), float(p[1])

    def heading_at(self, s_m: float) -> float:
        """Heading of the piece containing station ``s_m`` [rad]."""
        if len(self.piece_heading) == 0:
            return 0.0
        k = int(np.searchsorted(self.stations, s_m, side="right") - 1)
        return float(self.piece_heading[min(max(k, 0), len(self.piece_heading) - 1)])


@dataclass(frozen=True, slots=True)
class LaneRelation:
    """How the lanes of one segment lie beside a lane.

    left / right: the adjacent same-direction lane on that side (None at the road edge or the
    centre line); same_direction: every same-direction lane of the segment, left to right, this
    lane included; opposing: the opposing lanes, nearest first; offsets_m: the signed lateral
    offset of each related lane from this one (left positive) [m].
    """

    lane: LaneId
    left: LaneId | None
    right: LaneId | None
    same_direction: tuple[LaneId, ...]
    opposing: tuple[LaneId, ...]
    offsets_m: dict[LaneId, float]


def _alongside(a: LanePolyline, b: LanePolyline) -> bool:
    """True when ``b`` runs beside ``a`` for part of its length: some of its waypoints project
    inside ``a`` within :data:`MAX_ALONGSIDE_M` and the headings there are parallel or
    antiparallel (within :data:`MAX_PARALLEL_RAD`)."""
    if len(a.piece_heading) == 0 or len(b) == 0:
        return False
    _, lat, k, _, clamped = a.project_many(b.xy)
    near = ~clamped & (np.abs(lat) <= max(MAX_ALONGSIDE_M, 4.0 * max(a.width_m, b.width_m)))
    if not near.any():
        return False
    heads = b.heading_out_all[near]
    cos = np.abs(np.cos(heads - a.piece_heading[k[near]]))
    return bool(_median(cos) >= math.cos(MAX_PARALLEL_RAD))


def _relations_of_segment(
    polys: list[LanePolyline],
) -> dict[LaneId, LaneRelation]:
    """Relations of the lanes of one segment: lanes that run alongside each other form groups
    (connected components); each group is ordered against its longest lane."""
    out: dict[LaneId, LaneRelation] = {}
    n = len(polys)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    # only lanes whose boxes, grown by the reach of _alongside, overlap can lie alongside:
    # a vectorised box test keeps a segment of many lanes from comparing every pair
    if n > 1:
        lo = np.array([p.xy.min(axis=0) for p in polys])
        hi = np.array([p.xy.max(axis=0) for p in polys])
        reach = np.array([max(MAX_ALONGSIDE_M, 4.0 * p.width_m) for p in polys])
        grow = np.maximum(reach[:, None], reach[None, :])  # (n, n)
        apart = ((lo[:, None, 0] - hi[None, :, 0] > grow) | (lo[None, :, 0] - hi[:, None, 0] > grow)
                 | (lo[:, None, 1] - hi[None, :, 1] > grow)
                 | (lo[None, :, 1] - hi[:, None, 1] > grow))
        pairs = np.argwhere(np.triu(~apart, k=1)).tolist()
    else:
        pairs = []
    for i, j in pairs:
        if find(i) != find(j) and (_alongside(polys[i], polys[j])
                                   or _alongside(polys[j], polys[i])):
            parent[find(i)] = find(j)
    groups: dict[int, list[LanePolyline]] = {}
    for i, p in enumerate(polys):
        groups.setdefault(find(i), []).append(p)
    for members in groups.values():
        out.update(_relations_of_group(members))
    return out


def _relations_of_group(polys: list[LanePolyline]) -> dict[LaneId, LaneRelation]:
    out: dict[LaneId, LaneRelation] = {}
    if len(polys) == 1:
        p = polys[0]
        out[p.lane_id] = LaneRelation(p.lane_id, None, None, (p.lane_id,), (), {})
        return out
    ref = max(polys, key=lambda p: (p.length_m, -p.lane_id.lane))
    # (offset from ref, direction sign) for every lane that overlaps the reference
    placed: dict[LaneId, tuple[float, int]] = {ref.lane_id: (0.0, 1)}
    for p in polys:
        if p is ref:
            continue
        _, lat, k, _, clamped = ref.project_many(p.xy)
        inside = ~clamped & (np.abs(lat) <= MAX_ALONGSIDE_M * len(polys))
        if not inside.any() or len(ref.piece_heading) == 0:
            continue
        heads = p.heading_out_all[inside]
        cosines = np.cos(heads - ref.piece_heading[k[inside]])
        placed[p.lane_id] = (float(_median(lat[inside])), 1 if cosines.mean() >= 0.0 else -1)
    by_id = {p.lane_id: p for p in polys}
    # order left to right as seen in the reference direction
    order = sorted(placed, key=lambda lid: -placed[lid][0])
    for p in polys:
        lid = p.lane_id
        if lid not in placed:
            out[lid] = LaneRelation(lid, None, None, (lid,), (), {})
            continue
        off0, dir0 = placed[lid]
        same = [o for o in order if placed[o][1] == dir0]
        opp = [o for o in order if placed[o][1] != dir0]
        if dir0 < 0:  # this lane runs against the reference: its left is the reference's right
            same.reverse()
        offsets = {o: dir0 * (placed[o][0] - off0) for o in placed if o != lid}
        i = same.index(lid)
        left = same[i - 1] if i > 0 else None
        right = same[i + 1] if i + 1 < len(same) else None
        if left is not None and not _adjacent(offsets[left], p, by_id[left]):
            left = None
        if right is not None and not _adjacent(offsets[right], p, by_id[right]):
            right = None
        opp.sort(key=lambda o: abs(offsets[o]))
        out[lid] = LaneRelation(lid, left, right, tuple(same), tuple(opp), offsets)
    return out


def _adjacent(offset_m: float, a: LanePolyline, b: LanePolyline) -> bool:
    w = max(a.width_m, b.width_m)
    return MIN_SIDE_OFFSET_M < abs(offset_m) <= MAX_NEIGHBOUR_WIDTHS * w


@dataclass(frozen=True)
class LaneTable:
    """Polylines and relations of every lane of a network (built once per map)."""

    polylines: dict[LaneId, LanePolyline]
    relations: dict[LaneId, LaneRelation]

    @classmethod
    def build(cls, network: RoadNetwork, default_lane_width_m: float = 3.66) -> LaneTable:
        polys: dict[LaneId, LanePolyline] = {}
        rel: dict[LaneId, LaneRelation] = {}
        for seg in network.segments:
            ps = [LanePolyline.of_lane(lane, default_lane_width_m) for lane in seg.lanes if lane.waypoints]
            for p in ps:
                polys[p.lane_id] = p
            rel.update(_relations_of_segment(ps))
        return cls(polys, rel)

    def polyline(self, lane: LaneId) -> LanePolyline:
        try:
            return self.polylines[lane]
        except KeyError:
            raise KeyError(f"no lane {lane}") from None

    def relation(self, lane: LaneId) -> LaneRelation:
        try:
            return self.relations[lane]
        except KeyError:
            raise KeyError(f"no lane {lane}") from None

    def beside(self, lane: LaneId, pts: np.ndarray,
               reach_m: float = 2.0 * MAX_ALONGSIDE_M) -> tuple[
                   list[tuple[LaneId, float]], list[tuple[LaneId, float]]]:
        """The lanes of ``lane``'s group that run beside the points ``pts`` (K, 2) of it.

        Returns (same-direction lanes left to right, ``lane`` included at offset 0; opposing
        lanes nearest first), each with its median signed offset from ``lane`` (left
        positive) [m]. A lane counts when some point projects inside it within ``reach_m``
        where the two run parallel (within ``MAX_PARALLEL_RAD``): a lane elsewhere along the
        same segment (a ramp further on) does not.
        """
        rel = self.relation(lane)
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        same: list[tuple[LaneId, float]] = [(lane, 0.0)]
        opp: list[tuple[LaneId, float]] = []
        me = self.polylines[lane]
        my_head = self._own_heading(me, pts)
        if len(pts) == 0:
            return same, opp
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        for c in (*rel.same_direction, *rel.opposing):
            if c == lane:
                continue
            poly = self.polylines[c]
            if len(poly) < 2 or poly.apart(lo, hi, reach_m):
                continue
            _, lat, k, _, clamped = poly.project_many(pts)
            parallel = np.abs(np.cos(poly.piece_heading[k] - my_head)) >= math.cos(
                MAX_PARALLEL_RAD)
            ok = ~clamped & (np.abs(lat) <= reach_m) & parallel
            if not ok.any():
                continue
            if c in rel.opposing:
                opp.append((c, float(_median(lat[ok]))))
            else:
                same.append((c, float(-_median(lat[ok]))))
        same.sort(key=lambda t: -t[1])
        opp.sort(key=lambda t: abs(t[1]))
        return same, opp

    def beside_each(self, lane: LaneId, pts: np.ndarray,
                    reach_m: float = 2.0 * MAX_ALONGSIDE_M) -> list[tuple[
                        list[tuple[LaneId, float]], list[tuple[LaneId, float]]]]:
        """:meth:`beside` for every point of ``pts`` on its own (vectorised per lane)."""
        rel = self.relation(lane)
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        my_head = self._own_heading(self.polylines[lane], pts)
        cols: list[tuple[LaneId, bool, np.ndarray, np.ndarray]] = []
        lo, hi = (pts.min(axis=0), pts.max(axis=0)) if len(pts) else (None, None)
        for c in (*rel.same_direction, *rel.opposing):
            if c == lane or len(self.polylines[c]) < 2:
                continue
            poly = self.polylines[c]
            if lo is None or poly.apart(lo, hi, reach_m):
                continue
            _, lat, k, _, clamped = poly.project_many(pts)
            parallel = np.abs(np.cos(poly.piece_heading[k] - my_head)) >= math.cos(
                MAX_PARALLEL_RAD)
            ok = ~clamped & (np.abs(lat) <= reach_m) & parallel
            is_opp = c in rel.opposing
            cols.append((c, is_opp, ok, lat if is_opp else -lat))
        out = []
        for i in range(len(pts)):
            same = [(lane, 0.0)] + [(c, float(off[i])) for c, o, ok, off in cols
                                    if not o and ok[i]]
            opp = [(c, float(off[i])) for c, o, ok, off in cols if o and ok[i]]
            same.sort(key=lambda t: -t[1])
            opp.sort(key=lambda t: abs(t[1]))
            out.append((same, opp))
        return out

    @staticmethod
    def _own_heading(me: LanePolyline, pts: np.ndarray) -> np.ndarray:
        """Heading [rad] of ``me`` at the piece each point projects onto (the same rule for
        :meth:`beside` and :meth:`neighbours_at`, so a lane-change neighbour is always beside).
        """
        if len(me) < 2:
            return np.zeros(len(pts))
        return me.piece_heading[me.project_many(pts)[2]]

    def neighbours_at(self, lane: LaneId) -> tuple[list[tuple[LaneId, np.ndarray]], ...]:
        """Per waypoint of ``lane``, the adjacent same-direction lane on each side.

        Returns (left, right): lists of (neighbour lane, (N,) bool mask of the waypoints where
        it is the nearest same-direction lane on that side within
        ``MAX_NEIGHBOUR_WIDTHS`` widths, its projection inside the neighbour).
        """
        rel = self.relation(lane)
        me = self.polylines[lane]
        n = len(me)
        best_l = np.full(n, np.inf)
        best_r = np.full(n, np.inf)
        who_l = np.full(n, -1)
        who_r = np.full(n, -1)
        cands = [c for c in rel.same_direction if c != lane and len(self.polylines[c]) >= 2]
        my_head = self._own_heading(me, me.xy)
        for ci, c in enumerate(cands):
            poly = self.polylines[c]
            lim = MAX_NEIGHBOUR_WIDTHS * max(me.width_m, poly.width_m)
            if poly.apart(me.box_lo, me.box_hi, lim):
                continue
            _, lat, k, _, clamped = poly.project_many(me.xy)
            off = -lat  # the neighbour's offset from my waypoints, left positive
            parallel = np.abs(np.cos(poly.piece_heading[k] - my_head)) >= math.cos(
                MAX_PARALLEL_RAD)
            ok = (~clamped & (np.abs(off) > MIN_SIDE_OFFSET_M) & (np.abs(off) <= lim)
                  & parallel)
            left = ok & (off > 0) & (off < best_l)
            right = ok & (off < 0) & (-off < best_r)
            best_l[left] = off[left]
            who_l[left] = ci
            best_r[right] = -off[right]
            who_r[right] = ci
        out_l = [(c, who_l == ci) for ci, c in enumerate(cands) if (who_l == ci).any()]
        out_r = [(c, who_r == ci) for ci, c in enumerate(cands) if (who_r == ci).any()]
        return out_l, out_r

    def are_opposing(self, a: LaneId, b: LaneId) -> bool:
        return a.segment == b.segment and b in self.relations[a].opposing


def _median(a: np.ndarray) -> float:
    """Median of a small 1-D array (np.median's overhead dominates for a handful of values)."""
    v = np.sort(np.asarray(a, dtype=float).ravel())
    n = len(v)
    if n == 0:
        return math.nan
    return float(v[n // 2]) if n % 2 else 0.5 * float(v[n // 2 - 1] + v[n // 2])


def heading_difference_rad(a_rad: float, b_rad: float) -> float:
    """|a - b| wrapped to [0, pi] [rad]."""
    return abs(wrap_angle_rad(a_rad - b_rad))
