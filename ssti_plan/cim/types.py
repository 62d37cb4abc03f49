"""The CIM's inputs and outputs: its view of the ego and of the tracked objects per MLR lane,
its state between ticks, and its decision (all frozen).

Coordinates. Every object is given *per MLR lane* in route coordinates: ``s_back_m`` and
``s_front_m`` are the positions of the object's rear and front ends along the route's
direction of travel, measured from the ego's rear axle projected onto that lane (0 = abreast
the ego's rear axle, positive = ahead). For an opposing lane this is still the route's
direction (its own stations run the other way). ``speed_mps`` is the object's speed along the
route direction: positive when it drives the way the route goes, negative when it comes
towards the ego (an approaching mover in an opposing lane).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

from rndf import LaneId, WaypointId
from ssti_plan.messages import BehaviorKind, TurnSignal

Side = Literal["left", "right"]


@dataclass(frozen=True)
class SeenObject:
    """One tracked object placed on one MLR lane (an object overlapping two lanes appears once
    per lane).

    id: track id; lane: MLR lane index; s_back_m / s_front_m: its rear / front end in route
    coordinates from the ego's rear axle [m] (s_back <= s_front); speed_mps: along the route
    direction [m/s]; moving: the tracker's static/moving class.
    """

    id: str
    lane: int
    s_back_m: float
    s_front_m: float
    speed_mps: float
    moving: bool

    def __post_init__(self) -> None:
        for name in ("s_back_m", "s_front_m", "speed_mps"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"SeenObject {self.id!r}: {name} must be finite")
        if self.s_back_m > self.s_front_m:
            raise ValueError(f"SeenObject {self.id!r}: s_back_m {self.s_back_m} > s_front_m "
                             f"{self.s_front_m}")


@dataclass(frozen=True)
class CimEgo:
    """The ego as the CIM sees it: MLR lane index, rear-axle station on that lane's own
    centreline [m], speed [m/s] (signed: negative in reverse), time [s]."""

    lane: int
    s_m: float
    v_mps: float
    t_s: float = 0.0


@dataclass(frozen=True)
class CimWorld:
    """The fused objects (per MLR lane), the desired speed here [m/s] (the MDF limit) and
    whether the lower nodes finished the run of the current behaviour (``maneuver_done``:
    the back-up or the turnaround has ended at rest). ``unconfirmed``: objects whose tracks
    are too young to be classified static or moving; they are not acted on, except that a
    turnaround waits for one in an opposing lane. ``stalled_id``: the object the ego has
    stood behind, at rest, for longer than ``stopped_lead_timeout_s``: a blockage whatever
    its class; ``stalled_gap_m``: its gap ahead of the front bumper along the car's path [m].
    ``changing``: the lower nodes are driving a lane change the CIM ordered (its
    plan was made); until then a change back is re-checked for its gap every tick.
    ``turn_remaining_s``: during a turnaround, the time the moves not yet finished take
    (None: unknown) [s]. ``unplannable``: RNDF lanes the lower nodes could not plan a lane
    change into from where the car stands (they count as blocked). ``next_entry``: objects on
    the same-direction lanes of the route's next group (the road the route turns into), with
    stations from that lane's entry [m] (``s_back_m`` 0 = at the entry), up to
    ``ENTRY_VIEW_M`` after it: a barrier just after the exit is seen before turning in.
    ``room_behind_m``: how far behind its rear bumper the car may be moved (backing up,
    turning around) before it passes the mission's next checkpoint on an opposing lane
    (:func:`~ssti_plan.cim.lanes.checkpoint_room_behind_m`) [m]."""

    objects: tuple[SeenObject, ...] = ()
    desired_speed_mps: float = 10.0
    maneuver_done: bool = False
    unconfirmed: tuple[SeenObject, ...] = ()
    stalled_id: str | None = None
    stalled_gap_m: float | None = None
    changing: bool = False
    turn_remaining_s: float | None = None
    unplannable: tuple[LaneId, ...] = ()
    next_entry: tuple[SeenObject, ...] = ()
    room_behind_m: float = math.inf

    def in_lane(self, mlr_lane: int) -> tuple[SeenObject, ...]:
        return tuple(o for o in self.objects if o.lane == mlr_lane)


class CimMode(StrEnum):
    """What the CIM is in the middle of."""

    ROUTE = "route"            # following the route (route lane changes by Basic Mobility)
    AVOID = "avoid"            # obstacle lane change (decisions 1, 2) and driving past it
    PASS = "pass"              # passing a slower mover (decision 4)
    ABORT = "abort"            # aborting a pass (decision 5)
    RETURN = "return"          # changing back into the home lane after a pass / avoidance
    FOLLOW = "follow"          # following a slower mover with ACC (decision 4)
    BACK_UP = "back_up"        # backing up to see and gain room (decision 6)
    WAIT = "wait"              # waiting for the opposing lanes to clear (decision 6)
    TURNAROUND = "turnaround"  # U-turn or K-turn in progress (decision 6)
    REROUTE = "reroute"        # waiting for the new route (decision 7)


@dataclass(frozen=True)
class CimState:
    """The CIM's memory between ticks.

    mode: see :class:`CimMode`; home_lane: the MLR lane to return to after a pass / an
    obstacle lane change (the exit lane side); target_lane: the lane being changed into;
    obstacle_id: the object the manoeuvre is about; backed_up: a back-up was already made in
    front of this blockage (decision 6 re-check); since_s: when the mode began [s];
    blocked_s_m: route-coordinate station (on ``home_lane``'s own centreline) of the blockage
    for the reroute exclusion; blocked_lane: that lane; turn: the turnaround in progress
    (U_TURN / K_TURN); blocked_lanes: the MLR lanes with an object abreast the blockage (the
    reroute excludes only those; empty: every same-direction lane); blocked_since_s: when the
    current blockage was declared (the waiting
    states' timeout counts from it) [s]; gap_since_s: since when a lane change around
    ``obstacle_id`` waits for a gap in the target lane [s]; hold_since_s: since when a
    turnaround holds at a cusp for an oncoming mover [s]; hold_until_s: when that mover,
    at constant speed, will have passed the turn area (the hold lasts until then even when
    its track is lost for a while) [s]; entry_wait_since_s: since when the car waits at rest
    before an exit for the blocked road after it to clear [s]; entry_clear_since_s: since
    when that road has looked clear (the wait ends after ``ENTRY_CLEAR_S`` of it) [s];
    detour: an obstacle lane change (AVOID) with no room to come back before the exit: once
    past the obstacle the car asks for a route from the lane it is in, with the blocked
    point (``blocked_lane`` at ``blocked_s_m``) excluded; return_speed_mps: a slow return
    around a stationary obstacle (AVOID, then RETURN): the speed cap over the changes and
    past the obstacle, whose change back fits before the exit only at that speed [m/s]
    (None: at speed; ``CimParams.static_return_gap_m``).
    """

    mode: CimMode = CimMode.ROUTE
    home_lane: int | None = None
    target_lane: int | None = None
    obstacle_id: str | None = None
    backed_up: bool = False
    since_s: float = 0.0
    blocked_s_m: float | None = None
    blocked_lane: int | None = None
    turn: BehaviorKind | None = None
    blocked_lanes: tuple[int, ...] = ()
    blocked_since_s: float | None = None
    gap_since_s: float | None = None
    hold_since_s: float | None = None
    hold_until_s: float | None = None
    entry_wait_since_s: float | None = None
    entry_clear_since_s: float | None = None
    detour: bool = False
    return_speed_mps: float | None = None


@dataclass(frozen=True)
class LaneChangeOrder:
    """A lane change the lower nodes must drive.

    from_lane / to_lane: MLR lane indices (to_lane adjacent or, for a multi-lane change, the
    final lane); side; count: lanes crossed; start_s_m: where the change starts, station on
    from_lane [m]; end_s_m: where the car is centred in to_lane, station on to_lane [m].
    """

    from_lane: int
    to_lane: int
    side: Side
    count: int
    start_s_m: float
    end_s_m: float


@dataclass(frozen=True)
class PassPlan:
    """A pass of a slower mover (constant-speed assumption) and its margins.

    obstacle_id; obstacle_speed_mps / pass_speed_mps [m/s]; pass_time_s: until the ego's
    rear bumper is ``return_gap_m`` in front of the mover [s]; need_m: distance the ego needs
    (pass and change back to the exit lane) [m]; room_m: distance available before the exit
    on the passing lane [m].
    """

    obstacle_id: str
    obstacle_speed_mps: float
    pass_speed_mps: float
    pass_time_s: float
    need_m: float
    room_m: float


@dataclass(frozen=True)
class BackupOrder:
    """Reverse straight by ``distance_m`` [m] (free space behind: ``space_behind_m``)."""

    distance_m: float
    space_behind_m: float


@dataclass(frozen=True)
class TurnaroundRequest:
    """The turnaround the lower nodes must plan (decision 6).

    kind: ``BehaviorKind.U_TURN`` (furthest opposing lane >= 2 R_min away) or ``K_TURN``;
    lane: the ego's MLR lane; opposing_lane: the furthest opposing MLR lane (the goal);
    lateral_m: distance between their centrelines [m]; lanes_each_way: for the road
    rectangle; road_width_m: kerb to kerb [m]; space_ahead_m: free length ahead of the rear
    axle (to the blockage, less a margin) [m]; space_behind_m: behind it [m].
    """

    kind: BehaviorKind
    lane: int
    opposing_lane: int
    lateral_m: float
    lanes_each_way: int
    road_width_m: float
    space_ahead_m: float
    space_behind_m: float


@dataclass(frozen=True)
class RerouteRequest:
    """Ask Route Management for a new route to the same destination avoiding the blockage:
    ``waypoints`` (the waypoints of the blocked lanes around the blockage) and ``lanes`` (the
    blocked lanes, for the log)."""

    waypoints: tuple[WaypointId, ...]
    lanes: tuple[LaneId, ...]


@dataclass(frozen=True)
class Decision:
    """The CIM's output for one deliberative tick.

    kind: the behaviour; reason: why (for the log and the tests); target_lane: the MLR lane
    to drive in (None: stay); signal: the turn signal; lead_id: the object to follow with ACC;
    speed_cap_mps: a speed cap [m/s] (None: the route's); stop_ahead_m: for a STOP, where to
    stop, from the front bumper [m] (None: behind ``lead_id``, or at once); for a FOLLOW
    waiting for a gap behind a stationary obstacle, where to stop so that the change still
    fits in front of it (None: the ACC's own gap); lane_change /
    pass_plan / backup / turnaround / reroute: what the lower nodes need for this behaviour
    (None when not relevant); state: the CIM's state for the next tick.
    """

    kind: BehaviorKind
    reason: str
    state: CimState
    target_lane: int | None = None
    signal: TurnSignal = TurnSignal.OFF
    lead_id: str | None = None
    speed_cap_mps: float | None = None
    lane_change: LaneChangeOrder | None = None
    pass_plan: PassPlan | None = None
    backup: BackupOrder | None = None
    turnaround: TurnaroundRequest | None = None
    reroute: RerouteRequest | None = None
    notes: tuple[str, ...] = field(default=())
    stop_ahead_m: float | None = None
