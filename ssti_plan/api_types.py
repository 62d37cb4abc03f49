"""The value types of the Python API (:mod:`ssti_plan.api`): the :class:`Planner`'s queries
and answers (map info, routing outcomes, maneuver, ACC and profile queries, the world state and
the command of one :meth:`~ssti_plan.api.Planner.step`) and its error type. Imported from
``ssti_plan.api`` as before; here so the facade's module holds the facade."""

from __future__ import annotations

from dataclasses import dataclass

from controllers import LeadState
from maneuvers import Box
from ssti_plan.routing import Exclusion, NoRoute, Route
from ssti_plan.validation import FieldError


class PlannerError(FieldError):
    """A bad request to the Planner (unknown id, no map loaded, a non-finite or out-of-range
    number, ...); the message says which argument and why. ``field`` names the argument.
    Every bad input to a Planner method raises this, never another exception type."""


@dataclass(frozen=True)
class MapInfo:
    """What was loaded: the map's name, counts and local-frame bounds [m]."""

    name: str
    segments: int
    lanes: int
    zones: int
    waypoints: int
    checkpoints: int
    bounds_m: tuple[float, float, float, float]  # x_min, y_min, x_max, y_max


@dataclass(frozen=True)
class RouteOutcome:
    """A routing answer: ``ok`` with the :class:`Route`, or not ok with the reason (no route).

    route: the route (None exactly when not ok); reason: why there is none ("" when ok);
    leg: the failing leg (0-based; -1 when ok); from_id / to_id: its ends (from_id None for a
    start pose on no lane); checkpoint: the MDF checkpoint number it was for (None: a single
    route); excluded: the waypoints excluded by the query (also when there is no route).
    """

    ok: bool
    route: Route | None
    reason: str = ""
    leg: int = -1
    from_id: str | None = None
    to_id: str | None = None
    checkpoint: int | None = None
    excluded: tuple[str, ...] = ()

    @property
    def status(self) -> str:
        return "ok" if self.ok else "no_route"


def no_route_outcome(exc: NoRoute, excl: Exclusion, checkpoint: int | None = None) -> RouteOutcome:
    """The not-ok outcome of a ``NoRoute``, with the query's exclusions."""
    return RouteOutcome(False, None, exc.reason, exc.leg,
                        None if exc.from_id is None else str(exc.from_id),
                        None if exc.to_id is None else str(exc.to_id), checkpoint,
                        tuple(sorted(str(w) for w in excl.node_ids())))


@dataclass(frozen=True)
class LaneChangeQuery:
    """A lane change at constant speed on a straight road from the current lane's centre.

    speed_mps [m/s] (> 0); lane_width_m [m] (> 0); direction "left"/"right";
    obstacle_s_m: a parked car centred in the current lane this far ahead [m] (None: none).
    """

    speed_mps: float
    lane_width_m: float
    direction: str
    obstacle_s_m: float | None = None


@dataclass(frozen=True)
class TurnaroundQuery:
    """A turnaround on a straight road (see :class:`maneuvers.Road`): road width kerb to kerb
    [m], lanes per direction, free space ahead/behind the rear axle [m], blocking boxes."""

    road_width_m: float
    lanes_each_way: int = 1
    space_ahead_m: float = 30.0
    space_behind_m: float = 10.0
    obstacles: tuple[Box, ...] = ()


@dataclass(frozen=True)
class AccQuery:
    """One ACC tick: ego speed [m/s], measured accel [m/s^2], set speed [m/s], lead or None."""

    ego_speed_mps: float
    ego_accel_mps2: float
    set_speed_mps: float
    lead: LeadState | None = None


@dataclass(frozen=True)
class ProfileQuery:
    """A speed profile: ``kind`` "set_speed" (to ``target_speed_mps``) or "stop" (exactly
    ``distance_m`` ahead); from speed ``v0_mps`` [m/s] and acceleration ``a0_mps2`` [m/s^2]."""

    kind: str
    v0_mps: float
    a0_mps2: float = 0.0
    target_speed_mps: float | None = None
    distance_m: float | None = None
    cruise_speed_mps: float | None = None


@dataclass(frozen=True)
class ObjectState:
    """A perceived object (box centre, local frame): pose [m, rad], size [m], velocity [m/s]."""

    id: str
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    length_m: float = 4.5
    width_m: float = 1.8
    vx_mps: float = 0.0
    vy_mps: float = 0.0


@dataclass(frozen=True)
class WorldState:
    """Input of one :meth:`Planner.step`: the ego state (rear axle) and the objects around.

    t_s: time [s] (monotonic across steps of one drive); dt_s: the control period to command
    for [s] (default 1 / ``sim.control_hz``).
    """

    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float
    accel_mps2: float = 0.0
    steer_rad: float = 0.0
    objects: tuple[ObjectState, ...] = ()
    dt_s: float | None = None


@dataclass(frozen=True)
class Command:
    """The actuator command of one tick: steer angle [rad], acceleration [m/s^2], gear, turn
    signal, and which layer produced the acceleration ("track", "acc", "hold")."""

    steer_rad: float
    accel_mps2: float
    gear: str
    turn_signal: str
    source: str


@dataclass(frozen=True)
class StepResult:
    """Output of one :meth:`Planner.step`.

    behavior: "drive", "follow", "stop", "reverse" or "done" (what the ego is doing);
    command: the actuator command for the next ``dt_s``;
    trajectory: the near-term reference path ahead, rows (x [m], y [m], yaw [rad],
    speed cap [m/s]) every ~1 m for up to 50 m; lead: the object followed (None: none);
    progress_m: station along the current drive run [m]; lateral_error_m: to the path [m];
    events: what happened this tick (checkpoint reached, ...); done: the route is finished.
    decision / decision_reason / cim_mode: the CIM's decision this tick (a
    ``messages.BehaviorKind`` value such as ``drive_lane``, ``go_around``, ``pass``,
    ``u_turn``), why, and its mode; ADVISORY: ``command`` still follows the route with ACC
    (see :meth:`Planner.step`); unreachable: when Route Management found no route around
    the blocked points, the sentence naming the leg and the excluded points (then
    ``behavior`` is "unreachable", ``done`` is True and the command holds the car).
    """

    behavior: str
    command: Command
    trajectory: tuple[tuple[float, float, float, float], ...]
    lead_id: str | None
    lead_gap_m: float | None
    progress_m: float
    lateral_error_m: float
    events: tuple[tuple[float, str, str, str], ...]
    checkpoints_reached: tuple[str, ...]
    done: bool
    decision: str = ""
    decision_reason: str = ""
    cim_mode: str = ""
    unreachable: str = ""
