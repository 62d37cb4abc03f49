"""The Multi-Lane Route (MLR): the CIM's only view of the roads.

Built from the RNDF Segments of a route, as in the paper: an array of *lane segments*, each
holding indices (pointers) into the same array for its left and right same-direction
neighbours, its opposing lanes, and its next and previous lanes along the route.

Layout: the route is cut into runs (a stretch driven on one lane, or through a zone; see
:mod:`ssti_plan.routing.segments`). Each run gives one *group*: the route's lane segment plus,
over the same stretch of road, one lane segment for every other same-direction lane of the
segment (``role="passing"``) and for every opposing lane (``role="opposing"``). ``left`` /
``right`` / ``opposing`` point inside a group; ``next`` / ``prev`` chain the route lane segments
of consecutive groups. Stations ``s_m`` are along each lane's own centreline (its own direction
of travel), so an opposing lane's ``s_start_m`` is larger than its ``s_end_m``.

Invariants (tested): my left's right is me (and vice versa); opposing lanes head about 180
degrees away and point back at me; next/prev are mutual.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from controllers import wrap_angle_rad
from rndf import LaneId
from ssti_plan.routing.graph import LaneGraph
from ssti_plan.routing.lanes import LanePolyline
from ssti_plan.routing.segments import RndfSegments, RouteRun, SegmentVisit
from ssti_plan.routing.types import Route

Role = Literal["route", "passing", "opposing"]


@dataclass(frozen=True, eq=False)
class MlrLane:
    """One lane segment of the MLR.

    index: position in :attr:`MultiLaneRoute.lanes`; group: the route run it belongs to;
    visit: the RNDF Segment visit; lane: the RNDF lane (None for a zone crossing); zone: the
    zone number for a zone crossing; role: ``route`` / ``passing`` / ``opposing``;
    s_start_m / s_end_m: the stretch covered, stations along this lane [m];
    exit_s_m: the station on this lane abreast the point where the route leaves the visit's
    segment [m]; width_m: lane width [m]; left / right / opposing / next / prev: indices.
    polyline: this lane's centreline.
    """

    index: int
    group: int
    visit: int
    lane: LaneId | None
    zone: int | None
    role: Role
    s_start_m: float
    s_end_m: float
    exit_s_m: float
    width_m: float
    polyline: LanePolyline
    left: int | None
    right: int | None
    opposing: tuple[int, ...]
    next: int | None
    prev: int | None

    @property
    def heading_sign(self) -> int:
        """+1 when the lane runs along the route direction, -1 for an opposing lane."""
        return -1 if self.role == "opposing" else 1

    def heading_at(self, s_m: float) -> float:
        """The lane's heading at station ``s_m`` [rad]."""
        return self.polyline.heading_at(s_m)


@dataclass(frozen=True, slots=True)
class LaneChangesNeeded:
    """How to get from a lane to the lane the route exits the segment from.

    count: the number of lane changes (0: already on it); side: ``left`` / ``right`` (None
    when count is 0); exit_lane: the MLR index of the route's last lane segment in this road
    segment (the one it exits from).
    """

    count: int
    side: Literal["left", "right"] | None
    exit_lane: int


@dataclass(frozen=True, slots=True)
class OpposingLanes:
    """The opposing lanes of a lane segment and how far away the furthest one is.

    lanes: MLR indices, nearest first; furthest: the last of them (None when there are none);
    lateral_m: lateral distance from this lane's centreline to the furthest opposing lane's
    centreline at the queried station [m] (None when there are no opposing lanes).
    """

    lanes: tuple[int, ...]
    furthest: int | None
    lateral_m: float | None


@dataclass(frozen=True, slots=True)
class MlrLocation:
    """Where a point is in the MLR.

    index: the MLR lane segment; lane: its RNDF lane (None in a zone); s_m: station along
    that lane [m]; lateral_m: signed offset from its centreline, left positive [m];
    inside: True when within half the lane width and within the segment's stretch.
    """

    index: int
    lane: LaneId | None
    s_m: float
    lateral_m: float
    inside: bool


class MultiLaneRoute:
    """See the module docstring. Build with :meth:`build`."""

    def __init__(self, lanes: tuple[MlrLane, ...], route_order: tuple[int, ...],
                 segments: RndfSegments, changes_after: dict[int, int] | None = None) -> None:
        self.lanes = lanes
        self._after = dict(changes_after or {})
        self.route_order = route_order
        self.segments = segments
        self._groups: dict[int, tuple[int, ...]] = {}
        for ml in lanes:
            self._groups.setdefault(ml.group, ())
            self._groups[ml.group] = (*self._groups[ml.group], ml.index)

    def __len__(self) -> int:
        return len(self.lanes)

    def __getitem__(self, i: int) -> MlrLane:
        return self.lanes[i]

    # ---- building --------------------------------------------------------------------------
    @classmethod
    def build(cls, graph: LaneGraph, route: Route, segments: RndfSegments | None = None,
              start_xy: tuple[float, float] | None = None) -> MultiLaneRoute:
        """The MLR of ``route`` (its RNDF Segments computed when not given). ``start_xy``: the
        car's position for a route planned from its pose, which starts at the lane point
        ahead of the car: the first group's stretches then reach back to abreast the car (a
        car 100 m before that point, as between the DARPA sample's sparse waypoints, was in
        no group, and the CIM saw nothing until it got there)."""
        segs = segments if segments is not None else RndfSegments.from_route(graph, route)
        builder: list[dict] = []
        route_order: list[int] = []
        group = 0
        for vi, visit in enumerate(segs.visits):
            for run in visit.runs:
                route_order.append(_group(graph, builder, group, vi, visit, run))
                group += 1
        if start_xy is not None and route_order:
            _reach_back(builder, builder[route_order[0]]["group"], start_xy)
        for a, b in zip(route_order, route_order[1:], strict=False):
            builder[a]["next"] = b
            builder[b]["prev"] = a
            if builder[a]["lane"] is not None and builder[a]["lane"] == builder[b]["lane"] \
                    and builder[b]["s_start_m"] >= builder[a]["s_start_m"] - 1e-6:
                # a run split where the lanes beside it change: make the stretches contiguous
                # (not a lane that loops back onto itself through an exit from its last
                # waypoint to its first: Victorville 64.1, whose first stretch then ended at
                # station 0 and the CIM never found the car in it)
                builder[a]["s_end_m"] = builder[b]["s_start_m"]
                _opposing_to_end(builder, a)
            if builder[a]["visit"] == builder[b]["visit"] and builder[a]["lane"] is not None \
                    and builder[b]["lane"] is not None and builder[a]["lane"] != builder[b]["lane"]:
                _close_lane_change_gap(builder, builder[a]["group"], builder[b]["group"])
        # signed lane changes (+1 per lane to the right) the route still makes in each visit
        steps: list[int] = []
        for a, b in zip(route_order, route_order[1:], strict=False):
            la, lb = builder[a], builder[b]
            lc = 0
            if la["visit"] == lb["visit"] and la["lane"] != lb["lane"]:
                lanes_lr = [builder[j]["lane"] for j in _left_to_right(builder, a)]
                if lb["lane"] in lanes_lr:  # else an RNDF exit inside the segment
                    lc = lanes_lr.index(lb["lane"]) - lanes_lr.index(la["lane"])
            steps.append(lc)
        after: dict[int, int] = {}
        acc = 0
        for k in range(len(route_order) - 1, -1, -1):
            ri = route_order[k]
            nxt = route_order[k + 1] if k + 1 < len(route_order) else None
            if nxt is None or builder[nxt]["visit"] != builder[ri]["visit"]:
                acc = 0
            else:
                acc += steps[k]
            after[ri] = acc
        lanes = tuple(MlrLane(**d) for d in builder)
        return cls(lanes, tuple(route_order), segs, after)

    # ---- queries for the CIM ---------------------------------------------------------------
    def group(self, i: int) -> tuple[int, ...]:
        """Every lane segment over the same stretch as ``i`` (its group)."""
        return self._groups[self.lanes[i].group]

    def route_lane(self, i: int) -> int:
        """The route's lane segment in the group of ``i``."""
        return next(j for j in self.group(i) if self.lanes[j].role == "route")

    def remaining_distance_m(self, i: int, s_m: float) -> float:
        """Distance [m] along lane segment ``i`` from station ``s_m`` to abreast the point
        where the route leaves the current road segment (0 once past it)."""
        ml = self.lanes[i]
        return max(ml.heading_sign * (ml.exit_s_m - s_m), 0.0)

    def same_direction(self, i: int) -> tuple[int, ...]:
        """The same-direction lane segments of ``i``'s stretch, left to right (``i`` among
        them)."""
        order: list[int] = []
        j: int | None = i
        while j is not None and self.lanes[j].left is not None:
            j = self.lanes[j].left
        while j is not None:
            order.append(j)
            j = self.lanes[j].right
        return tuple(order)

    def lane_changes_to_exit(self, i: int) -> LaneChangesNeeded:
        """Number and side of the lane changes from lane segment ``i`` to the lane the route
        leaves the road segment from: onto this group's route lane first, then the route's own
        remaining lane changes in this road segment (net, +1 per lane to the right; an RNDF exit
        inside the segment is not a lane change). For an opposing lane segment: ValueError."""
        ml = self.lanes[i]
        if ml.role == "opposing":
            raise ValueError(f"MLR lane {i} ({ml.lane}) is an opposing lane")
        r = self.route_lane(i)
        order = self.same_direction(r)
        d0 = order.index(r) - order.index(i) if i in order else 0
        net = d0 + self._after.get(r, 0)
        side: Literal["left", "right"] | None = None if net == 0 else (
            "right" if net > 0 else "left")
        visit = ml.visit
        exit_idx = r
        j: int | None = r
        while j is not None and self.lanes[j].visit == visit:
            exit_idx = j
            j = self.lanes[j].next
        return LaneChangesNeeded(abs(net), side, exit_idx)

    def opposing_lanes(self, i: int, s_m: float | None = None) -> OpposingLanes:
        """Opposing lane segments of ``i``, nearest first, and the lateral distance [m] from
        ``i``'s centreline at station ``s_m`` (default: the start of its stretch) to the
        furthest one's centreline."""
        ml = self.lanes[i]
        if not ml.opposing:
            return OpposingLanes((), None, None)
        far = ml.opposing[-1]
        s = ml.s_start_m if s_m is None else s_m
        x, y = ml.polyline.point_at(s)
        lat = abs(self.lanes[far].polyline.project(x, y).lateral_m)
        return OpposingLanes(ml.opposing, far, lat)

    def locate(self, x_m: float, y_m: float, group: int | None = None) -> MlrLocation:
        """The lane segment (in ``group`` when given, else anywhere, the earliest group first
        among equals) containing the point, its station and lateral offset. When no segment
        contains it, the nearest one with ``inside=False``."""
        cand = self._groups[group] if group is not None else range(len(self.lanes))
        best: tuple[float, int, float, float, bool] | None = None
        for j in cand:
            ml = self.lanes[j]
            pr = ml.polyline.project(x_m, y_m)
            lo, hi = sorted((ml.s_start_m, ml.s_end_m))
            within = lo - 1e-6 <= pr.s_m <= hi + 1e-6 and not pr.clamped
            inside = within and abs(pr.lateral_m) <= ml.width_m / 2.0
            out_s = max(lo - pr.s_m, pr.s_m - hi, 0.0)
            score = (0.0 if inside else 1.0, abs(pr.lateral_m) + out_s)
            key = score[0] * 1e9 + score[1]
            if best is None or key < best[0] - 1e-9:
                best = (key, j, pr.s_m, pr.lateral_m, inside)
        if best is None:
            raise ValueError(f"MLR group {group} is empty")
        _, j, s, lat, inside = best
        return MlrLocation(j, self.lanes[j].lane, s, lat, inside)

    def to_json(self) -> list[dict[str, object]]:
        return [
            {
                "index": m.index, "group": m.group, "lane": None if m.lane is None else str(m.lane),
                "zone": m.zone, "role": m.role, "s_start_m": round(m.s_start_m, 3),
                "s_end_m": round(m.s_end_m, 3), "exit_s_m": round(m.exit_s_m, 3),
                "left": m.left, "right": m.right, "opposing": list(m.opposing), "next": m.next,
                "prev": m.prev,
            }
            for m in self.lanes
        ]


def _opposing_to_end(builder: list[dict], route_i: int) -> None:
    """The opposing stretches of route entry ``route_i``'s group reach abreast its (just
    extended) end: a run's opposing lanes are those beside the piece after its last waypoint
    too (a run of one waypoint before a bend, NQE 1.2.1, had an opposing stretch of zero
    length)."""
    d = builder[route_i]
    x, y = d["polyline"].point_at(d["s_end_m"])
    for o in builder:
        if o["group"] == d["group"] and o["role"] == "opposing":
            s = o["polyline"].project(float(x), float(y)).s_m
            o["s_end_m"] = min(o["s_end_m"], s)


def _close_lane_change_gap(builder: list[dict], ga: int, gb: int) -> None:
    """A route lane change between two groups of one visit (from its waypoint on lane A to
    the first one of lane B past the minimal distance, up to a waypoint spacing on): the
    stretches of group ``ga``'s same-direction lanes go on to where group ``gb``'s stretches
    of the same lanes begin, so the road the car changes lanes on is in the MLR. Before, the
    span of the change (60 m on the DARPA sample's 6.2.5 -> 6.1.6) lay in no group: the CIM
    saw nothing there, not debris in the target lane (the car stood behind it, between the
    lanes, for 557 s) nor a fast car coming up in it."""
    starts = {d["lane"]: d["s_start_m"] for d in builder
              if d["group"] == gb and d["role"] != "opposing" and d["lane"] is not None}
    for d in builder:
        if d["group"] != ga or d["role"] == "opposing" or d["lane"] not in starts:
            continue
        s1 = starts[d["lane"]]
        if d["s_start_m"] <= d["s_end_m"] < s1:
            d["s_end_m"] = s1


def _reach_back(builder: list[dict], group: int, start_xy: tuple[float, float]) -> None:
    """Extend the stretches of ``group``'s lanes back to abreast ``start_xy`` (stations
    decrease backwards on a same-direction lane and increase on an opposing one)."""
    for d in builder:
        if d["group"] != group or d["lane"] is None:
            continue
        s = d["polyline"].project(float(start_xy[0]), float(start_xy[1])).s_m
        if d["role"] == "opposing":
            d["s_start_m"] = max(d["s_start_m"], s)
        else:
            d["s_start_m"] = min(d["s_start_m"], s)


def _group(graph: LaneGraph, out: list[dict], group: int, vi: int, visit: SegmentVisit,
           run: RouteRun) -> int:
    """Append the lane segments of one run's group to ``out``; returns the route entry index."""
    if run.kind == "zone" or run.lane is None:
        xy = np.array([graph.xy[graph.index[n]] for n in run.nodes])
        poly = LanePolyline(LaneId(run.area, 0), run.nodes, xy, graph.params.default_lane_width_m)
        i = len(out)
        out.append(dict(index=i, group=group, visit=vi, lane=None, zone=run.area, role="route",
                        s_start_m=0.0, s_end_m=poly.length_m, exit_s_m=poly.length_m,
                        width_m=poly.width_m, polyline=poly, left=None, right=None, opposing=(),
                        next=None, prev=None))
        return i
    lanes = graph.lanes
    p_route = lanes.polyline(run.lane)
    a_xy = graph.xy[graph.index[run.nodes[0]]]
    b_xy = graph.xy[graph.index[run.nodes[-1]]]
    exit_xy = graph.xy[graph.index[visit.exit_id]]
    index_of: dict[LaneId, int] = {}

    def add(lid: LaneId, role: str) -> int:
        poly = lanes.polyline(lid)
        if lid == run.lane:
            s0 = float(p_route.stations[p_route.index_of(run.nodes[0])])
            s1 = float(p_route.stations[p_route.index_of(run.nodes[-1])])
        else:
            s0 = poly.project(float(a_xy[0]), float(a_xy[1])).s_m
            s1 = poly.project(float(b_xy[0]), float(b_xy[1])).s_m
        if visit.exit_lane == lid:
            se = float(poly.stations[poly.index_of(visit.exit_id)])
        else:
            se = poly.project(float(exit_xy[0]), float(exit_xy[1])).s_m
        i = len(out)
        out.append(dict(index=i, group=group, visit=vi, lane=lid, zone=None, role=role,
                        s_start_m=s0, s_end_m=s1, exit_s_m=se, width_m=poly.width_m,
                        polyline=poly, left=None, right=None, opposing=(), next=None, prev=None))
        index_of[lid] = i
        return i

    # the lanes beside this run's stretch, left to right / nearest first, with their offsets
    same_off, opp_off = list(run.same_direction), list(run.opposing)
    if not same_off:
        same_off = [(run.lane, 0.0)]
    same = [lid for lid, _ in same_off]
    opp = [lid for lid, _ in opp_off]
    route_i = -1
    for lid in same:
        i = add(lid, "route" if lid == run.lane else "passing")
        if lid == run.lane:
            route_i = i
    for lid in opp:
        add(lid, "opposing")
    # left/right among the same-direction lanes (left to right order)
    for a, b in zip(same, same[1:], strict=False):
        out[index_of[a]]["right"] = index_of[b]
        out[index_of[b]]["left"] = index_of[a]
    # opposing lanes among themselves: they head the other way, so seen in their own
    # direction their left to right is by increasing offset from the route (left positive)
    opp_lr = [lid for lid, _ in sorted(opp_off, key=lambda t: t[1])]
    for a, b in zip(opp_lr, opp_lr[1:], strict=False):
        out[index_of[a]]["right"] = index_of[b]
        out[index_of[b]]["left"] = index_of[a]
    near_first = [index_of[x] for x in opp]
    for lid in same:
        out[index_of[lid]]["opposing"] = tuple(near_first)
    # for an opposing lane, the nearest same-direction lane is the one closest to it
    for lid, off in opp_off:
        order = sorted(same_off, key=lambda t: abs(t[1] - off))
        out[index_of[lid]]["opposing"] = tuple(index_of[x] for x, _ in order)
    return route_i


def _left_to_right(builder: list[dict], i: int) -> list[int]:
    """Indices of ``i``'s same-direction lane segments, left to right (builder stage)."""
    j = i
    while builder[j]["left"] is not None:
        j = builder[j]["left"]
    out = []
    k: int | None = j
    while k is not None:
        out.append(k)
        k = builder[k]["right"]
    return out


def heading_gap_rad(a: MlrLane, b: MlrLane, s_a_m: float) -> float:
    """|heading of ``a`` at ``s_a_m`` - heading of ``b`` abreast it| in [0, pi] [rad]."""
    x, y = a.polyline.point_at(s_a_m)
    pb = b.polyline.project(x, y)
    d = wrap_angle_rad(a.heading_at(s_a_m) - pb.heading_rad)
    return abs(d)
