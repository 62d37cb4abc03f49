"""The vocabulary of route management: node ids, edges kinds, legs, routes, exclusions, errors.

Every node of the lane graph is a :class:`rndf.WaypointId`: a lane waypoint ``M.N.P``, a zone
perimeter point ``Z.0.k`` or a parking-spot waypoint ``Z.S.k``. All lengths are metres, all
times seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

from rndf import LaneId, WaypointId

NodeId = WaypointId
"""A node of the lane graph (lane waypoint, perimeter point or spot waypoint)."""

Side = Literal["left", "right"]
"""The side of a lane change, seen in the direction of travel."""


class EdgeKind(IntEnum):
    """The kind of a lane-graph edge (stored as a small integer in the edge arrays)."""

    ALONG = 0
    """Between consecutive waypoints of one lane (centreline length)."""
    EXIT = 1
    """An RNDF exit (waypoint or perimeter point to entry waypoint or perimeter point)."""
    LANE_CHANGE = 2
    """Between adjacent same-direction lanes of a segment, at least the minimal lane-change
    distance ahead."""
    ZONE = 3
    """Inside a zone: perimeter to perimeter, perimeter to spot, in and out of a spot."""
    U_TURN = 4
    """An RNDF exit to the adjacent opposing lane of the same segment (a dead end)."""

    @property
    def label(self) -> str:
        """Lower-case name used in JSON and plots (``"lane_change"``)."""
        return self.name.lower()


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose in the map's local frame: x east [m], y north [m], yaw counter-clockwise
    from +x [rad]."""

    x_m: float
    y_m: float
    yaw_rad: float


@dataclass(frozen=True, slots=True)
class LaneStretch:
    """A stretch of one lane between two of its waypoints (inclusive, in travel order).

    Excluding a stretch excludes every waypoint ``first .. last`` of the lane, so no route
    drives along it, changes lanes into or out of it, or exits from or to it.
    """

    first: WaypointId
    last: WaypointId

    def __post_init__(self) -> None:
        if self.first.lane_id != self.last.lane_id or self.first.b == 0:
            raise ValueError(
                f"lane stretch {self.first}..{self.last}: both ends must be waypoints of the "
                "same lane"
            )

    @property
    def lane(self) -> LaneId:
        return self.first.lane_id

    def waypoints(self) -> tuple[WaypointId, ...]:
        """The waypoint ids of the stretch, first to last (either order accepted)."""
        lo, hi = sorted((self.first.c, self.last.c))
        return tuple(WaypointId(self.first.a, self.first.b, k) for k in range(lo, hi + 1))


@dataclass(frozen=True, slots=True)
class Exclusion:
    """Points a route must never pass through (the reroute request of the CIM).

    waypoints: excluded nodes (any node kind); stretches: excluded lane stretches; edges:
    excluded steps ``(from, to)`` between two consecutive waypoints of a lane, the nodes
    themselves staying usable (a closure just past an intersection cuts the lane there while
    the intersection's exits before it and entries after it remain).
    """

    waypoints: frozenset[WaypointId] = frozenset()
    stretches: tuple[LaneStretch, ...] = ()
    edges: frozenset[tuple[WaypointId, WaypointId]] = frozenset()

    @classmethod
    def of(cls, *items: WaypointId | LaneStretch | str) -> Exclusion:
        """Build from waypoint ids, stretches, or strings ``"1.2.3"`` / ``"1.2.3-1.2.6"``."""
        wps: set[WaypointId] = set()
        stretches: list[LaneStretch] = []
        for it in items:
            if isinstance(it, str):
                if "-" in it:
                    a, b = it.split("-", 1)
                    stretches.append(LaneStretch(WaypointId.parse(a), WaypointId.parse(b)))
                else:
                    wps.add(WaypointId.parse(it))
            elif isinstance(it, LaneStretch):
                stretches.append(it)
            else:
                wps.add(WaypointId(*it))
        return cls(frozenset(wps), tuple(stretches))

    def node_ids(self) -> frozenset[WaypointId]:
        """Every excluded node id (waypoints plus the waypoints of the stretches)."""
        out = set(self.waypoints)
        for s in self.stretches:
            out.update(s.waypoints())
        return frozenset(out)

    def __bool__(self) -> bool:
        return bool(self.waypoints or self.stretches or self.edges)

    def __or__(self, other: Exclusion) -> Exclusion:
        return Exclusion(self.waypoints | other.waypoints, self.stretches + other.stretches,
                         self.edges | other.edges)

    def names(self) -> tuple[str, ...]:
        """Everything excluded, for people: waypoints ``1.2.3`` and steps ``1.2.3>1.2.4``."""
        return tuple(sorted(str(w) for w in self.node_ids())) + tuple(
            sorted(f"{a}>{b}" for a, b in self.edges))


NO_EXCLUSION = Exclusion()
"""The empty exclusion (a plain query)."""


@dataclass(frozen=True, slots=True)
class LaneChange:
    """A lane-change edge used by a route.

    from_id / to_id: the waypoints on the old and the new lane; side: left or right;
    lateral_m: lateral offset between the lanes there; longitudinal_m: distance along the new
    lane covered by the change (>= the minimal lane-change distance); length_m: path length.
    """

    from_id: WaypointId
    to_id: WaypointId
    side: Side
    lateral_m: float
    longitudinal_m: float
    length_m: float

    def to_json(self) -> dict[str, object]:
        return {
            "from": str(self.from_id),
            "to": str(self.to_id),
            "side": self.side,
            "lateral_m": round(self.lateral_m, 3),
            "longitudinal_m": round(self.longitudinal_m, 3),
        }


@dataclass(frozen=True, slots=True)
class StartOffset:
    """Where a leg that starts from a pose begins: on ``lane`` at station ``s_m`` [m], joining
    the graph at the leg's first node after ``distance_m`` [m] along the lane."""

    pose: Pose
    lane: LaneId
    s_m: float
    lateral_m: float
    distance_m: float


@dataclass(frozen=True, slots=True)
class Leg:
    """One leg of a route: the shortest path between two consecutive targets.

    index: position in the route (0-based); from_id/to_id: the leg's end nodes (for a pose start
    ``from_id`` is the first waypoint reached, see ``start``); nodes: the path, both ends
    included; kinds: the edge kind of each step (``len(nodes) - 1`` entries); length_m: path
    length including ``start.distance_m``; cost: the Dijkstra objective (metres with penalties
    or seconds, see :class:`~ssti_plan.routing.graph.RoutingParams`); travel_time_s: expected
    time at the MDF speed limits; checkpoint: the MDF checkpoint number the leg ends at, if any.
    """

    index: int
    from_id: WaypointId
    to_id: WaypointId
    nodes: tuple[WaypointId, ...]
    kinds: tuple[EdgeKind, ...]
    length_m: float
    cost: float
    travel_time_s: float
    lane_changes: tuple[LaneChange, ...] = ()
    checkpoint: int | None = None
    start: StartOffset | None = None

    def to_json(self) -> dict[str, object]:
        return {
            "from": str(self.from_id),
            "to": str(self.to_id),
            "length_m": round(self.length_m, 3),
            "path": [str(n) for n in self.nodes],
            "lane_changes": [c.to_json() for c in self.lane_changes],
            "travel_time_s": round(self.travel_time_s, 3),
            "checkpoint": self.checkpoint,
        }


@dataclass(frozen=True)
class Route:
    """A route: its legs in order (a single query has one leg).

    excluded: the exclusion it was planned with; query_s: wall time of the query [s].
    """

    legs: tuple[Leg, ...]
    excluded: Exclusion = field(default_factory=Exclusion)
    query_s: float = 0.0

    @property
    def length_m(self) -> float:
        return sum(leg.length_m for leg in self.legs)

    @property
    def travel_time_s(self) -> float:
        return sum(leg.travel_time_s for leg in self.legs)

    @property
    def cost(self) -> float:
        return sum(leg.cost for leg in self.legs)

    @property
    def nodes(self) -> tuple[WaypointId, ...]:
        """All nodes in order; the shared node between consecutive legs appears once."""
        out: list[WaypointId] = []
        for leg in self.legs:
            out.extend(leg.nodes if not out else leg.nodes[1:])
        return tuple(out)

    @property
    def kinds(self) -> tuple[EdgeKind, ...]:
        """The edge kind of every step of :attr:`nodes`."""
        out: list[EdgeKind] = []
        for leg in self.legs:
            out.extend(leg.kinds)
        return tuple(out)

    @property
    def lane_changes(self) -> tuple[LaneChange, ...]:
        return tuple(c for leg in self.legs for c in leg.lane_changes)

    @property
    def start(self) -> StartOffset | None:
        return self.legs[0].start if self.legs else None


class NoRoute(Exception):
    """No route exists for a leg.

    leg: the leg index (0-based); from_id / to_id: its ends (``from_id`` None for a pose that
    could not be placed on a lane); reason: why.
    """

    def __init__(
        self, leg: int, from_id: WaypointId | None, to_id: WaypointId | None, reason: str
    ) -> None:
        self.leg = leg
        self.from_id = from_id
        self.to_id = to_id
        self.reason = reason
        src = "pose" if from_id is None else str(from_id)
        super().__init__(f"no route for leg {leg} ({src} -> {to_id}): {reason}")
