"""Route queries: one leg, a whole MDF mission, reroutes with excluded points.

:class:`RoutePlanner` holds the (cached) lane graph of one map and answers queries without
rebuilding anything. A query runs Dijkstra on the contracted graph
(:mod:`ssti_plan.routing.contract`) and expands the result to every waypoint.

* A leg goes from a node or a pose (snapped to the nearest lane point with an agreeing heading,
  joining the graph at the next waypoint) to a goal node.
* A mission is the legs between consecutive MDF checkpoints, in order (checkpoints may repeat;
  the same checkpoint twice in a row is a loop back to it); the last checkpoint is the finish.
  Without an explicit start the mission starts at its first checkpoint.
* A reroute is the same query with an :class:`~ssti_plan.routing.types.Exclusion`: the route
  never passes through an excluded waypoint or lane stretch. When no route exists,
  :class:`~ssti_plan.routing.types.NoRoute` names the leg and why.
* Each leg has an expected travel time at the MDF speed limits (per segment and zone, the
  ``default_speed_mps`` elsewhere).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from maneuvers import shortest_lane_change_m
from rndf import Mission, RoadNetwork, WaypointId
from ssti_plan.routing.contract import Engine, NodePath, Unreachable, contracted
from ssti_plan.routing.graph import (
    DEFAULT_PARAMS,
    LaneGraph,
    RoutingParams,
    lane_graph,
    speed_limits_mps,
)
from ssti_plan.routing.locate import DEFAULT_LOCATE, LocateError, LocateParams, Locator
from ssti_plan.routing.types import (
    NO_EXCLUSION,
    EdgeKind,
    Exclusion,
    LaneChange,
    LaneStretch,
    Leg,
    NodeId,
    NoRoute,
    Pose,
    Route,
    StartOffset,
)

DEFAULT_ENGINE: Engine = "scipy"
"""The default shortest-path engine (see the benchmarks in docs/routing.md for why)."""

Start = NodeId | Pose | str


class RoutePlanner:
    """Shortest routes on one map.

    network: the parsed RNDF; params: the cost model; mission: optional MDF (its speed limits
    give the travel times, and the costs for ``objective="time"``); engine: ``"scipy"``
    (``scipy.sparse.csgraph`` Dijkstra), ``"networkx"`` (bidirectional Dijkstra) or ``"astar"``
    (networkx A*); all three give the same costs.
    """

    def __init__(
        self,
        network: RoadNetwork,
        params: RoutingParams = DEFAULT_PARAMS,
        mission: Mission | None = None,
        engine: Engine = DEFAULT_ENGINE,
        locate_params: LocateParams = DEFAULT_LOCATE,
    ) -> None:
        self.network = network
        self.params = params
        self.mission_spec = mission
        self.engine: Engine = engine
        self.graph: LaneGraph = lane_graph(network, params, speed_limits_mps(mission))
        self._locate_params = locate_params
        self._locator: Locator | None = None
        # build the search structures now, so that no query pays for them
        c = contracted(self.graph)
        if engine == "scipy":
            import scipy.sparse.csgraph  # noqa: F401  (its first import takes ~0.1 s)

            c.csr()
            c._csr_t()
            c._csr_rows()
        else:
            import networkx  # noqa: F401

            _ = c.nx
        self.graph.edge_lookup()

    @property
    def locator(self) -> Locator:
        if self._locator is None:
            self._locator = _locator_for(self.graph, self._locate_params)
        return self._locator

    # ---- public queries --------------------------------------------------------------------
    def route(self, start: Start, goal: NodeId | str, exclude: Exclusion = NO_EXCLUSION) -> Route:
        """The shortest route from ``start`` (node, ``"1.2.3"`` or :class:`Pose`) to ``goal``.

        Raises :class:`NoRoute` (leg 0) when there is none, KeyError for an unknown node id.
        """
        t0 = time.perf_counter()
        excl = self._excluded(exclude)
        leg = self._leg(0, start, self._id(goal), excl, None, cut=self._cut(exclude))
        return Route((leg,), exclude, time.perf_counter() - t0)

    reroute = route
    """A reroute is a route with excluded points (kept as a name for the CIM's request)."""

    def mission(
        self,
        mission: Mission | Sequence[int] | None = None,
        start: Start | None = None,
        exclude: Exclusion = NO_EXCLUSION,
        first_checkpoint: int = 0,
        on_leg: Callable[[int, int], None] | None = None,
    ) -> Route:
        """Route the mission's checkpoints in order (the planner's MDF when ``mission`` is
        None). ``start`` None: from the first checkpoint (``first_checkpoint`` lets a reroute
        resume at a later one: legs then go from ``start`` to checkpoint ``first_checkpoint``
        and on). ``on_leg(done, total)`` is called after each leg (progress of a long
        mission). Raises :class:`NoRoute` naming the first leg without a route."""
        t0 = time.perf_counter()
        cps = self._checkpoints(mission)
        if not cps:
            raise ValueError("the mission has no checkpoints")
        if not 0 <= first_checkpoint < len(cps):
            raise ValueError(f"first_checkpoint {first_checkpoint} outside 0..{len(cps) - 1}")
        targets = [(cp, self._checkpoint_node(cp)) for cp in cps[first_checkpoint:]]
        excl = self._excluded(exclude)
        cut = self._cut(exclude)
        legs: list[Leg] = []
        cur: Start
        if start is None:
            cur = targets[0][1]
            targets = targets[1:]
        else:
            cur = start
        for cp, node in targets:
            # the same checkpoint twice in a row is a loop; a start already at the first
            # target is a leg of length 0
            leg = self._leg(len(legs), cur, node, excl, cp, loop=bool(legs) or start is None,
                            cut=cut)
            legs.append(leg)
            cur = node
            if on_leg is not None:
                on_leg(len(legs), len(targets))
        if not legs:  # a one-checkpoint mission without a start: nothing to drive
            node = self._checkpoint_node(cps[first_checkpoint])
            legs.append(Leg(0, node, node, (node,), (), 0.0, 0.0, 0.0, (), cps[first_checkpoint]))
        return Route(tuple(legs), exclude, time.perf_counter() - t0)

    # ---- internals -------------------------------------------------------------------------
    def _id(self, node: NodeId | str) -> WaypointId:
        wid = WaypointId.parse(node) if isinstance(node, str) else WaypointId(*node)
        self.graph.node(wid)  # KeyError naming it when absent
        return wid

    def _checkpoints(self, mission: Mission | Sequence[int] | None) -> list[int]:
        if mission is None:
            if self.mission_spec is None:
                raise ValueError("no mission: give an MDF or a list of checkpoint numbers")
            mission = self.mission_spec
        return list(mission.checkpoints if isinstance(mission, Mission) else mission)

    def _checkpoint_node(self, cp: int) -> WaypointId:
        try:
            return self.network.checkpoint(cp)
        except KeyError:
            raise KeyError(f"checkpoint {cp} is not in RNDF {self.network.name!r}") from None

    def _excluded(self, exclude: Exclusion) -> frozenset[int]:
        out = set()
        ids = set(exclude.waypoints)
        for st in exclude.stretches:
            ids.update(self._stretch_nodes(st))
        for wid in ids:
            i = self.graph.index.get(wid)
            if i is None:
                raise KeyError(f"excluded waypoint {wid} is not in RNDF {self.network.name!r}")
            out.add(i)
        return frozenset(out)

    def _cut(self, exclude: Exclusion) -> frozenset[tuple[int, int]]:
        """The excluded steps as node-index pairs (KeyError naming an unknown waypoint, or a
        pair that is not a step of the graph)."""
        out = set()
        g = self.graph
        for a, b in exclude.edges:
            ia, ib = g.index.get(a), g.index.get(b)
            if ia is None or ib is None:
                raise KeyError(f"excluded step {a}>{b} is not in RNDF {self.network.name!r}")
            out.add((ia, ib))
        return frozenset(out)

    def _stretch_nodes(self, st: LaneStretch) -> tuple[WaypointId, ...]:
        """The waypoints of a stretch by their positions in the lane's list (file order),
        so lanes numbered 1, 5, 9 or out of order exclude exactly what lies between."""
        try:
            poly = self.graph.lanes.polyline(st.lane)
            i, j = sorted((poly.index_of(st.first), poly.index_of(st.last)))
        except KeyError:
            raise KeyError(f"excluded stretch {st.first}-{st.last} is not on a lane of RNDF "
                           f"{self.network.name!r}") from None
        return poly.ids[i:j + 1]

    def _leg(self, index: int, start: Start, goal: WaypointId, excl: frozenset[int],
             checkpoint: int | None, loop: bool = False,
             cut: frozenset[tuple[int, int]] = frozenset()) -> Leg:
        g = self.graph
        t = g.index[goal]
        offset: StartOffset | None = None
        if isinstance(start, Pose):
            try:
                loc = self.locator.locate(start.x_m, start.y_m, start.yaw_rad)
            except LocateError as exc:
                raise NoRoute(index, None, goal, str(exc)) from None
            offset = StartOffset(start, loc.lane, loc.s_m, loc.lateral_m, loc.to_next_m)
            s_id = loc.next_id
            if (self.graph.index[loc.prev_id], self.graph.index[s_id]) in cut:
                raise NoRoute(index, None, goal, f"the car stands on the cut step "
                                                 f"{loc.prev_id}>{s_id}")
        else:
            s_id = self._id(start)
        s = g.index[s_id]
        try:
            if s == t and loop and offset is None:
                path = self._loop(s, excl, cut)
            else:
                path = contracted(g).shortest(s, t, excl, self.engine, cut=cut)
        except Unreachable as exc:
            alt = None
            if isinstance(start, Pose) and offset is not None:
                alt = self._via_neighbour(start, loc, t, excl, cut)
            if alt is None:
                raise NoRoute(index, s_id if offset is None else None, goal,
                              exc.reason) from None
            offset, path = alt
        return self._make_leg(index, path, checkpoint, offset)

    def _via_neighbour(self, pose: Pose, loc: Any, t: int, excl: frozenset[int],
                       cut: frozenset[tuple[int, int]]) -> tuple[StartOffset, NodePath] | None:
        """From a pose whose own lane has no way on (its next waypoint excluded: a blockage
        ahead of the car), a lane change from the pose into an adjacent same-direction lane:
        the leg starts at that lane's first waypoint at least the shortest lane change
        (the one lane-change model's) ahead of the car, the cheapest of the lanes that have a
        route. None when there is none."""
        g = self.graph
        lanes = g.lanes
        try:
            left, right = lanes.neighbours_at(loc.lane)
        except KeyError:
            return None
        k = int(loc.piece)
        best: tuple[float, StartOffset, NodePath] | None = None
        xy = np.array([[pose.x_m, pose.y_m]])
        for other, mask in (*left, *right):
            near = mask[max(min(k, len(mask) - 1), 0)] or mask[min(k + 1, len(mask) - 1)]
            if not near:
                continue
            pb = lanes.polyline(other)
            s_b, lat_b, _, _, clamped = pb.project_many(xy)
            if bool(clamped[0]):
                continue  # the car stands beside the neighbour's start or end, not along it
            sb, lat = float(s_b[0]), float(lat_b[0])
            need = shortest_lane_change_m(lat, g.params.min_turn_radius_m)
            for j in range(int(np.searchsorted(pb.stations, sb + need - 1e-9)), len(pb)):
                node = g.index[pb.ids[j]]
                if node in excl:
                    continue
                try:
                    path = contracted(g).shortest(node, t, excl, self.engine, cut=cut)
                except Unreachable:
                    break
                dist = float(pb.stations[j] - sb)
                cost = path.cost + dist
                if best is None or cost < best[0]:
                    best = (cost, StartOffset(pose, other, sb, lat, dist), path)
                break
        return None if best is None else (best[1], best[2])

    def _loop(self, s: int, excl: frozenset[int],
              cut: frozenset[tuple[int, int]] = frozenset()) -> NodePath:
        """Leave ``s`` and come back: the cheapest cycle through ``s``."""
        g = self.graph
        best: NodePath | None = None
        reasons = []
        for (a, b), e in _out_edges(g, s):
            if b in excl or (a, b) in cut:
                continue
            try:
                p = contracted(g).shortest(b, s, excl, self.engine, cut=cut)
            except Unreachable as exc:
                reasons.append(exc.reason)
                continue
            c = float(g.cost[e]) + p.cost
            if best is None or c < best.cost:
                best = NodePath((a, *p.nodes), c)
        if best is None:
            raise Unreachable(f"no way to leave {g.ids[s]} and come back to it"
                              + (f" ({reasons[0]})" if reasons else ""))
        return best

    def _make_leg(self, index: int, path: NodePath, checkpoint: int | None,
                  offset: StartOffset | None) -> Leg:
        g = self.graph
        lookup = g.edge_lookup()
        ids = g.ids
        kinds: list[EdgeKind] = []
        changes: list[LaneChange] = []
        length = 0.0
        tt = 0.0
        for u, v in zip(path.nodes, path.nodes[1:], strict=False):
            e = lookup[(u, v)]
            k = EdgeKind(int(g.kind[e]))
            kinds.append(k)
            ln = float(g.length_m[e])
            length += ln
            tt += ln / g.speed_mps(int(g.edge_area[e]))
            if k is EdgeKind.LANE_CHANGE:
                a, b = ids[u], ids[v]
                side = "left" if g.lateral_m[e] > 0 else "right"
                changes.append(LaneChange(a, b, side, abs(float(g.lateral_m[e])),
                                          float(g.longitudinal_m[e]), ln))
        cost = path.cost
        if offset is not None:
            length += offset.distance_m
            tt += offset.distance_m / g.speed_mps(offset.lane.segment)
            cost += offset.distance_m * (1.0 if g.params.objective == "distance"
                                         else 1.0 / g.speed_mps(offset.lane.segment))
        nodes = tuple(ids[i] for i in path.nodes)
        return Leg(index=index, from_id=nodes[0], to_id=nodes[-1], nodes=nodes,
                   kinds=tuple(kinds), length_m=length, cost=cost, travel_time_s=tt,
                   lane_changes=tuple(changes), checkpoint=checkpoint, start=offset)


def _out_edges(g: LaneGraph, s: int):
    """((s, v), edge position) of every edge leaving node ``s``."""
    import numpy as np

    for e in np.flatnonzero(g.src == s).tolist():
        yield (s, int(g.dst[e])), e


def _locator_for(g: LaneGraph, params: LocateParams) -> Locator:
    return g.cached(f"locator:{params!r}", lambda: Locator(g.lanes, params))

