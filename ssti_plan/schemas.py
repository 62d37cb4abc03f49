"""One vocabulary for every interface: the JSON documents the command line prints (``--json``)
and the HTTP service answers are these pydantic models, defined once (issue 19.5).

The names and units, everywhere:

- every quantity is SI with its unit in the name (``_m``, ``_s``, ``_mps``, ``_mps2``, ``_rad``);
  wall times too (``query_s``, ``solve_time_s``), never milliseconds;
- a route's waypoint ids in order are ``nodes`` (the route's and each leg's); a leg's ends are
  ``from_id`` / ``to_id``;
- legs are numbered from 0 (``legs[i].index``, and ``leg`` of a no-route answer); checkpoints are
  the MDF's checkpoint numbers (integers), wherever they appear (``checkpoint``,
  ``checkpoints_reached``);
- an event is an object ``{t_s, kind, where, detail}``;
- a no-route answer names the leg, its ends, its checkpoint and the points that were really
  excluded (:class:`NoRouteOut`, also a run's ``unreachable``).

This module needs pydantic only (no FastAPI, no solvers): the CLI imports it for ``--json`` and
the service uses the same classes as its ``response_model``. The ``*_out`` functions build the
models from the library's objects (duck-typed, so nothing heavy is imported here), so the CLI
and the service fill them the same way.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

Point = Annotated[list[float], Field(min_length=2, max_length=2)]
"""x [m], y [m]."""
Bounds = Annotated[list[float], Field(min_length=4, max_length=4,
                                      description="x_min, y_min, x_max, y_max [m]")]


class Out(BaseModel):
    """Base of every answer (CLI document or service response body)."""

    model_config = ConfigDict(frozen=True)


def finite(x: float | None) -> float | None:
    """JSON-safe float: NaN / inf -> None."""
    return None if x is None or not math.isfinite(float(x)) else float(x)


def r3(x: float) -> float:
    return round(float(x), 3)


# ---- events --------------------------------------------------------------------------------
class EventOut(Out):
    """Something that happened: at ``t_s`` [s] (simulated time), of ``kind`` (``start``,
    ``checkpoint``, ``stop``, ``unreachable``, ``end``, ...), ``where`` (a waypoint id, a
    checkpoint, an object), ``detail`` (free text, may be empty)."""

    t_s: float
    kind: str
    where: str
    detail: str = ""


def events_out(events: Iterable[Any]) -> list[EventOut]:
    """Events from the library's (``SimEvent`` objects, ``(t_s, kind, where, detail)`` tuples or
    run.json's ``{"t", ...}`` objects) as :class:`EventOut`, the non-finite times dropped."""
    out = []
    for e in events:
        if isinstance(e, dict):
            t, kind, where, detail = (e.get("t_s", e.get("t")), e["kind"], e["where"],
                                      e.get("detail", ""))
        elif isinstance(e, tuple | list):
            t, kind, where, detail = (*e, "")[:4]
        else:
            t, kind, where, detail = e.t_s, e.kind, e.where, getattr(e, "detail", "")
        if t is None or not math.isfinite(float(t)):
            continue
        out.append(EventOut(t_s=round(float(t), 3), kind=str(kind), where=str(where),
                            detail=str(detail or "")))
    return out


# ---- no route ------------------------------------------------------------------------------
class NoRouteOut(Out):
    """Why there is no route: the leg (0-based) that has none, its ends (``from_id`` None: the
    car's pose or a start pose that is on no lane), the MDF checkpoint it was for, the points
    excluded when it was asked (waypoint ids), the router's ``reason``; ``t_s`` when a run
    found it (None for a route query)."""

    leg: int
    from_id: str | None
    to_id: str | None
    checkpoint: int | None = None
    excluded: list[str] = Field(default_factory=list)
    reason: str
    t_s: float | None = None


def no_route_out(d: dict[str, Any]) -> NoRouteOut:
    """A no-route record of the library (``Unreachable.to_json()`` of the navigator: ``from``,
    ``to``, ``t``; or this module's own names) as :class:`NoRouteOut`."""
    frm = d.get("from_id", d.get("from"))
    if frm in ("the car's pose", "the start"):
        frm = None
    t = d.get("t_s", d.get("t"))
    cp = d.get("checkpoint")
    return NoRouteOut(leg=int(d.get("leg", -1)), from_id=None if frm is None else str(frm),
                      to_id=None if d.get("to", d.get("to_id")) is None
                      else str(d.get("to", d.get("to_id"))),
                      checkpoint=None if cp is None else int(cp),
                      excluded=[str(x) for x in d.get("excluded", ())],
                      reason=str(d.get("reason", "")),
                      t_s=None if t is None else round(float(t), 3))


# ---- routes --------------------------------------------------------------------------------
class LaneChangeStepOut(Out):
    """A lane change a route makes: from ``from_id`` on the old lane to ``to_id`` on the new
    one, to the ``side``, ``lateral_m`` apart, over ``longitudinal_m`` along the new lane."""

    from_id: str
    to_id: str
    side: str
    lateral_m: float
    longitudinal_m: float


class LegOut(Out):
    """One leg (``index`` from 0): ``from_id`` -> ``to_id`` (the MDF ``checkpoint`` it ends at,
    if any), its length, expected time and ``nodes`` (waypoint ids, both ends included)."""

    index: int
    from_id: str
    to_id: str
    checkpoint: int | None
    length_m: float
    travel_time_s: float
    nodes: list[str]
    lane_changes: list[LaneChangeStepOut] = Field(default_factory=list)


class RouteOut(Out):
    """A routing answer. ``ok`` false (CLI exit 3, HTTP 200) when no route exists, with the
    ``reason`` and ``no_route`` (the leg and the points excluded). ``nodes``: the route's
    waypoint ids in order; ``kinds``: the edge kind of each step; ``xy``: the nodes' positions
    in the map's local frame [m]; ``segments``: the lane ids of the RNDF Segments (route,
    passing, opposing); ``excluded``: the waypoints excluded; ``query_s``: wall time [s]."""

    ok: bool
    reason: str = ""
    map: str | None = Field(None, description="the map's name")
    mission: str | None = Field(None, description="the mission's name (a mission route)")
    engine: str | None = None
    length_m: float | None = None
    travel_time_s: float | None = None
    cost: float | None = None
    nodes: list[str] = Field(default_factory=list)
    kinds: list[str] = Field(default_factory=list)
    xy: list[Point] = Field(default_factory=list,
                            description="node positions, local frame [m]")
    legs: list[LegOut] = Field(default_factory=list)
    segments: list[str] = Field(default_factory=list)
    excluded: list[str] = Field(default_factory=list)
    no_route: NoRouteOut | None = None
    query_s: float = 0.0


def route_out(graph: Any, route: Any, *, map_name: str | None = None,
              mission_name: str | None = None, engine: str | None = None) -> RouteOut:
    """The answer for a ``routing.Route`` on its ``LaneGraph``."""
    from ssti_plan.routing import RndfSegments

    xy = [(r3(graph.xy[graph.index[n]][0]), r3(graph.xy[graph.index[n]][1]))
          for n in route.nodes]
    legs = [LegOut(index=leg.index, from_id=str(leg.from_id), to_id=str(leg.to_id),
                   checkpoint=leg.checkpoint, length_m=r3(leg.length_m),
                   travel_time_s=r3(leg.travel_time_s), nodes=[str(n) for n in leg.nodes],
                   lane_changes=[LaneChangeStepOut(
                       from_id=str(c.from_id), to_id=str(c.to_id), side=str(c.side),
                       lateral_m=r3(c.lateral_m), longitudinal_m=r3(c.longitudinal_m))
                       for c in leg.lane_changes])
            for leg in route.legs]
    excluded = sorted(str(w) for w in route.excluded.node_ids()) if route.excluded else []
    return RouteOut(ok=True, map=map_name, mission=mission_name, engine=engine,
                    length_m=r3(route.length_m), travel_time_s=r3(route.travel_time_s),
                    cost=r3(route.cost), nodes=[str(n) for n in route.nodes],
                    kinds=[k.label for k in route.kinds], xy=xy, legs=legs,
                    segments=RndfSegments.from_route(graph, route).to_json(),
                    excluded=excluded, query_s=round(float(route.query_s), 6))


def no_route_answer(no_route: NoRouteOut, *, map_name: str | None = None,
                    mission_name: str | None = None, engine: str | None = None) -> RouteOut:
    """The answer when there is no route (``ok`` false)."""
    return RouteOut(ok=False, reason=no_route.reason, map=map_name, mission=mission_name,
                    engine=engine, excluded=list(no_route.excluded), no_route=no_route)


# ---- map info ------------------------------------------------------------------------------
class WarningOut(Out):
    """A tolerated deviation of a parsed file (``rndf.ParseWarning.to_json()``)."""

    line: int | None = None
    code: str = ""
    message: str = ""


class MapInfoOut(Out):
    """An RNDF's name, element counts, local-frame bounds [m] and parse warnings."""

    name: str
    segments: int
    lanes: int
    waypoints: int
    zones: int
    spots: int
    perimeter_points: int
    exits: int
    stops: int
    checkpoints: int
    lanes_with_width: int
    bounds_m: Bounds
    warnings: list[WarningOut] = Field(default_factory=list)


def map_info_out(net: Any) -> MapInfoOut:
    """The answer for a parsed ``rndf.RoadNetwork``."""
    c = net.counts()
    xs, ys = [], []
    for w in net.waypoints():
        xs.append(w.x_m)
        ys.append(w.y_m)
    bounds = [min(xs), min(ys), max(xs), max(ys)] if xs else [0.0, 0.0, 0.0, 0.0]
    return MapInfoOut(name=net.name or "", segments=c.segments, lanes=c.lanes,
                      waypoints=c.waypoints, zones=c.zones, spots=c.spots,
                      perimeter_points=c.perimeter_points, exits=c.exits, stops=c.stops,
                      checkpoints=c.checkpoints, lanes_with_width=c.lanes_with_width,
                      bounds_m=[float(b) for b in bounds],
                      warnings=[WarningOut(**w.to_json()) for w in net.warnings])


class NeighbourOut(Out):
    """A lane beside an imported lane: its id, its lanelet, whether a lane change onto it is
    allowed (the source format's rules)."""

    lane: str
    lanelet: str
    change: bool


class ImportedStopOut(Out):
    """A stop of an imported lane: the waypoint and why (``stop_line``, ``traffic_light``,
    ``yield``, ``stop_sign``)."""

    waypoint: str
    reason: str


class ImportedLaneOut(Out):
    """One lane of an imported map: its lanelet (``ID``, ``ID~`` for the inverted direction of
    a two-way Lanelet2 lanelet), waypoints, mean width [m], neighbours, opposing lanes,
    successors and stops."""

    lane: str
    lanelet: str
    waypoints: int
    width_m: float | None
    left: NeighbourOut | None
    right: NeighbourOut | None
    opposing: list[str]
    successors: list[str]
    stops: list[ImportedStopOut]


class ImportedMapInfoOut(Out):
    """A Lanelet2 or CommonRoad map as ``ssti-plan map info --json FILE`` prints it (and the
    service's ``MapOut.imported``): the source format, the projection, the counts of the road
    network built from it, its lane changes, opposing pairs, stops by reason, the distinct
    speed limits [m/s], the load time [s], the source's own element counts, every lane."""

    format: str = Field(..., description="Lanelet2 or CommonRoad")
    name: str
    projection: str
    lanelets: int
    lanes: int
    segments: int
    waypoints: int
    exits: int
    lane_changes: int
    opposing_pairs: int
    stops: int
    stops_by_reason: dict[str, int]
    speed_limits_distinct_mps: list[float]
    zones: int
    checkpoints: int
    load_s: float
    source_counts: dict[str, int]
    lane_list: list[ImportedLaneOut]
    warnings: list[WarningOut] = Field(default_factory=list)


def imported_map_info_out(summary: dict[str, Any]) -> ImportedMapInfoOut:
    """The answer for ``ssti_plan.interop.summary.summary_of(imported)`` (its ``load_ms`` as
    ``load_s``, as the command line prints it)."""
    doc = {k: v for k, v in summary.items() if k != "load_ms"}
    return ImportedMapInfoOut(**doc, load_s=round(summary.get("load_ms", 0) / 1e3, 6))


# ---- maneuvers -----------------------------------------------------------------------------
TRAJECTORY_ROWS = "rows t [s], x [m], y [m], yaw [rad], v [m/s], steer [rad]"


class ManeuverOut(Out):
    """What every maneuver answer holds. ``feasible`` false (CLI exit 4, HTTP 200) with
    ``status`` and ``reason`` when none exists. ``solve_time_s``: wall time of the solve."""

    kind: str
    feasible: bool
    status: str
    reason: str = ""
    length_m: float | None = None
    duration_s: float | None = None
    solve_time_s: float
    trajectory: list[list[float]] = Field(default_factory=list, description=TRAJECTORY_ROWS)


class LaneChangeOut(ManeuverOut):
    """A lane change (``kind`` ``lane_change``): the NLP's iterations, the peak lateral
    acceleration and jerk, the comfortable and minimal lengths, the lateral target."""

    iterations: int | None = None
    max_lat_accel_mps2: float | None = None
    max_lat_jerk_mps3: float | None = None
    comfortable_length_m: float | None = None
    minimal_length_m: float | None = None
    target_offset_m: float | None = None


class TurnaroundOut(ManeuverOut):
    """A turnaround (``kind`` ``u_turn`` / ``k_turn`` / ``none``): cusps, the lower bound on
    moves, whether the U-turn was tried, the phases tried, the vehicle it was planned for."""

    cusps: int | None = None
    moves_lower_bound: int | None = None
    u_turn_tried: bool | None = None
    opposing_distance_m: float | None = None
    phases_tried: list[int] = Field(default_factory=list)
    vehicle: dict[str, Any] = Field(default_factory=dict)


def _rows(tr: Any) -> list[list[float]]:
    """A maneuver trajectory's rows at full precision (none: an empty list)."""
    return [] if tr is None else [[float(v) for v in row] for row in tr.to_list()]


def lane_change_out(plan: Any) -> LaneChangeOut:
    """The answer for a ``maneuvers.LaneChangePlan``."""
    res = plan.result
    lengths = plan.lengths
    return LaneChangeOut(
        kind="lane_change", feasible=plan.feasible, status=res.status.value,
        reason="" if plan.feasible else res.message or res.status.value,
        length_m=finite(plan.length_m), duration_s=finite(plan.duration_s),
        solve_time_s=res.solve_time_s,
        trajectory=_rows(res.trajectory) if plan.feasible else [],
        iterations=res.iterations, max_lat_accel_mps2=finite(plan.max_lat_accel_mps2),
        max_lat_jerk_mps3=finite(plan.max_lat_jerk_mps3),
        comfortable_length_m=finite(lengths.comfortable_m) if lengths else None,
        minimal_length_m=finite(lengths.minimal_m) if lengths else None,
        target_offset_m=finite(plan.target_offset_m))


def turnaround_out(res: Any, vehicle: Any) -> TurnaroundOut:
    """The answer for a ``maneuvers.TurnaroundResult`` planned for ``vehicle``."""
    tr = res.trajectory
    return TurnaroundOut(
        kind=res.kind.value, feasible=res.feasible, status=res.result.status.value,
        reason=res.reason, length_m=finite(tr.length_m) if tr is not None else None,
        duration_s=finite(tr.duration_s) if tr is not None else None,
        solve_time_s=res.solve_time_s, trajectory=_rows(tr), cusps=res.cusps,
        moves_lower_bound=res.moves_lower_bound, u_turn_tried=res.u_turn_tried,
        opposing_distance_m=finite(res.opposing_distance_m),
        phases_tried=[a.n_phases for a in res.attempts], vehicle=dict(vehicle.summary()))


# ---- run summary ---------------------------------------------------------------------------
class RunSummaryOut(Out):
    """A closed-loop run (the simulator's run.json in this vocabulary): the outcome
    (``completed``, ``unreachable``, ``time_limit``, ...), the checkpoints reached (MDF
    numbers), the events, the safety counts and timings; ``unreachable`` when the goal was
    cut off; the expectations' verdict when the scenario has some."""

    outcome: str
    completed: bool
    checkpoints_reached: list[int]
    events: list[EventOut]
    collisions: int
    road_violations: int
    max_curvature_ratio: float | None = None
    planned_curvature_ratio: float | None = None
    min_clearance_m: float | None = None
    sim_time_s: float
    wall_time_s: float | None = None
    real_time_factor: float | None = None
    worst_plan_tick_s: float | None = None
    worst_cim_tick_s: float | None = None
    cim_curvature_ratio: float | None = None
    turnaround_plan_s: list[float] = Field(default_factory=list)
    safety_interventions: int = 0
    plans: dict[str, Any] | None = None
    receding: dict[str, Any] | None = None
    vehicle: dict[str, Any] | None = None
    unreachable: NoRouteOut | None = None
    metrics: dict[str, Any] | None = None
    expectations_met: bool | None = None
    expectation_failures: list[str] = Field(default_factory=list)
    note: str = ""


def run_summary_out(doc: dict[str, Any]) -> RunSummaryOut:
    """The answer for the simulator's run.json document (``RunResult.to_json()``): events'
    ``t`` -> ``t_s``, ``unreachable``'s ``from`` / ``to`` / ``t`` -> ``from_id`` / ``to_id``
    / ``t_s``, checkpoint numbers as integers."""
    d = dict(doc)
    d.pop("error", None)
    d["events"] = events_out(d.get("events", ()))
    d["checkpoints_reached"] = [int(c) for c in d.get("checkpoints_reached", ())]
    if d.get("unreachable") is not None:
        d["unreachable"] = no_route_out(d["unreachable"])
    d["expectation_failures"] = list(d.get("expectation_failures") or [])
    known = set(RunSummaryOut.model_fields)
    return RunSummaryOut(**{k: v for k, v in d.items() if k in known})
