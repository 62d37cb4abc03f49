"""The RNDF Segments of a route: the lanes it drives on, every same-direction neighbour usable
for passing, and the opposing lanes (for U-turns and multi-point turns).

The route's nodes are cut into *runs* (consecutive nodes on one lane, or through one zone) and
runs into *visits* (consecutive runs in one road segment in one direction, or in one zone). A
visit carries the segment's same-direction lanes left to right (seen in the direction of
travel) and its opposing lanes nearest first. This is what the Multi-Lane Route is built from.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from rndf import LaneId, WaypointId
from ssti_plan.routing.graph import NODE_LANE, LaneGraph
from ssti_plan.routing.types import EdgeKind, Route

RunKind = Literal["lane", "zone"]


@dataclass(frozen=True, slots=True)
class RouteRun:
    """Consecutive route nodes on one lane (``kind="lane"``) or in one zone (``"zone"``) with
    the same lanes beside them.

    first / last: positions in ``Route.nodes`` (inclusive); lane: the lane (None in a zone);
    area: the segment or zone number; same_direction: (lane, signed offset [m], left positive)
    of the same-direction lanes beside the run, left to right, the run's lane included at 0;
    opposing: the opposing lanes beside it, nearest first. A run on a long lane is split where
    the set of lanes beside it changes (a ramp joining, a lane ending), so these lists hold
    along the whole run.
    """

    kind: RunKind
    area: int
    lane: LaneId | None
    nodes: tuple[WaypointId, ...]
    first: int
    last: int
    same_direction: tuple[tuple[LaneId, float], ...] = ()
    opposing: tuple[tuple[LaneId, float], ...] = ()


@dataclass(frozen=True, slots=True)
class SegmentVisit:
    """One pass of the route through a road segment (one direction) or a zone.

    same_direction: the same-direction lanes beside the visit's runs (each run's own list is
    ordered left to right); opposing: the opposing lanes beside them (both empty for a zone);
    exit_id: the last route node in the visit (where the route leaves it).
    """

    kind: RunKind
    area: int
    runs: tuple[RouteRun, ...]
    same_direction: tuple[LaneId, ...]
    opposing: tuple[LaneId, ...]

    @property
    def entry_id(self) -> WaypointId:
        return self.runs[0].nodes[0]

    @property
    def exit_id(self) -> WaypointId:
        return self.runs[-1].nodes[-1]

    @property
    def exit_lane(self) -> LaneId | None:
        """The lane the route leaves the segment from (None in a zone)."""
        return self.runs[-1].lane


@dataclass(frozen=True)
class RndfSegments:
    """The RNDF Segments of a route (see the module docstring).

    route_lanes: lanes driven on, in route order (each once); passing_lanes: same-direction
    lanes beside them not driven on; opposing_lanes: lanes of the visited segments running the
    other way; zones: zones crossed.
    """

    visits: tuple[SegmentVisit, ...]
    route_lanes: tuple[LaneId, ...]
    passing_lanes: tuple[LaneId, ...]
    opposing_lanes: tuple[LaneId, ...]
    zones: tuple[int, ...]

    @property
    def lane_ids(self) -> tuple[LaneId, ...]:
        """Every lane of the RNDF Segments: route lanes, then passing, then opposing."""
        return self.route_lanes + self.passing_lanes + self.opposing_lanes

    def to_json(self) -> list[str]:
        return [str(lid) for lid in self.lane_ids]

    @classmethod
    def from_route(cls, graph: LaneGraph, route: Route) -> RndfSegments:
        nodes = route.nodes
        kinds = route.kinds
        if not nodes:
            return cls((), (), (), (), ())
        runs = _runs(graph, nodes, kinds)
        visits: list[SegmentVisit] = []
        cur: list[RouteRun] = []
        for run in runs:
            if cur and not _same_visit(graph, cur[-1], run):
                visits.append(_visit(graph, cur))
                cur = []
            cur.append(run)
        if cur:
            visits.append(_visit(graph, cur))
        route_l: list[LaneId] = []
        passing: list[LaneId] = []
        opposing: list[LaneId] = []
        zones: list[int] = []
        for v in visits:
            if v.kind == "zone":
                if v.area not in zones:
                    zones.append(v.area)
                continue
            for r in v.runs:
                if r.lane is not None and r.lane not in route_l:
                    route_l.append(r.lane)
        for v in visits:
            for lid in v.same_direction:
                if lid not in route_l and lid not in passing:
                    passing.append(lid)
            for lid in v.opposing:
                if lid not in route_l and lid not in passing and lid not in opposing:
                    opposing.append(lid)
        passing = [x for x in passing if x not in opposing]
        return cls(tuple(visits), tuple(route_l), tuple(passing), tuple(opposing), tuple(zones))


def _runs(graph: LaneGraph, nodes: tuple[WaypointId, ...],
          kinds: tuple[EdgeKind, ...]) -> list[RouteRun]:
    out: list[RouteRun] = []
    start = 0

    def key(i: int) -> tuple[str, int, LaneId | None]:
        n = nodes[i]
        if graph.node_kind[graph.index[n]] == NODE_LANE:
            return ("lane", n.a, n.lane_id)
        return ("zone", n.a, None)

    for i in range(1, len(nodes) + 1):
        if i == len(nodes) or key(i) != key(start) or (
            key(i)[0] == "lane" and kinds[i - 1] is not EdgeKind.ALONG
        ):
            kind, area, lane = key(start)
            if kind == "lane" and lane is not None:
                out.extend(_split_by_beside(graph, lane, area, nodes, start, i - 1))
            else:
                out.append(RouteRun("zone", area, None, nodes[start:i], start, i - 1))
            start = i
    return out


def _split_by_beside(graph: LaneGraph, lane: LaneId, area: int,
                     nodes: tuple[WaypointId, ...], first: int, last: int) -> list[RouteRun]:
    """Cut the lane run ``nodes[first..last]`` where the lanes beside it change."""
    out: list[RouteRun] = []
    pts = graph.xy[[graph.index[nodes[k]] for k in range(first, last + 1)]]
    sigs = [(tuple(same), tuple(opp)) for same, opp in _with_opposing_between(
        graph, lane, pts, graph.lanes.beside_each(lane, pts))]
    if last - first >= 1 and nodes[last] == graph.lanes.polyline(lane).ids[-1] \
            and _fewer(sigs[-1], sigs[-2]):
        # the run's last waypoint alone would be a run of no length (DARPA sample 6.2.13, past
        # the end of 6.1 beside it): a blockage just before it fell in that empty stretch and
        # was taken for one on the road after the exit (surprise seed 9012)
        sigs[-1] = sigs[-2]
    start = first
    for k in range(first + 1, last + 2):
        if k == last + 1 or _ids(sigs[k - first]) != _ids(sigs[start - first]):
            same, opp = sigs[start - first]
            out.append(RouteRun("lane", area, lane, nodes[start:k], start, k - 1, same, opp))
            start = k
    return out


#: spacing of the points between two waypoints at which the opposing lanes are looked for [m]
BETWEEN_SAMPLE_M = 8.0
#: the most points between two waypoints (a longer piece is sampled more sparsely)
BETWEEN_SAMPLES_MAX = 16


def _with_opposing_between(graph: LaneGraph, lane: LaneId, pts: np.ndarray,
                           sigs: list[tuple[list, list]]) -> list[tuple[list, list]]:
    """Each waypoint's signature with the opposing lanes seen beside the piece after it: at
    sparse waypoints round a bend the opposing lane projects outside itself or across the
    corner at the waypoints themselves, and the stretch between them ran without one (NQE
    1.2.1-1.2.2 beside 1.1.4-1.1.6: a closure at the corner ended "no opposing lane to turn
    into", campaign seed 3146). Same-direction lanes stay judged at the waypoints."""
    samples: list[np.ndarray] = []
    owner: list[int] = []
    for k in range(len(pts) - 1):
        a, b = pts[k], pts[k + 1]
        # at most BETWEEN_SAMPLES_MAX a piece (a far outlier waypoint made one piece of
        # thousands of km: millions of samples, the fuzz campaign's MLR timed out)
        n = min(int(float(np.hypot(*(b - a))) // BETWEEN_SAMPLE_M), BETWEEN_SAMPLES_MAX)
        for i in range(1, n + 1):
            samples.append(a + (b - a) * (i / (n + 1)))
            owner.append(k)
    if not samples:
        return sigs
    out = [(same, list(opp)) for same, opp in sigs]
    for k, (_, opp) in zip(owner, graph.lanes.beside_each(lane, np.array(samples)),
                           strict=True):
        have = {x for x, _ in out[k][1]}
        out[k][1].extend(o for o in opp if o[0] not in have)
    for _, opp in out:
        opp.sort(key=lambda t: abs(t[1]))
    return out


def _fewer(a: tuple, b: tuple) -> bool:
    """Whether signature ``a`` holds fewer lanes than ``b`` and none that ``b`` lacks."""
    (sa, oa), (sb, ob) = _ids(a), _ids(b)
    return set(sa) <= set(sb) and set(oa) <= set(ob) and (sa, oa) != (sb, ob)


def _ids(sig: tuple) -> tuple:
    same, opp = sig
    return tuple(x for x, _ in same), tuple(x for x, _ in opp)


def _same_visit(graph: LaneGraph, a: RouteRun, b: RouteRun) -> bool:
    if a.kind != b.kind or a.area != b.area:
        return False
    if a.kind == "zone":
        return True
    assert a.lane is not None and b.lane is not None
    return not graph.lanes.are_opposing(a.lane, b.lane)


def run_points(graph: LaneGraph, run: RouteRun) -> np.ndarray:
    """(K, 2) positions of a run's nodes [m]."""
    return graph.xy[[graph.index[n] for n in run.nodes]]


def _visit(graph: LaneGraph, runs: list[RouteRun]) -> SegmentVisit:
    first = runs[0]
    if first.kind == "zone" or first.lane is None:
        return SegmentVisit("zone", first.area, tuple(runs), (), ())
    # lanes beside the stretch actually driven (not every lane of a long segment), in the
    # order of the first run where each appears
    same: list[LaneId] = []
    opp: list[LaneId] = []
    for r in runs:
        same += [x for x, _ in r.same_direction if x not in same]
        opp += [x for x, _ in r.opposing if x not in opp]
    return SegmentVisit("lane", first.area, tuple(runs), tuple(same), tuple(opp))
