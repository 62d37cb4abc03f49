"""What the service's route modules share: the error body, id checks, the OpenAPI error
``responses``, and the conversions of routes and map geometry into response models."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from fastapi.responses import JSONResponse, Response

from ssti_plan import schemas as S
from ssti_plan.api import Planner, PlannerError, RouteOutcome
from ssti_plan.service import models as M
from ssti_plan.service.sessions import NotFound, PlannerSlot, Store

SAFE_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
"""What a map, mission, session or simulation id looks like (anything else is a 404)."""


def err(status: int, loc: list[str | int], msg: str, typ: str, **extra: Any) -> JSONResponse:
    item = {"loc": loc, "msg": msg, "type": typ, **extra}
    return JSONResponse({"detail": [item]}, status_code=status)


def check_id(kind: str, ident: str) -> str:
    if not SAFE_ID.match(ident):
        raise NotFound(kind, ident)
    return ident


r3 = S.r3


def route_out(planner: Planner, out: RouteOutcome) -> M.RouteOut:
    """A routing outcome in the shared vocabulary (``ssti_plan.schemas``, as the CLI prints)."""
    mission = planner.mission_spec
    names: dict[str, Any] = {
        "map_name": planner.network.name if planner.network is not None else None,
        "mission_name": None if mission is None else mission.name,
        "engine": planner.routes.engine}
    if not out.ok or out.route is None:
        return S.no_route_answer(S.NoRouteOut(
            leg=out.leg, from_id=out.from_id, to_id=out.to_id, checkpoint=out.checkpoint,
            excluded=list(out.excluded), reason=out.reason), **names)
    return S.route_out(planner.routes.graph, out.route, **names)


def map_format_of(slot: PlannerSlot) -> str:
    """``rndf``, ``lanelet2`` or ``commonroad``: what the slot's map was read from."""
    return "rndf" if slot.imported is None else str(slot.imported.source_format)


def geometry_out(mid: str, slot: PlannerSlot) -> M.MapGeometryOut:
    p = slot.planner
    net = p.network
    assert net is not None
    info = p.map_info()
    lanes, stops, cps, zones = [], [], [], []
    default_w = p.config.map.default_lane_width_m
    bounds = {} if slot.imported is None else slot.imported.bounds
    for lane in net.lanes():
        b = bounds.get(lane.id)
        lanes.append(M.LaneGeom(id=str(lane.id), width_m=lane.width_m or default_w,
                                xy=[(r3(w.x_m), r3(w.y_m)) for w in lane.waypoints],
                                waypoints=[str(w.id) for w in lane.waypoints],
                                left_bound_m=None if b is None else _xy(b.left_m),
                                right_bound_m=None if b is None else _xy(b.right_m)))
    for cp in net.checkpoints():
        w = net.waypoint(cp.waypoint_id)
        cps.append(M.CheckpointGeom(id=str(cp.waypoint_id), checkpoint=int(cp.checkpoint_id),
                                    x_m=r3(w.x_m), y_m=r3(w.y_m)))
    for lane in net.lanes():
        for s in lane.stops:
            w = net.waypoint(s)
            stops.append(M.PointGeom(id=str(s), x_m=r3(w.x_m), y_m=r3(w.y_m)))
    for z in net.zones:
        zones.append(M.ZoneGeom(
            id=str(z.id), perimeter=[(r3(w.x_m), r3(w.y_m)) for w in z.perimeter.points],
            spots=[[(r3(w.x_m), r3(w.y_m)) for w in s.waypoints] for s in z.spots]))
    g = p.routes.graph
    nodes = [M.PointGeom(id=str(n), x_m=r3(x), y_m=r3(y))
             for n, (x, y) in zip(g.ids, g.xy.tolist(), strict=True)]
    return M.MapGeometryOut(id=mid, format=map_format_of(slot), bounds_m=info.bounds_m,
                            lanes=lanes, stops=stops,
                            checkpoints=cps, zones=zones, nodes=nodes)


def _xy(points: np.ndarray) -> list[tuple[float, float]]:
    return [(r3(x), r3(y)) for x, y in np.asarray(points, dtype=float).tolist()]


def stretch_xy(xy: np.ndarray, stations: np.ndarray, s0_m: float, s1_m: float
                ) -> list[tuple[float, float]]:
    """The polyline between stations s0 and s1 [m] (inclusive ends, interpolated)."""
    xy = np.asarray(xy, dtype=float)
    st = np.asarray(stations, dtype=float)
    if len(xy) < 2:
        return [tuple(p) for p in xy.tolist()]
    lo, hi = sorted((float(s0_m), float(s1_m)))
    lo, hi = max(lo, float(st[0])), min(hi, float(st[-1]))
    inner = (st > lo) & (st < hi)
    ss = np.concatenate([[lo], st[inner], [hi]])
    pts = np.column_stack([np.interp(ss, st, xy[:, 0]), np.interp(ss, st, xy[:, 1])])
    return [(float(x), float(y)) for x, y in pts]


def fast(model: M.Out, status: int = 200) -> Response:
    """The already-validated response model as JSON (skips FastAPI's second validation of the
    return value against ``response_model``, which stays declared for the OpenAPI schema)."""
    return Response(model.model_dump_json(), status_code=status, media_type="application/json")


DESCRIPTIONS = {
    400: "the body is not UTF-8 JSON",
    404: "unknown id",
    409: "the session lives in another worker process",
    413: "the body is larger than service.max_body_bytes",
    422: "bad input: loc names the field, msg the reason",
    429: "service.max_simulations already queued or running",
    501: "reading the map's format needs an optional package that is not installed (the "
         "message names the 'interop' extra; type missing_dependency)",
    503: "a solver ran past service.solver_time_limit_s, or waited too long for its turn",
}


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The OpenAPI ``responses`` of the error statuses a route can answer."""
    return {c: {"model": M.ErrorOut, "description": DESCRIPTIONS[c]} for c in codes}


BODY_ERRORS = (400, 413, 422)
"""What any route with a JSON body can answer besides its own statuses."""



def route_slot(store: Store, map_id: str, mission_id: str | None) -> PlannerSlot:
    """The Planner to route on: the map's, or the mission's when ``mission_id`` is given (it
    must belong to the map)."""
    check_id("map", map_id)
    if mission_id is None:
        return store.map_slot(map_id)
    spec = store.mission_spec(check_id("mission", mission_id))
    if spec["map_id"] != map_id:
        raise PlannerError(f"mission {mission_id} belongs to map {spec['map_id']}, "
                           f"not {map_id}", "mission_id")
    return store.mission_slot(mission_id)
