"""The FastAPI application: maps, missions, routes, maneuvers, vehicle sessions, simulations,
health, and the web page at ``/`` (see docs/api.md for every endpoint).

Errors, all ``{"detail": [{"loc", "msg", "type"}]}``: 400 for a body that is not UTF-8 JSON,
422 with the field and the reason (an RNDF/MDF ParseError with its line, a Lanelet2 or
CommonRoad document's with its line), 404 for unknown ids, 405 with ``Allow``, 409 for a
session owned by another worker, 413 for an oversize body, 429 for too many simulations, 501
when a map's format needs an optional package that is not installed (``missing_dependency``,
naming the ``interop`` extra), 503 when a solver runs past ``service.solver_time_limit_s``,
and a 500 only with a message. An infeasible maneuver or a missing route is a 200 with
``feasible``/``ok`` false and the reason.

Text fields are text: RNDF/MDF/scenario text is parsed as text, built-in names are names, and
nothing a client sends is opened as a path. Every handler that computes runs in a worker
thread (the event loop only routes), maneuvers through the solver gate (``limits``). The
endpoints live in ``maps_api`` (maps, missions, routes, MLR), ``vehicles_api`` (maneuvers,
sessions) and ``simulations_api`` (simulations, drives of a start and a goal); this module
builds the app, its error handlers, the health and web routes, and warms the solvers.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import tempfile
import traceback
from collections.abc import AsyncIterator
from importlib import resources
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from rndf import ParseError
from ssti_plan import __version__
from ssti_plan.api import LaneChangeQuery, PlannerError, TurnaroundQuery
from ssti_plan.config import Config, ConfigError, default_config
from ssti_plan.interop import MissingExtraError
from ssti_plan.service import maps_api, simulations_api, vehicles_api
from ssti_plan.service import models as M
from ssti_plan.service.common import err
from ssti_plan.service.limits import (
    BodySizeLimit,
    ClientGone,
    SolverGate,
    SolverTimeout,
    SolverWarmup,
)
from ssti_plan.service.sessions import NotFound, Store, WrongWorker

log = logging.getLogger("ssti_plan.service")

STATE_DIR_ENV = "SSTI_PLAN_STATE_DIR"
"""The shared state directory of all workers (set by ``ssti-plan serve``)."""
CONFIG_ENV = "SSTI_PLAN_CONFIG"
"""A config YAML for worker processes started by uvicorn (set by ``ssti-plan serve``)."""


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

    def build_solvers() -> None:
        """The lane-change NMPC and the turnaround problems, built once (under the maneuver
        lock, held by the warm-up) so that no request pays for (or times out on) the build."""
        p = store.maneuvers.planner
        p.plan_lane_change(LaneChangeQuery(8.0, 3.5, "left"))
        p.plan_turnaround(TurnaroundQuery(7.0))  # the K-turn phase problems
        p.plan_turnaround(TurnaroundQuery(16.0, 2))  # the U-turn

    warmup = SolverWarmup(store.maneuver_lock, build_solvers)
    gate = SolverGate(store.maneuver_lock, limits.solver_time_limit_s, warmup)

    @contextlib.asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        # in a thread: the server answers (health first of all) while the solvers build
        warmup.start()
        yield
        store.close()

    app = FastAPI(title="ssti-plan", version=__version__, lifespan=lifespan,
                  description="SSTI urban motion planner: routing, MLR, maneuvers, vehicle "
                              "sessions, simulations. See docs/api.md.")
    app.state.store = store
    app.state.gate = gate
    app.state.warmed = warmup.done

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
            r = err(400, ["body"], f"the body is not UTF-8 JSON ({exc.detail})",
                     "invalid_body")
        else:
            kind = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code,
                                                                     "http_error")
            msg = "not found" if exc.status_code == 404 else str(exc.detail)
            r = err(exc.status_code, ["path"], msg, kind)
        for k, v in (exc.headers or {}).items():  # 405: Allow
            r.headers[k] = v
        return r

    @app.exception_handler(ParseError)
    async def _parse(_: Request, exc: ParseError) -> JSONResponse:
        return err(422, ["body"], exc.message, "parse_error", line=exc.line, file=exc.file)

    @app.exception_handler(PlannerError)
    async def _planner(_: Request, exc: PlannerError) -> JSONResponse:
        return err(422, ["body", exc.field or "body"], str(exc), "value_error")

    @app.exception_handler(MissingExtraError)
    async def _extra(_: Request, exc: MissingExtraError) -> JSONResponse:
        # the server lacks an optional package (Lanelet2, commonroad-io): not the client's fault
        return err(501, ["body"], str(exc), "missing_dependency")

    @app.exception_handler(ConfigError)
    async def _config(_: Request, exc: ConfigError) -> JSONResponse:
        return err(422, ["body", "scenario"], str(exc), "config_error")

    @app.exception_handler(NotFound)
    async def _nf(_: Request, exc: NotFound) -> JSONResponse:
        return err(404, ["path", exc.kind], str(exc), "not_found")

    @app.exception_handler(WrongWorker)
    async def _ww(_: Request, exc: WrongWorker) -> JSONResponse:
        return err(409, ["path", "session"], str(exc), "wrong_worker")

    @app.exception_handler(SolverTimeout)
    async def _timeout(_: Request, exc: SolverTimeout) -> JSONResponse:
        return err(503, ["body"], str(exc), "solver_time_limit")

    @app.exception_handler(ClientGone)
    async def _gone(_: Request, exc: ClientGone) -> JSONResponse:
        # nobody reads it: the client disconnected before its solve started
        return err(499, ["request"], f"{exc}: client disconnected, not solved",
                    "client_gone")

    @app.exception_handler(OverflowError)
    async def _busy(_: Request, exc: OverflowError) -> JSONResponse:
        return err(429, ["body"], str(exc), "too_many")

    @app.exception_handler(Exception)
    async def _any(_: Request, exc: Exception) -> JSONResponse:
        log.error("unhandled error: %s", "".join(traceback.format_exception(exc)))
        return err(500, ["server"], f"internal error: {type(exc).__name__}: {exc}",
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

    maps_api.register(app, store)
    vehicles_api.register(app, store, gate)
    simulations_api.register(app, store)

    app.add_middleware(BodySizeLimit, max_bytes=limits.max_body_bytes)
    return app


def app_factory() -> FastAPI:
    """Factory for ``uvicorn --factory ssti_plan.service.app:app_factory`` (workers read the
    config and the state directory from the environment)."""
    return create_app()
