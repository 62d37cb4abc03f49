"""Request and response bodies of the HTTP service (pydantic; the OpenAPI schema comes from
these). Every quantity is SI with its unit in the field name; unknown fields are rejected.

Request bodies are strict: a number field takes a JSON number (``true`` and ``"8"`` are
rejected, NaN and infinities too), an integer field a JSON integer, a boolean a JSON boolean.
Fixed-length rows (points, bounds, poses) are arrays with ``minItems`` = ``maxItems``.
Which fields go together ("exactly one of builtin or rndf") is in the schema too (``oneOf`` /
``anyOf``), so a schema-valid body is only rejected for what a schema cannot say: text that
does not parse, ids that are not in the map, a box whose corners are swapped.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

import rndf
from ssti_plan.schemas import (
    Bounds,
    EventOut,
    ImportedMapInfoOut,
    LaneChangeOut,
    LegOut,
    ManeuverOut,
    MapInfoOut,
    NoRouteOut,
    Out,
    Point,
    RouteOut,
    RunSummaryOut,
    TurnaroundOut,
    finite,
)
from ssti_plan.service import limits as L

__all__ = ["EventOut", "LaneChangeOut", "LegOut", "ManeuverOut", "MapInfoOut", "NoRouteOut",
           "RouteOut", "RunSummaryOut", "TurnaroundOut", "finite"]

WP_PATTERN = r"^\d+\.\d+\.\d+$"
"""A waypoint id ``segment.lane.waypoint`` (``zone.0.k`` perimeter, ``zone.spot.k`` spot)."""
EXCL_PATTERN = r"^\d+\.\d+\.\d+(-\d+\.\d+\.\d+)?$"
"""A waypoint id or a lane stretch ``1.2.3-1.2.5``."""
ID_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"

BUILTIN_MAPS = tuple(n for n in rndf.builtin_names() if "mdf" not in n)
BUILTIN_MDFS = tuple(n for n in rndf.builtin_names() if "mdf" in n)
BUILTIN_SCENARIOS = tuple(sorted(
    f.name[:-5] for f in resources.files("ssti_plan.scenarios").iterdir()
    if f.name.endswith(".yaml")))

BuiltinMap = Literal[BUILTIN_MAPS]  # type: ignore[valid-type]
BuiltinMdf = Literal[BUILTIN_MDFS]  # type: ignore[valid-type]
BuiltinScenario = Literal[BUILTIN_SCENARIOS]  # type: ignore[valid-type]

DocumentFormat = Literal["rndf", "lanelet2", "commonroad"]
"""The map formats the service reads (``POST /api/maps``'s ``format``, ``MapOut.format``)."""

Pose3 = Annotated[list[float], Field(min_length=3, max_length=3,
                                     description="x [m], y [m], yaw [rad]")]
Row4 = Annotated[list[float], Field(min_length=4, max_length=4)]


def _groups(kind: str, *groups: tuple[str, ...]) -> Callable[[dict[str, Any]], None]:
    """A JSON-schema extra: ``kind`` ("oneOf": exactly one, "anyOf": at least one) of the
    field groups is given (all of its fields present and not null); with "oneOf" the fields
    of the other groups are then absent or null."""
    def extra(schema: dict[str, Any]) -> None:
        branches = []
        for g in groups:
            props: dict[str, Any] = {f: {"not": {"type": "null"}} for f in g}
            if kind == "oneOf":
                props.update({f: {"type": "null"} for h in groups if h is not g for f in h
                              if f not in g})
            branches.append({"required": list(g), "properties": props})
        schema[kind] = branches
    return extra


class Body(BaseModel):
    """Base of every request body: unknown fields rejected, strict types, finite floats."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def fin(default: float | None = ..., **kw: object):  # type: ignore[assignment]
    """A finite float field (NaN / inf rejected with 422)."""
    return Field(default, allow_inf_nan=False, **kw)  # type: ignore[arg-type]


# ---- errors --------------------------------------------------------------------------------
class ErrorItem(Out):
    """One problem: where (``loc``: body/field path), the reason, a type code; for an RNDF or
    MDF parse error the 1-based ``line`` and the ``file`` name."""

    loc: list[str | int]
    msg: str
    type: str
    line: int | None = None
    file: str | None = None


class ErrorOut(Out):
    """The body of every 4xx/5xx answer."""

    detail: list[ErrorItem] | str


# ---- health --------------------------------------------------------------------------------
class HealthOut(Out):
    status: Literal["ok"]
    version: str
    worker_pid: int
    maps_loaded: int
    sessions: int
    simulations: int


# ---- maps and missions ---------------------------------------------------------------------
class MapIn(Body):
    """A map: exactly one of ``builtin`` (a built-in name), ``rndf`` (RNDF text) or ``text``
    (an RNDF, a Lanelet2 OSM map or a CommonRoad XML scenario, detected by its content unless
    ``format`` names it). The service never reads a server-side path."""

    model_config = ConfigDict(json_schema_extra=_groups("oneOf", ("builtin",), ("rndf",),
                                                        ("text",)))

    builtin: BuiltinMap | None = None
    rndf: str | None = Field(None, min_length=1, max_length=L.MAX_RNDF_CHARS,
                             description="RNDF text (never a path)")
    text: str | None = Field(
        None, min_length=1, max_length=L.MAX_MAP_DOCUMENT_CHARS,
        description="a map document (never a path): RNDF text (at most "
                    f"{L.MAX_RNDF_CHARS} characters), a Lanelet2 OSM map or a CommonRoad XML "
                    "scenario; the format is detected by its content (the XML root element: "
                    "<osm>, <commonRoad>; RNDF otherwise) unless `format` names it")
    format: DocumentFormat | None = Field(
        None, description="the format of `text` (default: detected by its content)")
    name: str | None = Field(None, min_length=1, max_length=128,
                             description="file name used in parse errors (default "
                                         "upload.rndf, upload.osm or upload.xml)")

    @model_validator(mode="after")
    def _one(self) -> MapIn:
        if sum(x is not None for x in (self.builtin, self.rndf, self.text)) != 1:
            raise ValueError("give exactly one of builtin, rndf or text")
        if self.format is not None and self.text is None:
            raise ValueError("format goes with text (rndf is RNDF text, builtin a name)")
        return self


class MapOut(MapInfoOut):
    """An uploaded map: its id, its source format and :class:`~ssti_plan.schemas.MapInfoOut`
    (what ``ssti-plan map info --json`` prints for an RNDF: the counts of the road network);
    for a Lanelet2 or CommonRoad map also ``imported``, what ``ssti-plan map info --json FILE``
    prints for that file."""

    id: str
    format: DocumentFormat = "rndf"
    imported: ImportedMapInfoOut | None = None


class LaneGeom(Out):
    id: str
    width_m: float
    xy: list[Point]
    waypoints: list[str] = Field(default_factory=list,
                                 description="the waypoint id of each point of ``xy``")
    left_bound_m: list[Point] | None = Field(
        None, description="the lane's real left bound in its direction of travel (Lanelet2 and "
                          "CommonRoad maps; null for an RNDF lane: draw it at ``width_m``)")
    right_bound_m: list[Point] | None = Field(None, description="the real right bound")


class PointGeom(Out):
    id: str
    x_m: float
    y_m: float


class CheckpointGeom(PointGeom):
    checkpoint: int


class ZoneGeom(Out):
    id: str
    perimeter: list[Point]
    spots: list[list[Point]]


class MapGeometryOut(Out):
    """What the web page draws: lanes (waypoint polylines; the real bounds where the map has
    them), stop signs, checkpoints, zones, and every routable node (for picking a
    destination)."""

    id: str
    format: DocumentFormat = "rndf"
    bounds_m: Bounds
    lanes: list[LaneGeom]
    stops: list[PointGeom]
    checkpoints: list[CheckpointGeom]
    zones: list[ZoneGeom]
    nodes: list[PointGeom]


class MissionIn(Body):
    """A mission: exactly one of ``builtin`` (built-in MDF name), ``mdf`` (MDF text) or
    ``checkpoints`` (checkpoint numbers in order)."""

    model_config = ConfigDict(json_schema_extra=_groups("oneOf", ("builtin",), ("mdf",),
                                                        ("checkpoints",)))

    builtin: BuiltinMdf | None = None
    mdf: str | None = Field(None, min_length=1, max_length=L.MAX_MDF_CHARS,
                            description="MDF text (never a path); at most "
                                        f"{L.MAX_CHECKPOINTS} checkpoints")
    checkpoints: list[Annotated[int, Field(ge=1)]] | None = Field(
        None, min_length=1, max_length=L.MAX_CHECKPOINTS)
    name: str = Field("upload.mdf", min_length=1, max_length=128)

    @model_validator(mode="after")
    def _one(self) -> MissionIn:
        if sum(x is not None for x in (self.builtin, self.mdf, self.checkpoints)) != 1:
            raise ValueError("give exactly one of builtin, mdf or checkpoints")
        return self


class MissionOut(Out):
    id: str
    map_id: str
    checkpoints: list[int]


# ---- routes --------------------------------------------------------------------------------
class PoseIn(Body):
    """A start pose in the map's local frame: x east, y north [m], yaw from +x [rad]."""

    x_m: float = fin(ge=-1e7, le=1e7)
    y_m: float = fin(ge=-1e7, le=1e7)
    yaw_rad: float = fin(ge=-100.0, le=100.0)


class RouteIn(Body):
    """A route query: ``goal`` waypoint; ``start`` a waypoint id or a pose (default: the
    mission's first checkpoint when ``mission_id`` is given); ``exclude`` blocked waypoints or
    lane stretches (a reroute)."""

    model_config = ConfigDict(json_schema_extra=_groups("anyOf", ("start",), ("mission_id",)))

    goal: str = Field(..., pattern=WP_PATTERN)
    start: Annotated[str, Field(pattern=WP_PATTERN)] | PoseIn | None = None
    exclude: list[Annotated[str, Field(pattern=EXCL_PATTERN)]] = Field(
        default_factory=list, max_length=L.MAX_EXCLUDE)
    mission_id: str | None = Field(None, pattern=ID_PATTERN)


class MissionRouteIn(Body):
    """Route the mission's checkpoints in order (optionally from ``start``, avoiding
    ``exclude``)."""

    start: str | None = Field(None, pattern=WP_PATTERN)
    exclude: list[Annotated[str, Field(pattern=EXCL_PATTERN)]] = Field(
        default_factory=list, max_length=L.MAX_EXCLUDE)


class MlrLaneOut(Out):
    index: int
    group: int
    lane: str | None
    zone: int | None
    role: str
    s_start_m: float
    s_end_m: float
    left: int | None
    right: int | None
    opposing: list[int]
    next: int | None
    prev: int | None
    xy: list[Point]


class MlrOut(Out):
    route: RouteOut
    lanes: list[MlrLaneOut]


# ---- maneuvers -----------------------------------------------------------------------------
class LaneChangeIn(Body):
    speed_mps: float = fin(gt=0.0, le=40.0)
    lane_width_m: float = fin(gt=1.0, le=10.0)
    direction: Literal["left", "right"]
    obstacle_s_m: float | None = fin(None, gt=0.0, le=500.0)


class BoxIn(Body):
    """An obstacle box in the turnaround frame [m]."""

    x_min_m: float = fin(ge=-1e6, le=1e6)
    y_min_m: float = fin(ge=-1e6, le=1e6)
    x_max_m: float = fin(ge=-1e6, le=1e6)
    y_max_m: float = fin(ge=-1e6, le=1e6)

    @model_validator(mode="after")
    def _order(self) -> BoxIn:
        if not (self.x_min_m < self.x_max_m and self.y_min_m < self.y_max_m):
            raise ValueError("a box needs x_min_m < x_max_m and y_min_m < y_max_m")
        return self


class TurnaroundIn(Body):
    road_width_m: float = fin(gt=2.0, le=60.0)
    lanes_each_way: int = Field(1, ge=1, le=6)
    space_ahead_m: float = fin(30.0, gt=0.0, le=500.0)
    space_behind_m: float = fin(10.0, gt=0.0, le=500.0)
    obstacles: list[BoxIn] = Field(default_factory=list, max_length=2)


# ---- vehicle sessions ----------------------------------------------------------------------
class SessionIn(Body):
    """A vehicle session drives one route: the mission (``mission_id``) or ``start`` ->
    ``goal`` on ``map_id``."""

    model_config = ConfigDict(json_schema_extra=_groups("anyOf", ("mission_id",),
                                                        ("start", "goal")))

    map_id: str = Field(..., pattern=ID_PATTERN)
    mission_id: str | None = Field(None, pattern=ID_PATTERN)
    start: str | None = Field(None, pattern=WP_PATTERN)
    goal: str | None = Field(None, pattern=WP_PATTERN)

    @model_validator(mode="after")
    def _what(self) -> SessionIn:
        if self.mission_id is None and (self.start is None or self.goal is None):
            raise ValueError("give mission_id, or both start and goal")
        return self


class SessionOut(Out):
    id: str
    map_id: str
    route: RouteOut
    start_pose: Pose3 = Field(..., description="x [m], y [m], yaw [rad] where the route "
                                               "starts")


class ObjectIn(Body):
    id: str = Field(..., min_length=1, max_length=64)
    x_m: float = fin(ge=-1e7, le=1e7)
    y_m: float = fin(ge=-1e7, le=1e7)
    yaw_rad: float = fin(0.0, ge=-100.0, le=100.0)
    length_m: float = fin(4.5, gt=0.0, le=50.0)
    width_m: float = fin(1.8, gt=0.0, le=10.0)
    vx_mps: float = fin(0.0, ge=-100.0, le=100.0)
    vy_mps: float = fin(0.0, ge=-100.0, le=100.0)


class StepIn(Body):
    """The ego state (rear axle, local frame) and the objects around it."""

    t_s: float = fin(ge=0.0, le=1e9)
    x_m: float = fin(ge=-1e7, le=1e7)
    y_m: float = fin(ge=-1e7, le=1e7)
    yaw_rad: float = fin(ge=-100.0, le=100.0)
    v_mps: float = fin(ge=-20.0, le=80.0)
    accel_mps2: float = fin(0.0, ge=-30.0, le=30.0)
    steer_rad: float = fin(0.0, ge=-1.6, le=1.6)
    dt_s: float | None = fin(None, gt=0.0, le=1.0)
    objects: list[ObjectIn] = Field(default_factory=list, max_length=L.MAX_OBJECTS)


class CommandOut(Out):
    steer_rad: float
    accel_mps2: float
    gear: str
    turn_signal: str
    source: str


class StepOut(Out):
    session_id: str
    step: int
    behavior: str
    command: CommandOut
    trajectory: list[Row4] = Field(
        ..., description="rows x [m], y [m], yaw [rad], speed cap [m/s] ahead")
    lead_id: str | None
    lead_gap_m: float | None
    progress_m: float
    lateral_error_m: float
    events: list[EventOut]
    checkpoints_reached: list[int] = Field(..., description="MDF checkpoint numbers")
    done: bool
    decision: str = Field("", description="the CIM's decision (advisory, see docs/api.md)")
    decision_reason: str = ""
    cim_mode: str = ""


# ---- simulations ---------------------------------------------------------------------------
class SimulationIn(Body):
    """Start a closed-loop simulation: ``builtin`` (a packaged scenario name, e.g.
    ``default`` or ``follow_lead``) or ``scenario`` (scenario YAML/JSON text). The scenario's
    map is a built-in name or a map id uploaded here; its mission a built-in MDF name, a
    mission id uploaded here, or a checkpoint list."""

    model_config = ConfigDict(json_schema_extra=_groups("oneOf", ("builtin",), ("scenario",)))

    builtin: BuiltinScenario | None = None
    scenario: str | None = Field(None, min_length=1, max_length=L.MAX_SCENARIO_CHARS)
    images: bool = Field(True, description="render run.png and traces.png")

    @model_validator(mode="after")
    def _one(self) -> SimulationIn:
        if (self.builtin is None) == (self.scenario is None):
            raise ValueError("give exactly one of builtin or scenario")
        return self


class SimProgressOut(Out):
    """How far a simulation is (ssti_plan/sim/progress.py): simulated time of its limit,
    checkpoints reached of the mission's, the behaviour now; ``done`` once the run ended."""

    t_s: float
    time_limit_s: float
    fraction: float = Field(..., ge=0.0, le=1.0)
    checkpoints_reached: int
    checkpoints_total: int
    behavior: str
    done: bool


class SimulationOut(Out):
    id: str
    status: Literal["queued", "running", "done", "failed"]
    error: str = ""
    result: RunSummaryOut | None = Field(
        None, description="the run's summary (``ssti-plan run --json``) once done")
    files: list[str] = Field(default_factory=list)
    progress: SimProgressOut | None = Field(
        None, description="while running and after: the simulator's last progress report "
        "(at most twice a second of wall time); null while queued")


class PathOut(Out):
    """The driven path of a finished simulation: rear-axle xy every control tick [m]."""

    id: str
    xy: list[Point]


# ---- drives: a start and a goal driven in closed loop ----------------------------------------
class PointIn(Body):
    """A point of the map's local frame: x east, y north [m]."""

    x_m: float = fin(ge=-1e7, le=1e7)
    y_m: float = fin(ge=-1e7, le=1e7)


class DriveIn(Body):
    """Drive from ``start`` to ``goal`` in closed-loop simulation on the map: each a waypoint
    id or a map point (snapped to the nearest lane waypoint; the goal also to a parking spot's
    checkpoint) within limits.MAX_SNAP_M. ``time_limit_s``: simulated time (default twice the
    route's travel time and 60 s)."""

    start: Annotated[str, Field(pattern=WP_PATTERN)] | PointIn
    goal: Annotated[str, Field(pattern=WP_PATTERN)] | PointIn
    time_limit_s: float | None = fin(None, gt=0.0, le=L.MAX_DRIVE_TIME_S)
    images: bool = Field(False, description="render run.png and traces.png")


class SnappedOut(Out):
    """Where a drive's start or goal is: the waypoint, its position, its distance from the
    point asked for (0 for an id) and the checkpoint the run drives to (the goal)."""

    id: str
    x_m: float
    y_m: float
    snap_m: float
    checkpoint: int | None = None


class DriveOut(SimulationOut):
    """A queued drive: a simulation (poll ``/api/simulations/{id}``, its ``events``, ``path``
    and ``replay``) with where it starts and ends, its route and time limit."""

    map_id: str
    start: SnappedOut
    goal: SnappedOut
    route: RouteOut
    time_limit_s: float


Row6 = Annotated[list[float], Field(min_length=6, max_length=6)]


class ReplayVehicleOut(Out):
    length_m: float
    width_m: float
    rear_overhang_m: float


class ReplayOut(Out):
    """A finished simulation frame by frame (at most limits.MAX_REPLAY_FRAMES, evenly spaced):
    the car's rear-axle ``pose`` (x_m, y_m, yaw_rad, v_mps), its ``gear`` (+1 drive, -1
    reverse, 0 park) and ``behavior`` at ``t_s``; per frame the obstacle boxes there, each
    [index into ``obstacle_ids``, centre x_m, y_m, yaw_rad, length_m, width_m]; the events."""

    id: str
    vehicle: ReplayVehicleOut
    t_s: list[float]
    pose: list[Row4]
    gear: list[int]
    behavior: list[str]
    obstacle_ids: list[str]
    obstacles: list[list[Row6]]
    events: list[EventOut]
