"""The lane graph of a road network: nodes, edges, the cost model; built once per map and cached.

Nodes are every lane waypoint, zone perimeter point and parking-spot waypoint (a
:class:`~ssti_plan.routing.types.NodeId`). Edges (:class:`~ssti_plan.routing.types.EdgeKind`):

* ``along``: consecutive waypoints of a lane; length = the centreline piece.
* ``exit``: an RNDF exit. Between lane waypoints the length is the Dubins path (the shortest
  path at the minimum turn radius) from the exit waypoint's arriving heading to the entry
  waypoint's leaving heading; to or from a perimeter point (no heading) the straight distance.
  A turn (heading change above ``straight_tolerance_rad``) adds ``turn_penalty_m``. An exit
  whose ends coincide (within ``JOIN_TOLERANCE_M``: a lanelet map's lane joining the next)
  is a join: its straight distance, no penalty.
* ``u_turn``: an RNDF exit to an opposing lane of the same segment (a dead end); Dubins length
  plus ``u_turn_penalty_m``. No U-turn edges are invented where the RNDF has none.
* ``lane_change``: from every waypoint of a lane to the first waypoint of the adjacent
  same-direction lane at least the minimal lane-change distance ahead. That distance is the
  longitudinal extent of two opposite arcs at the minimum turn radius covering the lateral
  offset measured there (:func:`~ssti_plan.routing.turns.lane_change_geometry`); the length is
  the surplus straight plus the arcs; ``lane_change_penalty_m`` is added. A map that lists its
  lane changes (:func:`listed_lane_changes`: imported Lanelet2 / CommonRoad maps) gets only
  those.
* ``zone``: perimeter point to every other perimeter point and to every spot's entry, spot
  entry back to every perimeter point, and in and out of a spot (entry <-> centre): straight
  distance times ``zone_factor`` (>= 1).

Cost (the Dijkstra weight) of an edge: with ``objective="distance"`` the length plus its penalty
[m]; with ``objective="time"`` that sum divided by the speed limit of the segment or zone the
edge lies in [s] (the destination's for an exit). Every cost is >= the straight-line distance
between the edge's ends (divided by the fastest speed for ``time``), which makes the Euclidean
A* heuristic admissible. Parallel edges (e.g. an exit that duplicates an along edge) are reduced
to the cheapest.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rndf import LaneId, Mission, RoadNetwork, WaypointId
from ssti_plan.routing.lanes import LaneTable, heading_difference_rad
from ssti_plan.routing.turns import dubins_length, lane_change_geometry
from ssti_plan.routing.types import EdgeKind, NodeId

if TYPE_CHECKING:
    import networkx as nx
    import scipy.sparse as sp


MPH_TO_MPS = 0.44704
JOIN_TOLERANCE_M = 0.05
"""An exit whose ends are closer than this is a join of two lanes, not a turn [m]."""


@dataclass(frozen=True)
class RoutingParams:
    """The routing cost model (all penalties in metres of extra driving).

    min_turn_radius_m: the vehicle's minimum turn radius (Dubins exits, two-arc lane changes).
    turn_penalty_m: added to an exit whose heading changes by more than
        ``straight_tolerance_rad`` (prefers going straight through intersections).
    straight_tolerance_rad: exits turning less than this count as straight.
    lane_change_penalty_m: added to every lane change.
    u_turn_penalty_m: added to every RNDF U-turn exit.
    zone_factor: zone distances are straight lines times this (>= 1: paths in a zone are
        never shorter than straight).
    objective: ``"distance"`` (metres) or ``"time"`` (seconds at the MDF speed limits).
    default_speed_mps: speed where the MDF gives no maximum [m/s] (travel times, ``time``).
    default_lane_width_m: lane width where the RNDF gives none [m].
    """

    min_turn_radius_m: float = 6.0
    turn_penalty_m: float = 10.0
    straight_tolerance_rad: float = math.radians(30.0)
    lane_change_penalty_m: float = 5.0
    u_turn_penalty_m: float = 50.0
    zone_factor: float = 1.2
    objective: Literal["distance", "time"] = "distance"
    default_speed_mps: float = 10.0 * MPH_TO_MPS
    default_lane_width_m: float = 3.66

    def __post_init__(self) -> None:
        checks = {
            "min_turn_radius_m": self.min_turn_radius_m > 0,
            "turn_penalty_m": self.turn_penalty_m >= 0,
            "straight_tolerance_rad": 0 <= self.straight_tolerance_rad <= math.pi,
            "lane_change_penalty_m": self.lane_change_penalty_m >= 0,
            "u_turn_penalty_m": self.u_turn_penalty_m >= 0,
            "zone_factor": self.zone_factor >= 1.0,
            "objective": self.objective in ("distance", "time"),
            "default_speed_mps": self.default_speed_mps > 0,
            "default_lane_width_m": self.default_lane_width_m > 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(
                f"RoutingParams: invalid {', '.join(f'{k}={getattr(self, k)!r}' for k in bad)} "
                "(penalties >= 0, zone_factor >= 1, radius/speed/width > 0, objective "
                "'distance' or 'time')"
            )

    @classmethod
    def from_vehicle(cls, vehicle: Any, **overrides: Any) -> RoutingParams:
        """Take the minimum turn radius from a vehicle config (``min_turn_radius_m``)."""
        return cls(min_turn_radius_m=float(vehicle.min_turn_radius_m), **overrides)


DEFAULT_PARAMS = RoutingParams()
"""The default cost model."""


def speed_limits_mps(mission: Mission | None) -> dict[int, float]:
    """The MDF's maximum speed per segment/zone id [m/s] (ids without a maximum omitted)."""
    if mission is None:
        return {}
    return {s.id: s.max_mps for s in mission.speed_limits if s.max_mps}


NODE_LANE, NODE_PERIMETER, NODE_SPOT = 0, 1, 2


@dataclass(eq=False)
class LaneGraph:
    """The lane graph of one network (build with :func:`lane_graph`, which caches).

    ids: node ids, index ``i`` is node ``ids[i]``; index: the inverse; xy: (N, 2) node
    positions [m]; node_kind: (N,) ``NODE_LANE`` / ``NODE_PERIMETER`` / ``NODE_SPOT``;
    area: (N,) the segment or zone number of each node.
    Edge arrays (E,), one entry per (src, dst) pair: src, dst, length_m, penalty_m, cost, kind
    (:class:`EdgeKind` values), area (segment/zone used for speed), lateral_m (signed offset of
    the new lane, left positive) and longitudinal_m (lane changes only, NaN otherwise).
    warnings: problems skipped while building (exits to unknown waypoints, ...).
    """

    network: RoadNetwork
    params: RoutingParams
    lanes: LaneTable
    ids: tuple[NodeId, ...]
    index: dict[NodeId, int]
    xy: np.ndarray
    node_kind: np.ndarray
    area: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    length_m: np.ndarray
    penalty_m: np.ndarray
    cost: np.ndarray
    kind: np.ndarray
    edge_area: np.ndarray
    lateral_m: np.ndarray
    longitudinal_m: np.ndarray
    speed_limits_mps: dict[int, float]
    warnings: tuple[str, ...] = ()
    duplicates_dropped: int = 0
    _lazy: dict[str, Any] = field(default_factory=dict, repr=False)
    _lock: threading.RLock = field(default_factory=threading.RLock, repr=False)

    # ---- sizes and lookups ---------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return len(self.ids)

    @property
    def n_edges(self) -> int:
        return len(self.src)

    def node(self, wid: NodeId | str) -> int:
        """Index of node ``wid``; KeyError naming it when the map has no such node."""
        key = WaypointId.parse(wid) if isinstance(wid, str) else WaypointId(*wid)
        try:
            return self.index[key]
        except KeyError:
            raise KeyError(f"no waypoint {key} in the lane graph of {self.network.name!r}") from None

    def edge_lookup(self) -> dict[tuple[int, int], int]:
        """(src, dst) -> edge position (built once on first use)."""
        return self.cached("edge_lookup", self._build_edge_lookup)

    def _build_edge_lookup(self) -> dict[tuple[int, int], int]:
        return {(int(a), int(b)): k for k, (a, b) in enumerate(zip(self.src, self.dst, strict=True))}

    def edge(self, u: NodeId, v: NodeId) -> int:
        """Position of the edge ``u -> v`` in the edge arrays; KeyError when there is none."""
        try:
            return self.edge_lookup()[(self.node(u), self.node(v))]
        except KeyError:
            raise KeyError(f"no edge {u} -> {v}") from None

    def speed_mps(self, area: int) -> float:
        """The speed limit of segment/zone ``area`` (the default where the MDF gives none)."""
        return self.speed_limits_mps.get(int(area), self.params.default_speed_mps)

    @property
    def max_speed_mps(self) -> float:
        """The fastest speed of any edge [m/s] (scales the A* heuristic for ``time``)."""
        return max([self.params.default_speed_mps, *self.speed_limits_mps.values()])

    def heuristic_scale(self) -> float:
        """Cost per straight-line metre that never overestimates (1 or 1 / max speed)."""
        return 1.0 if self.params.objective == "distance" else 1.0 / self.max_speed_mps

    # ---- derived views, built once on first use --------------------------------------------
    def cached(self, key: str, build: Any) -> Any:
        """A derived view built once by ``build()`` on first request (thread-safe)."""
        val = self._lazy.get(key)
        if val is None:
            with self._lock:
                val = self._lazy.get(key)
                if val is None:
                    val = build()
                    self._lazy[key] = val
        return val

    @property
    def nx(self) -> nx.DiGraph:
        """The full graph as a networkx ``DiGraph`` on :data:`NodeId` nodes; edge attributes
        ``weight`` (the cost), ``length_m``, ``kind`` (:class:`EdgeKind`); node attribute
        ``xy``."""
        return self.cached("nx", self._build_nx)

    def _build_nx(self) -> nx.DiGraph:
        import networkx as nx

        g = nx.DiGraph()
        ids = self.ids
        g.add_nodes_from((ids[i], {"xy": (float(x), float(y))})
                         for i, (x, y) in enumerate(self.xy.tolist()))
        g.add_edges_from(
            (ids[a], ids[b], {"weight": w, "length_m": ln, "kind": EdgeKind(k)})
            for a, b, w, ln, k in zip(self.src.tolist(), self.dst.tolist(), self.cost.tolist(),
                                      self.length_m.tolist(), self.kind.tolist(), strict=True)
        )
        return g

    @property
    def csr(self) -> sp.csr_matrix:
        """The full graph as a scipy CSR matrix of costs (edges are unique, so no summing)."""
        return self.cached("csr", self._build_csr)

    def _build_csr(self) -> sp.csr_matrix:
        import scipy.sparse as sp

        n = self.n_nodes
        return sp.csr_matrix((self.cost, (self.src, self.dst)), shape=(n, n))


# ---- building ------------------------------------------------------------------------------
class _EdgeBuf:
    def __init__(self) -> None:
        self.src: list[int] = []
        self.dst: list[int] = []
        self.length: list[float] = []
        self.penalty: list[float] = []
        self.kind: list[int] = []
        self.area: list[int] = []
        self.lat: list[float] = []
        self.lon: list[float] = []

    def add(self, a: int, b: int, length: float, penalty: float, kind: EdgeKind, area: int,
            lat: float = math.nan, lon: float = math.nan) -> None:
        if a == b:
            return
        self.src.append(a)
        self.dst.append(b)
        self.length.append(length)
        self.penalty.append(penalty)
        self.kind.append(int(kind))
        self.area.append(area)
        self.lat.append(lat)
        self.lon.append(lon)


def build_lane_graph(
    network: RoadNetwork,
    params: RoutingParams = DEFAULT_PARAMS,
    speed_limits: Mapping[int, float] | None = None,
) -> LaneGraph:
    """Build the lane graph (uncached; prefer :func:`lane_graph`)."""
    lanes = LaneTable.build(network, params.default_lane_width_m)
    ids: list[NodeId] = []
    kinds: list[int] = []
    for lane in network.lanes():
        for w in lane.waypoints:
            ids.append(w.id)
            kinds.append(NODE_LANE)
    for zone in network.zones:
        for p in zone.perimeter.points:
            ids.append(p.id)
            kinds.append(NODE_PERIMETER)
        for spot in zone.spots:
            for w in spot.waypoints:
                ids.append(w.id)
                kinds.append(NODE_SPOT)
    index = {w: i for i, w in enumerate(ids)}
    xy = np.array([(p.x_m, p.y_m) for p in _points(network)], dtype=float).reshape(-1, 2)
    area = np.array([w.a for w in ids], dtype=np.int64)
    warnings: list[str] = []
    buf = _EdgeBuf()
    R = params.min_turn_radius_m

    def dist(a: int, b: int) -> float:
        return float(math.hypot(xy[b, 0] - xy[a, 0], xy[b, 1] - xy[a, 1]))

    # along
    for lane in network.lanes():
        base = index[lane.waypoints[0].id] if lane.waypoints else 0
        for k in range(len(lane.waypoints) - 1):
            buf.add(base + k, base + k + 1, dist(base + k, base + k + 1), 0.0, EdgeKind.ALONG,
                    lane.id.segment)
    # exits (lane and perimeter)
    for ex in network.exits():
        a = index.get(ex.from_id)
        b = index.get(ex.to_id)
        if a is None or b is None:
            missing = ex.from_id if a is None else ex.to_id
            warnings.append(f"line {ex.line}: exit {ex.from_id} -> {ex.to_id} skipped: "
                            f"no waypoint {missing}")
            continue
        fa, fb = ex.from_id, ex.to_id
        if dist(a, b) <= JOIN_TOLERANCE_M:
            # a join: the next lane starts where this one ends (Lanelet2 and CommonRoad maps);
            # any turn is in the lanes' own shape, and a Dubins path between one point's two
            # headings would be a loop the car never drives
            buf.add(a, b, dist(a, b), 0.0, EdgeKind.EXIT, fb.a)
            continue
        if kinds[a] == NODE_LANE and kinds[b] == NODE_LANE:
            pa, pb = lanes.polyline(fa.lane_id), lanes.polyline(fb.lane_id)
            h0 = pa.heading_in(pa.index_of(fa))
            h1 = pb.heading_out(pb.index_of(fb))
            length = max(dubins_length(xy[a, 0], xy[a, 1], h0, xy[b, 0], xy[b, 1], h1, R),
                         dist(a, b))
            if lanes.are_opposing(fa.lane_id, fb.lane_id):
                buf.add(a, b, length, params.u_turn_penalty_m, EdgeKind.U_TURN, fb.a)
                continue
            turn = heading_difference_rad(h1, h0) > params.straight_tolerance_rad
            buf.add(a, b, length, params.turn_penalty_m if turn else 0.0, EdgeKind.EXIT, fb.a)
        else:
            buf.add(a, b, dist(a, b), 0.0, EdgeKind.EXIT, fb.a)
    # lane changes (to the adjacent same-direction lane on each side, waypoint by waypoint;
    # only the listed ones on a map that lists them)
    listed = listed_lane_changes(network)
    for lid in lanes.relations:
        pa = lanes.polyline(lid)
        base = index[pa.ids[0]]
        left, right = lanes.neighbours_at(lid)
        for other, mask in (*left, *right):
            if listed is not None and other not in listed.get(lid, ()):
                continue
            pb = lanes.polyline(other)
            obase = index[pb.ids[0]]
            s, lat, _, _, _ = pb.project_many(pa.xy)
            for i in np.flatnonzero(mask).tolist():
                geo = lane_change_geometry(float(lat[i]), R)
                j = int(np.searchsorted(pb.stations, s[i] + geo.longitudinal_m - 1e-9))
                if j >= len(pb):
                    continue
                along = float(pb.stations[j] - s[i])
                length = max(geo.path_length_m(along), dist(base + i, obase + j))
                buf.add(base + i, obase + j, length, params.lane_change_penalty_m,
                        EdgeKind.LANE_CHANGE, lid.segment, -float(lat[i]), along)
    # zones
    f = params.zone_factor
    for zone in network.zones:
        per = [index[p.id] for p in zone.perimeter.points]
        for a in per:
            for b in per:
                if a != b:
                    buf.add(a, b, dist(a, b) * f, 0.0, EdgeKind.ZONE, zone.id)
        for spot in zone.spots:
            sp_ids = [index[w.id] for w in spot.waypoints]
            if not sp_ids:
                continue
            entry = sp_ids[0]
            for a in per:
                buf.add(a, entry, dist(a, entry) * f, 0.0, EdgeKind.ZONE, zone.id)
                buf.add(entry, a, dist(entry, a) * f, 0.0, EdgeKind.ZONE, zone.id)
            for u, v in zip(sp_ids, sp_ids[1:], strict=False):
                buf.add(u, v, dist(u, v), 0.0, EdgeKind.ZONE, zone.id)
                buf.add(v, u, dist(v, u), 0.0, EdgeKind.ZONE, zone.id)

    limits = dict(speed_limits or {})
    src = np.asarray(buf.src, dtype=np.int64)
    dst = np.asarray(buf.dst, dtype=np.int64)
    length_m = np.asarray(buf.length, dtype=float)
    penalty = np.asarray(buf.penalty, dtype=float)
    e_area = np.asarray(buf.area, dtype=np.int64)
    if params.objective == "time":
        speeds = np.array([limits.get(int(z), params.default_speed_mps) for z in e_area.tolist()])
        cost = (length_m + penalty) / np.maximum(speeds, 1e-6)
    else:
        cost = length_m + penalty
    # reduce parallel edges to the cheapest
    n = len(ids)
    key = src * max(n, 1) + dst
    order = np.lexsort((cost, key))
    keep = order[np.concatenate(([True], key[order][1:] != key[order][:-1]))] if len(order) else order
    keep.sort()
    g = LaneGraph(
        network=network, params=params, lanes=lanes, ids=tuple(ids), index=index, xy=xy,
        node_kind=np.asarray(kinds, dtype=np.int8), area=area,
        src=src[keep], dst=dst[keep], length_m=length_m[keep], penalty_m=penalty[keep],
        cost=cost[keep], kind=np.asarray(buf.kind, dtype=np.int8)[keep], edge_area=e_area[keep],
        lateral_m=np.asarray(buf.lat)[keep], longitudinal_m=np.asarray(buf.lon)[keep],
        speed_limits_mps=limits, warnings=tuple(warnings),
        duplicates_dropped=int(len(src) - len(keep)),
    )
    for arr in (g.xy, g.src, g.dst, g.length_m, g.penalty_m, g.cost, g.kind, g.edge_area,
                g.lateral_m, g.longitudinal_m, g.area, g.node_kind):
        arr.setflags(write=False)
    return g


def listed_lane_changes(network: RoadNetwork) -> dict[LaneId, frozenset[LaneId]] | None:
    """The lane changes a map allows, when it lists them: the network extension
    ``lane_changes listed`` and, per lane, ``lane_change_to M.N`` extensions naming the lanes a
    change from it may end on (maps imported from Lanelet2 or CommonRoad, whose traffic rules
    say where a change is allowed; :mod:`ssti_plan.interop`). None for a map that lists none
    (an RNDF): then every adjacent same-direction lane of the segment may be changed onto."""
    if not any(e.keyword == "lane_changes" and e.values[:1] == ("listed",)
               for e in network.extensions):
        return None
    out: dict[LaneId, frozenset[LaneId]] = {}
    for lane in network.lanes():
        to = [LaneId.parse(e.values[0]) for e in lane.extensions
              if e.keyword == "lane_change_to" and e.values]
        if to:
            out[lane.id] = frozenset(to)
    return out


def _points(network: RoadNetwork):
    for lane in network.lanes():
        yield from lane.waypoints
    for zone in network.zones:
        yield from zone.perimeter.points
        for spot in zone.spots:
            yield from spot.waypoints


# ---- the per-map cache ---------------------------------------------------------------------
#: graphs kept for reuse by later planners of the same network (least recently used first
#: out). A cached graph refers to its network, so the cache holds both alive: it must be
#: bounded, or every map a long-running service ever loaded would stay in memory.
CACHE_SIZE = 8
_CACHE: OrderedDict[tuple[int, RoutingParams, tuple[tuple[int, float], ...]],
                    tuple[weakref.ref, LaneGraph]] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def lane_graph(
    network: RoadNetwork,
    params: RoutingParams = DEFAULT_PARAMS,
    speed_limits: Mapping[int, float] | None = None,
) -> LaneGraph:
    """The lane graph of ``network``, built on first request and cached per network object and
    parameters (speed limits only matter, and only key the cache, for ``objective="time"``).
    The cache keeps the :data:`CACHE_SIZE` most recently used graphs; a planner holding a
    graph keeps it alive on its own."""
    limits = dict(speed_limits or {})
    lkey = tuple(sorted(limits.items())) if params.objective == "time" else ()
    key = (id(network), params, lkey)
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None and hit[0]() is network:
            _CACHE.move_to_end(key)
            g = hit[1]
            if params.objective == "distance" and limits and limits != g.speed_limits_mps:
                g = _with_limits(g, limits)
            return g
    g = build_lane_graph(network, params, limits)
    with _CACHE_LOCK:
        _CACHE[key] = (weakref.ref(network), g)
        _CACHE.move_to_end(key)
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return g


def drop_cached(network: RoadNetwork) -> None:
    """Forget the cached graphs of ``network`` (a service evicting a map frees it at once)."""
    with _CACHE_LOCK:
        for key in [k for k, (ref, _) in _CACHE.items() if ref() is network]:
            del _CACHE[key]


def _with_limits(g: LaneGraph, limits: dict[int, float]) -> LaneGraph:
    """A view of a distance-objective graph with other speed limits (for travel times only):
    shares every array and the lazily built views."""
    from dataclasses import replace

    return replace(g, speed_limits_mps=limits, _lazy=g._lazy, _lock=g._lock)
