"""The FastAPI application: maps, missions, routes, maneuvers, vehicle sessions, simulations,
health, and the web page at ``/`` (see docs/api.md for every endpoint).

Errors, all ``{"detail": [{"loc", "msg", "type"}]}``: 400 for a body that is not UTF-8 JSON,
422 with the field and the reason (an RNDF/MDF ParseError with its line), 404 for unknown ids,
405 with ``Allow``, 409 for a session owned by another worker, 413 for an oversize body, 429
for too many simulations, 503 when a solver runs past ``service.solver_time_limit_s``, and a
500 only with a message. An infeasible maneuver or a missing route is a 200 with
``feasible``/``ok`` false and the reason.

Text fields are text: RNDF/MDF/scenario text is parsed as text, built-in names are names, and
nothing a client sends is opened as a path. Every handler that computes runs in a worker
thread (the event loop only routes), maneuvers through the solver gate (``limits``).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import os
import re
import tempfile
import threading
import time
import traceback
from collections.abc import AsyncIterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import (
    FileResponse,
    HTMLResponse,
    JSONResponse,
    Response,
    StreamingResponse,
)
from starlette.exceptions import HTTPException as StarletteHTTPException

import rndf
from rndf import ParseError
from ssti_plan import __version__
from ssti_plan.api import (
    LaneChangeQuery,
    ObjectState,
    Planner,
    PlannerError,
    RouteOutcome,
    TurnaroundQuery,
    WorldState,
)
from ssti_plan.config import Config, ConfigError, default_config
from ssti_plan.routing import Pose
from ssti_plan.service import limits as L
from ssti_plan.service import models as M
from ssti_plan.service.limits import BodySizeLimit, ClientGone, SolverGate, SolverTimeout
from ssti_plan.service.sessions import NotFound, Store, WrongWorker

log = logging.getLogger("ssti_plan.service")

STATE_DIR_ENV = "SSTI_PLAN_STATE_DIR"
"""The shared state directory of all workers (set by ``ssti-plan serve``)."""
CONFIG_ENV = "SSTI_PLAN_CONFIG"
"""A config YAML for worker processes started by uvicorn (set by ``ssti-plan serve``)."""
SIM_FILES = ("run.json", "trace.csv", "obstacles.csv", "map.geojson", "run.png", "traces.png",
             "run.png.json", "traces.png.json")
_SAFE_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def _err(status: int, loc: list[str | int], msg: str, typ: str, **extra: Any) -> JSONResponse:
    item = {"loc": loc, "msg": msg, "type": typ, **extra}
    return JSONResponse({"detail": [item]}, status_code=status)


def _check_id(kind: str, ident: str) -> str:
    if not _SAFE_ID.match(ident):
        raise NotFound(kind, ident)
    return ident


def _r(x: float) -> float:
    return round(float(x), 3)


def route_out(net: rndf.RoadNetwork, planner: Planner, out: RouteOutcome) -> M.RouteOut:
    if not out.ok or out.route is None:
        return M.RouteOut(ok=False, reason=out.reason)
    r = out.route
    g = planner.routes.graph
    xy = [(_r(g.xy[g.index[n]][0]), _r(g.xy[g.index[n]][1])) for n in r.nodes]
    legs = [M.LegOut(index=leg.index, from_id=str(leg.from_id), to_id=str(leg.to_id),
                     checkpoint=leg.checkpoint, length_m=_r(leg.length_m),
                     travel_time_s=_r(leg.travel_time_s), nodes=[str(n) for n in leg.nodes])
            for leg in r.legs]
    excluded = sorted(str(w) for w in r.excluded.node_ids()) if r.excluded else []
    return M.RouteOut(ok=True, length_m=_r(r.length_m), travel_time_s=_r(r.travel_time_s),
                      cost=_r(r.cost), nodes=[str(n) for n in r.nodes],
                      kinds=[k.label for k in r.kinds], xy=xy, legs=legs, excluded=excluded,
                      query_s=r.query_s)


def geometry_out(mid: str, p: Planner) -> M.MapGeometryOut:
    net = p.network
    assert net is not None
    info = p.map_info()
    lanes, stops, cps, zones = [], [], [], []
    default_w = p.config.map.default_lane_width_m
    for lane in net.lanes():
        lanes.append(M.LaneGeom(id=str(lane.id), width_m=lane.width_m or default_w,
                                xy=[(_r(w.x_m), _r(w.y_m)) for w in lane.waypoints]))
    for cp in net.checkpoints():
        w = net.waypoint(cp.waypoint_id)
        cps.append(M.CheckpointGeom(id=str(cp.waypoint_id), checkpoint=int(cp.checkpoint_id),
                                    x_m=_r(w.x_m), y_m=_r(w.y_m)))
    for lane in net.lanes():
        for s in lane.stops:
            w = net.waypoint(s)
            stops.append(M.PointGeom(id=str(s), x_m=_r(w.x_m), y_m=_r(w.y_m)))
    for z in net.zones:
        zones.append(M.ZoneGeom(
            id=str(z.id), perimeter=[(_r(w.x_m), _r(w.y_m)) for w in z.perimeter.points],
            spots=[[(_r(w.x_m), _r(w.y_m)) for w in s.waypoints] for s in z.spots]))
    g = p.routes.graph
    nodes = [M.PointGeom(id=str(n), x_m=_r(x), y_m=_r(y))
             for n, (x, y) in zip(g.ids, g.xy.tolist(), strict=True)]
    return M.MapGeometryOut(id=mid, bounds_m=info.bounds_m, lanes=lanes, stops=stops,
                            checkpoints=cps, zones=zones, nodes=nodes)


def _stretch_xy(xy: np.ndarray, stations: np.ndarray, s0_m: float, s1_m: float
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


def _fast(model: M.Out, status: int = 200) -> Response:
    """The already-validated response model as JSON (skips FastAPI's second validation of the
    return value against ``response_model``, which stays declared for the OpenAPI schema)."""
    return Response(model.model_dump_json(), status_code=status, media_type="application/json")


def _num(x: float | None) -> float | None:
    return M.finite(x)


_DESCRIPTIONS = {
    400: "the body is not UTF-8 JSON",
    404: "unknown id",
    409: "the session lives in another worker process",
    413: "the body is larger than service.max_body_bytes",
    422: "bad input: loc names the field, msg the reason",
    429: "service.max_simulations already queued or running",
    503: "a solver ran past service.solver_time_limit_s, or waited too long for its turn",
}


def _responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The OpenAPI ``responses`` of the error statuses a route can answer."""
    return {c: {"model": M.ErrorOut, "description": _DESCRIPTIONS[c]} for c in codes}


BODY_ERRORS = (400, 413, 422)
"""What any route with a JSON body can answer besides its own statuses."""


def _no_yaml_aliases(text: str) -> None:
    """Refuse YAML anchors/aliases in a client's scenario (a few lines of aliases expand to
    an exponentially large document)."""
    import yaml

    try:
        for tok in yaml.scan(text, Loader=yaml.SafeLoader):
            if isinstance(tok, yaml.AliasToken | yaml.AnchorToken):
                raise PlannerError("scenario: YAML anchors and aliases are not accepted",
                                   "scenario")
    except yaml.YAMLError:
        return  # parse_scenario reports it with its line


def create_app(config: Config | None = None, state_dir: str | Path | None = None) -> FastAPI:
    """The application. ``config``: the effective config (default: ``$SSTI_PLAN_CONFIG`` or
    the package defaults); ``state_dir``: shared by all workers (default
    ``$SSTI_PLAN_STATE_DIR`` or a fresh temporary directory)."""
    if config is None:
        from ssti_plan.config import load_config

        path = os.environ.get(CONFIG_ENV)
        config = load_config(path).config if path else default_config()
    sd = Path(state_dir or os.environ.get(STATE_DIR_ENV) or tempfile.mkdtemp(prefix="ssti-"))
    store = Store(config, sd)
    limits = config.service
    gate = SolverGate(store.maneuver_lock, limits.solver_time_limit_s)
    warmed = threading.Event()

    def warm_solvers() -> None:
        """Build the lane-change NMPC and the turnaround problems once, under the maneuver
        lock, so that no request pays for (or times out on) the build."""
        try:
            with store.maneuver_lock:
                p = store.maneuvers.planner
                p.plan_lane_change(LaneChangeQuery(8.0, 3.5, "left"))
                p.plan_turnaround(TurnaroundQuery(7.0))  # the K-turn phase problems
                p.plan_turnaround(TurnaroundQuery(16.0, 2))  # the U-turn
        except Exception:  # a failed warm-up only costs the first request the build
            log.error("solver warm-up failed: %s", traceback.format_exc())
        finally:
            warmed.set()

    @contextlib.asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        # in a thread: the server answers (health first of all) while the solvers build
        threading.Thread(target=warm_solvers, name="ssti-warm", daemon=True).start()
        yield
        store.close()

    app = FastAPI(title="ssti-plan", version=__version__, lifespan=lifespan,
                  description="SSTI urban motion planner: routing, MLR, maneuvers, vehicle "
                              "sessions, simulations. See docs/api.md.")
    app.state.store = store
    app.state.gate = gate
    app.state.warmed = warmed

    # ---- error handling --------------------------------------------------------------------
    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        items = []
        for e in exc.errors():
            items.append({"loc": [str(x) if not isinstance(x, int) else x for x in e["loc"]],
                          "msg": str(e["msg"]), "type": str(e["type"])})
        return JSONResponse({"detail": items}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:  # FastAPI: the body is not decodable (not UTF-8, ...)
            r = _err(400, ["body"], f"the body is not UTF-8 JSON ({exc.detail})",
                     "invalid_body")
        else:
            kind = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code,
                                                                     "http_error")
            msg = "not found" if exc.status_code == 404 else str(exc.detail)
            r = _err(exc.status_code, ["path"], msg, kind)
        for k, v in (exc.headers or {}).items():  # 405: Allow
            r.headers[k] = v
        return r

    @app.exception_handler(ParseError)
    async def _parse(_: Request, exc: ParseError) -> JSONResponse:
        return _err(422, ["body"], exc.message, "parse_error", line=exc.line, file=exc.file)

    @app.exception_handler(PlannerError)
    async def _planner(_: Request, exc: PlannerError) -> JSONResponse:
        return _err(422, ["body", exc.field or "body"], str(exc), "value_error")

    @app.exception_handler(ConfigError)
    async def _config(_: Request, exc: ConfigError) -> JSONResponse:
        return _err(422, ["body", "scenario"], str(exc), "config_error")

    @app.exception_handler(NotFound)
    async def _nf(_: Request, exc: NotFound) -> JSONResponse:
        return _err(404, ["path", exc.kind], str(exc), "not_found")

    @app.exception_handler(WrongWorker)
    async def _ww(_: Request, exc: WrongWorker) -> JSONResponse:
        return _err(409, ["path", "session"], str(exc), "wrong_worker")

    @app.exception_handler(SolverTimeout)
    async def _timeout(_: Request, exc: SolverTimeout) -> JSONResponse:
        return _err(503, ["body"], str(exc), "solver_time_limit")

    @app.exception_handler(ClientGone)
    async def _gone(_: Request, exc: ClientGone) -> JSONResponse:
        # nobody reads it: the client disconnected before its solve started
        return _err(499, ["request"], f"{exc}: client disconnected, not solved",
                    "client_gone")

    @app.exception_handler(OverflowError)
    async def _busy(_: Request, exc: OverflowError) -> JSONResponse:
        return _err(429, ["body"], str(exc), "too_many")

    @app.exception_handler(Exception)
    async def _any(_: Request, exc: Exception) -> JSONResponse:
        log.error("unhandled error: %s", "".join(traceback.format_exception(exc)))
        return _err(500, ["server"], f"internal error: {type(exc).__name__}: {exc}",
                    "internal_error")

    # ---- health, web -----------------------------------------------------------------------
    @app.get("/api/health", response_model=M.HealthOut, tags=["health"])
    async def health() -> M.HealthOut:
        return M.HealthOut(status="ok", version=__version__, worker_pid=store.pid,
                           maps_loaded=store.n_maps, sessions=store.n_sessions,
                           simulations=store.n_simulations)

    web = resources.files("ssti_plan.web")

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    async def index() -> HTMLResponse:
        return HTMLResponse(web.joinpath("index.html").read_text("utf-8"))

    @app.get("/static/{name}", include_in_schema=False)
    async def static(name: str) -> Response:
        types = {".js": "text/javascript", ".css": "text/css"}
        suffix = Path(name).suffix
        if not re.fullmatch(r"[a-z_]+\.(js|css)", name) or not web.joinpath(name).is_file():
            raise NotFound("file", name)
        return Response(web.joinpath(name).read_text("utf-8"), media_type=types[suffix])

    # ---- maps ------------------------------------------------------------------------------
    @app.get("/api/maps/builtin", response_model=list[str], tags=["maps"])
    async def builtin_maps() -> list[str]:
        return [n for n in rndf.builtin_names() if "mdf" not in n]

    def _map_out(mid: str, p: Planner) -> M.MapOut:
        i = p.map_info()
        return M.MapOut(id=mid, name=i.name, segments=i.segments, lanes=i.lanes, zones=i.zones,
                        waypoints=i.waypoints, checkpoints=i.checkpoints, bounds_m=i.bounds_m)

    @app.post("/api/maps", response_model=M.MapOut, status_code=201, tags=["maps"],
              responses=_responses(*BODY_ERRORS))
    async def add_map(body: M.MapIn) -> M.MapOut:
        def work() -> Response:
            mid, p = store.add_map(body.builtin, body.rndf, body.name)
            return _fast(_map_out(mid, p), 201)

        return await asyncio.to_thread(work)

    @app.get("/api/maps/{map_id}", response_model=M.MapOut, tags=["maps"],
             responses=_responses(404))
    async def get_map(map_id: str) -> M.MapOut:
        def work() -> Response:
            slot = store.map_slot(_check_id("map", map_id))
            return _fast(_map_out(map_id, slot.planner))

        return await asyncio.to_thread(work)

    @app.get("/api/maps/{map_id}/geometry", response_model=M.MapGeometryOut, tags=["maps"],
             responses=_responses(404))
    async def map_geometry(map_id: str) -> M.MapGeometryOut:
        def work() -> Response:
            slot = store.map_slot(_check_id("map", map_id))
            with slot.lock:
                return _fast(geometry_out(map_id, slot.planner))

        return await asyncio.to_thread(work)

    # ---- missions --------------------------------------------------------------------------
    @app.post("/api/maps/{map_id}/missions", response_model=M.MissionOut, status_code=201,
              tags=["missions"], responses=_responses(404, *BODY_ERRORS))
    async def add_mission(map_id: str, body: M.MissionIn) -> M.MissionOut:
        _check_id("map", map_id)

        def work() -> Response:
            sid, cps = store.add_mission(map_id, body.builtin, body.mdf, body.checkpoints,
                                         body.name)
            return _fast(M.MissionOut(id=sid, map_id=map_id, checkpoints=list(cps)), 201)

        return await asyncio.to_thread(work)

    @app.get("/api/missions/{mission_id}", response_model=M.MissionOut, tags=["missions"],
             responses=_responses(404))
    async def get_mission(mission_id: str) -> M.MissionOut:
        def work() -> Response:
            spec = store.mission_spec(_check_id("mission", mission_id))
            slot = store.mission_slot(mission_id)
            return _fast(M.MissionOut(id=mission_id, map_id=spec["map_id"],
                                      checkpoints=list(slot.planner.checkpoints)))

        return await asyncio.to_thread(work)

    @app.post("/api/missions/{mission_id}/route", response_model=M.RouteOut, tags=["routes"],
              responses=_responses(404, *BODY_ERRORS))
    async def mission_route(mission_id: str, body: M.MissionRouteIn) -> M.RouteOut:
        def work() -> Response:
            slot = store.mission_slot(_check_id("mission", mission_id))
            with slot.lock:
                p = slot.planner
                out = p.mission(body.start, body.exclude)
                return _fast(route_out(p.network, p, out))

        return await asyncio.to_thread(work)

    # ---- routes ----------------------------------------------------------------------------
    def _route_slot(map_id: str, mission_id: str | None):
        _check_id("map", map_id)
        if mission_id is None:
            return store.map_slot(map_id)
        spec = store.mission_spec(_check_id("mission", mission_id))
        if spec["map_id"] != map_id:
            raise PlannerError(f"mission {mission_id} belongs to map {spec['map_id']}, "
                               f"not {map_id}", "mission_id")
        return store.mission_slot(mission_id)

    def _start(body: M.RouteIn) -> Any:
        if isinstance(body.start, M.PoseIn):
            return Pose(body.start.x_m, body.start.y_m, body.start.yaw_rad)
        return body.start

    @app.post("/api/maps/{map_id}/routes", response_model=M.RouteOut, tags=["routes"],
              responses=_responses(404, *BODY_ERRORS))
    async def route(map_id: str, body: M.RouteIn) -> M.RouteOut:
        def work() -> Response:
            slot = _route_slot(map_id, body.mission_id)
            with slot.lock:
                p = slot.planner
                out = p.route(body.goal, _start(body), body.exclude)
                return _fast(route_out(p.network, p, out))

        return await asyncio.to_thread(work)

    @app.post("/api/maps/{map_id}/mlr", response_model=M.MlrOut, tags=["routes"],
              responses=_responses(404, *BODY_ERRORS))
    async def mlr(map_id: str, body: M.RouteIn) -> M.MlrOut:
        return await asyncio.to_thread(_mlr, map_id, body)

    def _mlr(map_id: str, body: M.RouteIn) -> Response:
        slot = _route_slot(map_id, body.mission_id)
        with slot.lock:
            p = slot.planner
            out = p.route(body.goal, _start(body), body.exclude)
            ro = route_out(p.network, p, out)
            if not out.ok:
                return _fast(M.MlrOut(route=ro, lanes=[]))
            m = p.mlr(out.route)
            lanes = []
            for ln in m.lanes:
                pts = _stretch_xy(ln.polyline.xy, ln.polyline.stations, ln.s_start_m,
                                  ln.s_end_m)
                lanes.append(M.MlrLaneOut(
                    index=ln.index, group=ln.group,
                    lane=None if ln.lane is None else str(ln.lane), zone=ln.zone, role=ln.role,
                    s_start_m=_r(ln.s_start_m), s_end_m=_r(ln.s_end_m), left=ln.left,
                    right=ln.right, opposing=list(ln.opposing), next=ln.next, prev=ln.prev,
                    xy=[(_r(x), _r(y)) for x, y in pts]))
            return _fast(M.MlrOut(route=ro, lanes=lanes))

    # ---- maneuvers -------------------------------------------------------------------------
    def _traj(tr: Any) -> list[list[float]]:
        if tr is None:
            return []
        return [[round(v, 4) for v in row] for row in tr.to_list()]

    @app.post("/api/maneuvers/lane-change", response_model=M.ManeuverOut, tags=["maneuvers"],
              responses=_responses(503, *BODY_ERRORS))
    async def lane_change(body: M.LaneChangeIn, request: Request) -> M.ManeuverOut:
        q = LaneChangeQuery(body.speed_mps, body.lane_width_m, body.direction, body.obstacle_s_m)

        def solve() -> M.ManeuverOut:
            plan = store.maneuvers.planner.plan_lane_change(q)  # under the gate's lock
            res = plan.result
            return M.ManeuverOut(
                kind="lane_change", feasible=plan.feasible, status=res.status.value,
                reason="" if plan.feasible else res.message or res.status.value,
                length_m=_num(plan.length_m), duration_s=_num(plan.duration_s),
                solve_time_s=res.solve_time_s,
                trajectory=_traj(res.trajectory) if plan.feasible else [])

        return _fast(await gate.run(solve, "lane change", request.receive))

    @app.post("/api/maneuvers/turnaround", response_model=M.ManeuverOut, tags=["maneuvers"],
              responses=_responses(503, *BODY_ERRORS))
    async def turnaround(body: M.TurnaroundIn, request: Request) -> M.ManeuverOut:
        from maneuvers import Box

        try:
            boxes = tuple(Box(b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m) for b in body.obstacles)
        except ValueError as exc:
            raise PlannerError(str(exc), "obstacles") from None
        q = TurnaroundQuery(body.road_width_m, body.lanes_each_way, body.space_ahead_m,
                            body.space_behind_m, boxes)

        def solve() -> M.ManeuverOut:
            res = store.maneuvers.planner.plan_turnaround(q)  # under the gate's lock
            tr = res.trajectory
            return M.ManeuverOut(
                kind=res.kind.value, feasible=res.feasible, status=res.result.status.value,
                reason=res.reason, length_m=_num(tr.length_m) if tr is not None else None,
                duration_s=_num(tr.duration_s) if tr is not None else None, cusps=res.cusps,
                solve_time_s=res.solve_time_s, trajectory=_traj(tr))

        return _fast(await gate.run(solve, "turnaround", request.receive))

    # ---- vehicle sessions ------------------------------------------------------------------
    @app.post("/api/sessions", response_model=M.SessionOut, status_code=201, tags=["sessions"],
              responses=_responses(404, *BODY_ERRORS))
    async def add_session(body: M.SessionIn) -> M.SessionOut:
        return await asyncio.to_thread(_add_session, body)

    def _add_session(body: M.SessionIn) -> Response:
        slot = _route_slot(body.map_id, body.mission_id)
        with slot.lock:
            base = slot.planner
            if body.goal is not None:
                out = base.route(body.goal, body.start)
            else:
                out = base.mission(body.start)
            ro = route_out(base.network, base, out)
        if not out.ok or out.route is None:
            return _err(422, ["body", "goal"], f"no route: {out.reason}", "no_route")
        if out.route.length_m > L.MAX_SESSION_ROUTE_M:
            return _err(422, ["body", "goal" if body.goal is not None else "mission_id"],
                        f"the route is {out.route.length_m / 1000:.1f} km long; a session "
                        f"drives at most {L.MAX_SESSION_ROUTE_M / 1000:g} km", "route_too_long")
        p = Planner(store.config, map=base.network)
        if base.mission_spec is not None:
            p.load_mission(base.mission_spec)
        p.share_routes(base)  # the graph is read-only once built: share it
        p.start_drive(out.route)
        sess = store.add_session(p, out.route.length_m)
        sess.map_id = body.map_id
        x, y, yaw = p.start_pose()
        return _fast(M.SessionOut(id=sess.id, map_id=body.map_id, route=ro,
                                  start_pose=(_r(x), _r(y), round(float(yaw), 5))), 201)

    @app.post("/api/sessions/{session_id}/step", response_model=M.StepOut, tags=["sessions"],
              responses=_responses(404, 409, *BODY_ERRORS))
    async def step(session_id: str, body: M.StepIn) -> M.StepOut:
        return await asyncio.to_thread(_step, session_id, body)

    def _step(session_id: str, body: M.StepIn) -> Response:
        sess = store.session(_check_id("session", session_id))
        objs = tuple(ObjectState(o.id, o.x_m, o.y_m, o.yaw_rad, o.length_m, o.width_m,
                                 o.vx_mps, o.vy_mps) for o in body.objects)
        w = WorldState(body.t_s, body.x_m, body.y_m, body.yaw_rad, body.v_mps, body.accel_mps2,
                       body.steer_rad, objs, body.dt_s)
        with sess.slot.lock:
            r = sess.slot.planner.step(w)
            sess.steps += 1
            n = sess.steps
        c = r.command
        return _fast(M.StepOut(
            session_id=session_id, step=n, behavior=r.behavior,
            command=M.CommandOut(steer_rad=c.steer_rad, accel_mps2=c.accel_mps2, gear=c.gear,
                                 turn_signal=c.turn_signal, source=c.source),
            trajectory=[(_r(a), _r(b), round(yw, 5), _r(v)) for a, b, yw, v in r.trajectory],
            lead_id=r.lead_id, lead_gap_m=_num(r.lead_gap_m), progress_m=r.progress_m,
            lateral_error_m=r.lateral_error_m, events=list(r.events),
            checkpoints_reached=list(r.checkpoints_reached), done=r.done,
            decision=r.decision, decision_reason=r.decision_reason, cim_mode=r.cim_mode))

    @app.delete("/api/sessions/{session_id}", status_code=204, tags=["sessions"],
                responses=_responses(404, 409))
    async def drop_session(session_id: str) -> Response:
        await asyncio.to_thread(store.drop_session, _check_id("session", session_id))
        return Response(status_code=204)

    # ---- simulations -----------------------------------------------------------------------
    def _scenario(body: M.SimulationIn) -> tuple[Any, Path | None]:
        from ssti_plan.sim.scenario import parse_scenario

        if body.builtin is not None:
            if body.builtin not in M.BUILTIN_SCENARIOS:
                raise PlannerError(f"unknown built-in scenario {body.builtin!r}", "builtin")
            text = resources.files("ssti_plan.scenarios").joinpath(
                f"{body.builtin}.yaml").read_text("utf-8")
        else:
            text = body.scenario or ""
            _no_yaml_aliases(text)
        return parse_scenario(text, "scenario"), None

    def _resolve_sources(sc: Any, d: Path) -> Any:
        """Scenario map/mission: built-in names, or ids uploaded to this service (written
        into the run directory). A path is refused (no server-side paths from clients)."""
        upd: dict[str, Any] = {}
        if sc.map in M.BUILTIN_MDFS:
            raise PlannerError(f"scenario map {sc.map!r} is an MDF, not a map", "scenario.map")
        if isinstance(sc.mission, str) and sc.mission in M.BUILTIN_MAPS:
            raise PlannerError(f"scenario mission {sc.mission!r} is an RNDF, not an MDF",
                               "scenario.mission")
        if sc.map not in rndf.builtin_names():
            spec = store.map_spec(sc.map) if _SAFE_ID.match(sc.map) else None
            if spec is None:
                raise PlannerError(f"scenario map {sc.map!r}: give a built-in map or a map id",
                                   "scenario.map")
            if spec.get("builtin"):
                upd["map"] = spec["builtin"]
            else:
                (d / "map.rndf").write_text(spec["rndf"], "utf-8")
                upd["map"] = "map.rndf"
        if isinstance(sc.mission, str) and sc.mission not in rndf.builtin_names():
            ms = store.mission_spec(sc.mission) if _SAFE_ID.match(sc.mission) else None
            if ms is None:
                raise PlannerError(f"scenario mission {sc.mission!r}: give a built-in MDF, a "
                                   "mission id or a checkpoint list", "scenario.mission")
            if ms.get("builtin"):
                upd["mission"] = ms["builtin"]
            elif ms.get("mdf"):
                (d / "mission.mdf").write_text(ms["mdf"], "utf-8")
                upd["mission"] = "mission.mdf"
            else:
                upd["mission"] = tuple(ms["checkpoints"])
        return sc.model_copy(update=upd) if upd else sc

    @app.post("/api/simulations", response_model=M.SimulationOut, status_code=202,
              tags=["simulations"], responses=_responses(429, *BODY_ERRORS))
    async def start_simulation(body: M.SimulationIn) -> M.SimulationOut:
        return await asyncio.to_thread(_start_simulation, body)

    def _start_simulation(body: M.SimulationIn) -> Response:
        try:
            sc, _ = _scenario(body)
        except ConfigError as exc:
            return _err(422, ["body", "scenario"], str(exc), "scenario_error")
        sim_id, d = store.new_sim()
        try:
            sc = _resolve_sources(sc, d)
        except (PlannerError, NotFound) as exc:
            store.set_status(d, "failed", error=str(exc))
            return _err(422, ["body", "scenario"], str(exc), "scenario_error")
        images = body.images

        def work() -> None:
            from ssti_plan.sim.record import write_outputs

            store.set_status(d, "running")
            last_wall_s = -math.inf
            last: dict[str, Any] | None = None  # the last SimProgress report, as JSON

            def progress(sp: Any) -> None:  # status.json at most every 0.5 s of wall time
                nonlocal last_wall_s, last
                last = sp.to_json()
                now = time.monotonic()
                if now - last_wall_s >= 0.5 and not sp.done:
                    last_wall_s = now
                    store.set_status(d, "running", progress=last)

            try:
                p = Planner(store.config)
                result = p.simulate(sc, base_dir=d, progress=progress)
                doc = result.to_json()
                if images:
                    write_outputs(result, d / "out")
                else:
                    (d / "out").mkdir(exist_ok=True)
                    (d / "out" / "run.json").write_text(json.dumps(doc, indent=2), "utf-8")
                np.save(d / "path.npy", result.trace[:, 1:3] if len(result.trace) else
                        np.zeros((0, 2)))
                files = sorted(f.name for f in (d / "out").iterdir())
                store.set_status(d, "done", result=doc, files=files,
                                 progress=last)
            except Exception as exc:  # a failed run is a status, reported to the poller
                log.error("simulation %s failed: %s", sim_id, traceback.format_exc())
                store.set_status(d, "failed", error=f"{type(exc).__name__}: {exc}",
                                 progress=last)

        store.submit(work)
        return _fast(M.SimulationOut(id=sim_id, status="queued"), 202)

    @app.get("/api/simulations/{sim_id}", response_model=M.SimulationOut, tags=["simulations"],
             responses=_responses(404))
    async def get_simulation(sim_id: str) -> M.SimulationOut:
        def work() -> Response:  # a finished run's status holds its whole run.json
            st = store.status(_check_id("simulation", sim_id))
            return _fast(M.SimulationOut(id=sim_id, status=st.get("status", "failed"),
                                         error=st.get("error", ""), result=st.get("result"),
                                         files=st.get("files", []),
                                         progress=st.get("progress")))

        return await asyncio.to_thread(work)

    @app.get("/api/simulations/{sim_id}/events", tags=["simulations"],
             responses={200: {"content": {"text/event-stream": {}},
                              "description": "server-sent events: `progress` with the "
                              "status and the progress report whenever they change, every "
                              "0.25 s at most, the last one when the run is done or failed"},
                        **_responses(404)})
    async def sim_events(sim_id: str) -> StreamingResponse:
        d = await asyncio.to_thread(store.sim_dir, _check_id("simulation", sim_id))

        async def stream() -> AsyncIterator[str]:
            last: dict[str, Any] | None = None
            while True:
                st = await asyncio.to_thread(store.status_of, d)
                doc = {"status": st.get("status", "failed"), "progress": st.get("progress"),
                       "error": st.get("error", "")}
                if doc != last:
                    last = doc
                    yield f"event: progress\ndata: {json.dumps(doc)}\n\n"
                if doc["status"] in ("done", "failed"):
                    return
                await asyncio.sleep(0.25)

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache"})

    @app.get("/api/simulations/{sim_id}/path", response_model=M.PathOut, tags=["simulations"],
             responses=_responses(404))
    async def sim_path(sim_id: str) -> M.PathOut:
        def work() -> Response:
            d = store.sim_dir(_check_id("simulation", sim_id))
            f = d / "path.npy"
            if not f.is_file():
                raise NotFound("finished simulation", sim_id)
            xy = np.load(f, allow_pickle=False)
            step = max(1, len(xy) // 4000)
            return _fast(M.PathOut(id=sim_id, xy=[(_r(x), _r(y)) for x, y in xy[::step].tolist()
                                                  if math.isfinite(x) and math.isfinite(y)]))

        return await asyncio.to_thread(work)

    @app.get("/api/simulations/{sim_id}/files/{name}", tags=["simulations"],
             responses={200: {"content": {"application/json": {}, "image/png": {},
                                          "text/csv": {}}}, **_responses(404)})
    async def sim_file(sim_id: str, name: str) -> FileResponse:
        d = store.sim_dir(_check_id("simulation", sim_id))
        if name not in SIM_FILES or not (d / "out" / name).is_file():
            raise NotFound("simulation file", name)
        return FileResponse(d / "out" / name)

    app.add_middleware(BodySizeLimit, max_bytes=limits.max_body_bytes)
    return app


def app_factory() -> FastAPI:
    """Factory for ``uvicorn --factory ssti_plan.service.app:app_factory`` (workers read the
    config and the state directory from the environment)."""
    return create_app()
