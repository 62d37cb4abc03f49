"""The Navigator's shared words (:mod:`ssti_plan.behaviors.navigator` and its parts,
``navigator_*.py``): what one tick asks of the nodes below (:class:`NavOutput`), a mission
no route reaches (:class:`Unreachable`), the behaviour being driven (:class:`_Active`), the
event each behaviour starts with, the tracks as obstacle boxes; and :class:`NavigatorParts`,
the Navigator's state its parts share, with the safe stop they all fall back to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from maneuvers import VehicleParams
from ssti_plan.cim import CimParams, CimState, Decision
from ssti_plan.drive_plan import DrivePlan, DrivePlanner
from ssti_plan.messages import BehaviorKind, EgoState, Event, TurnSignal
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.perception import ObstacleBox
from ssti_plan.routing import Exclusion, RoutePlanner

EVENT_OF = {
    BehaviorKind.PASS: "pass",
    BehaviorKind.ABORT_PASS: "abort_pass",
    BehaviorKind.BACK_UP: "back_up",
    BehaviorKind.U_TURN: "u_turn",
    BehaviorKind.K_TURN: "k_turn",
    BehaviorKind.WAIT: "wait",
}


@dataclass(frozen=True, eq=False)
class NavOutput:
    """What one Advanced Navigation tick asks of the nodes below.

    plan: a new drive plan to start now (None: keep the current one); final: whether that
    plan's end is the mission's finish (False: hold at its end, the CIM has more to do);
    stop_ahead_m: stop this far ahead of the rear axle [m] (None: no CIM stop);
    speed_cap_mps: cap [m/s]; signal: turn signal override (None: from the run's marks);
    events; behavior: the CIM's behaviour (for the trace); decision: the CIM's decision;
    failed: a behaviour could not be planned (safe stop); plan_time_s: planning time [s];
    own_runs: how many leading runs of ``plan`` the behaviour planned itself (the rest, and
    a reroute's plan, come from the drive planner); unreachable: set when Route Management
    found no route to the rest of the mission around the blocked points (the mission
    ends: outcome ``unreachable``).
    """

    plan: DrivePlan | None = None
    final: bool = True
    stop_ahead_m: float | None = None
    speed_cap_mps: float | None = None
    signal: TurnSignal | None = None
    events: tuple[Event, ...] = ()
    behavior: str = "drive"
    decision: Decision | None = None
    failed: bool = False
    plan_time_s: float = 0.0
    own_runs: int = 0
    unreachable: Unreachable | None = None


@dataclass(frozen=True)
class Unreachable:
    """The goal cannot be reached: ``leg`` (index in the rerouted mission), ``from_id`` (the
    leg's start, None for the car's pose), ``checkpoint`` (the mission checkpoint it was for,
    None when unknown) and ``to_id`` (its waypoint), the ``excluded`` waypoints, ``reason``
    (Route Management's words) and ``t_s`` when it was found [s]."""

    leg: int
    from_id: str | None
    to_id: str | None
    checkpoint: int | None
    excluded: tuple[str, ...]
    reason: str
    t_s: float

    def to_json(self) -> dict[str, Any]:
        return {"leg": self.leg, "from": self.from_id or "the car's pose",
                "to": self.to_id, "checkpoint": self.checkpoint,
                "excluded": list(self.excluded), "reason": self.reason,
                "t": round(self.t_s, 3)}

    def sentence(self) -> str:
        cp = "" if self.checkpoint is None else f" checkpoint {self.checkpoint}"
        return (f"no route for leg {self.leg} ({self.from_id or 'the car'} ->{cp} "
                f"{self.to_id}) excluding {', '.join(self.excluded) or 'nothing'}: "
                f"{self.reason}")


@dataclass
class _Active:
    """The behaviour whose runs are being driven: kind, the CIM mode and target lane that
    started it, and how many of the plan's runs belong to it."""

    key: tuple[Any, ...] = ()
    runs: int = 0
    final: bool = True
    failed_at_s: float | None = None
    soft: bool = False  # the failure keeps the current plan (no stop): a lane change
    timings: list[tuple[str, float]] = field(default_factory=list)


class NavigatorParts:
    """The state the Navigator's parts share (set by ``Navigator.__init__``, which says what
    each is) and the safe stop of a behaviour that could not be planned."""

    mlr: MultiLaneRoute
    routes: RoutePlanner
    paths: DrivePlanner
    plan: DrivePlan
    checkpoints: tuple[int, ...]
    vehicle: VehicleParams
    params: CimParams
    state: CimState
    exclusion: Exclusion
    active: _Active
    last: Decision | None
    lane_change_failures: int
    _failed_change: tuple[Any, ...]
    _turn_lane: int | None
    _turn_runs: tuple[Any, ...]
    _hold_run: int | None
    _turn_failure: str | None

    def _fail(self, ego: EgoState, message: str, events: list[Event], where: str) -> NavOutput:
        d = self.last
        if d is not None:
            self.active = _Active(key=(d.kind, None if d.target_lane is None
                                       else self.mlr[d.target_lane].lane, d.state.mode))
        self.active.failed_at_s = ego.t_s
        events.append(Event(ego.t_s, "safe_stop", where, message))
        return NavOutput(stop_ahead_m=0.0, failed=True)


def _boxes(tracks: Sequence[Any], ego: EgoState, range_m: float) -> list[ObstacleBox]:
    """The tracks near the ego as obstacle boxes (the lane-change planner's obstacles). A
    track the tracker calls static keeps no velocity: its LIDAR velocity estimate (0.6 m/s
    on a parked car) made the lane change's collision check predict it 4 m away by the time
    the car passed it, and the change drove up to its side."""
    out = []
    for tr in tracks:
        if math.hypot(tr.x_m - ego.x_m, tr.y_m - ego.y_m) > range_m:
            continue
        moving = getattr(tr, "is_moving", True)
        out.append(ObstacleBox(str(tr.id), tr.x_m, tr.y_m, tr.yaw_rad, tr.length_m, tr.width_m,
                               tr.vx_mps if moving else 0.0, tr.vy_mps if moving else 0.0))
    return out
