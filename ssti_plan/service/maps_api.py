"""The map, mission and route endpoints: upload and geometry, missions, routes, the MLR."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from fastapi import FastAPI
from fastapi.responses import Response

import rndf
from rndf import ParseError
from ssti_plan.routing import Pose
from ssti_plan.schemas import imported_map_info_out, map_info_out
from ssti_plan.service import models as M
from ssti_plan.service.common import (
    BODY_ERRORS,
    check_id,
    err,
    fast,
    geometry_out,
    map_format_of,
    r3,
    responses,
    route_out,
    route_slot,
    stretch_xy,
)
from ssti_plan.service.sessions import PlannerSlot, Store


def register(app: FastAPI, store: Store) -> None:
    """Add the map, mission and route endpoints to ``app``."""
    # ---- maps ------------------------------------------------------------------------------
    @app.get("/api/maps/builtin", response_model=list[str], tags=["maps"])
    async def builtin_maps() -> list[str]:
        return [n for n in rndf.builtin_names() if "mdf" not in n]

    def _map_out(mid: str, slot: PlannerSlot) -> M.MapOut:
        """``ssti-plan map info --json``'s document with the map's id; for a Lanelet2 or
        CommonRoad map also what ``map info --json FILE`` prints for the file."""
        if slot.imported is not None and slot.imported_info is None:  # under slot.lock
            from ssti_plan.interop.summary import summary_of

            slot.imported_info = imported_map_info_out(summary_of(slot.imported))
        return M.MapOut(id=mid, **dict(map_info_out(slot.planner.network)),
                        format=map_format_of(slot), imported=slot.imported_info)

    async def _on_map(map_id: str, view: Callable[[PlannerSlot], M.Out]) -> Response:
        """``view`` of the map's slot, computed in a worker thread under its lock."""
        def work() -> Response:
            slot = store.map_slot(check_id("map", map_id))
            with slot.lock:
                return fast(view(slot))

        return await asyncio.to_thread(work)

    @app.post("/api/maps", response_model=M.MapOut, status_code=201, tags=["maps"],
              responses=responses(501, *BODY_ERRORS))
    async def add_map(body: M.MapIn) -> M.MapOut:
        def work() -> Response:
            field = "text" if body.text is not None else "rndf"
            text = body.text if body.text is not None else body.rndf
            fmt = body.format if body.text is not None else "rndf"
            try:
                mid, slot = store.add_map(body.builtin, text, body.name, fmt, field)
            except ParseError as exc:
                if field == "rndf":
                    raise  # the RNDF answer as it always was (loc ["body"])
                return err(422, ["body", field], exc.message, "parse_error", line=exc.line,
                           file=exc.file)
            with slot.lock:
                return fast(_map_out(mid, slot), 201)

        return await asyncio.to_thread(work)

    @app.get("/api/maps/{map_id}", response_model=M.MapOut, tags=["maps"],
             responses=responses(404))
    async def get_map(map_id: str) -> M.MapOut:
        return await _on_map(map_id, lambda slot: _map_out(map_id, slot))

    @app.get("/api/maps/{map_id}/geometry", response_model=M.MapGeometryOut, tags=["maps"],
             responses=responses(404))
    async def map_geometry(map_id: str) -> M.MapGeometryOut:
        return await _on_map(map_id, lambda slot: geometry_out(map_id, slot))

    # ---- missions --------------------------------------------------------------------------
    @app.post("/api/maps/{map_id}/missions", response_model=M.MissionOut, status_code=201,
              tags=["missions"], responses=responses(404, *BODY_ERRORS))
    async def add_mission(map_id: str, body: M.MissionIn) -> M.MissionOut:
        check_id("map", map_id)

        def work() -> Response:
            sid, cps = store.add_mission(map_id, body.builtin, body.mdf, body.checkpoints,
                                         body.name)
            return fast(M.MissionOut(id=sid, map_id=map_id, checkpoints=list(cps)), 201)

        return await asyncio.to_thread(work)

    @app.get("/api/missions/{mission_id}", response_model=M.MissionOut, tags=["missions"],
             responses=responses(404))
    async def get_mission(mission_id: str) -> M.MissionOut:
        def work() -> Response:
            spec = store.mission_spec(check_id("mission", mission_id))
            slot = store.mission_slot(mission_id)
            return fast(M.MissionOut(id=mission_id, map_id=spec["map_id"],
                                      checkpoints=list(slot.planner.checkpoints)))

        return await asyncio.to_thread(work)

    @app.post("/api/missions/{mission_id}/route", response_model=M.RouteOut, tags=["routes"],
              responses=responses(404, *BODY_ERRORS))
    async def mission_route(mission_id: str, body: M.MissionRouteIn) -> M.RouteOut:
        def work() -> Response:
            slot = store.mission_slot(check_id("mission", mission_id))
            with slot.lock:
                p = slot.planner
                out = p.mission(body.start, body.exclude)
                return fast(route_out(p, out))

        return await asyncio.to_thread(work)

    # ---- routes ----------------------------------------------------------------------------
    def _start(body: M.RouteIn) -> Any:
        if isinstance(body.start, M.PoseIn):
            return Pose(body.start.x_m, body.start.y_m, body.start.yaw_rad)
        return body.start

    @app.post("/api/maps/{map_id}/routes", response_model=M.RouteOut, tags=["routes"],
              responses=responses(404, *BODY_ERRORS))
    async def route(map_id: str, body: M.RouteIn) -> M.RouteOut:
        def work() -> Response:
            slot = route_slot(store, map_id, body.mission_id)
            with slot.lock:
                p = slot.planner
                out = p.route(body.goal, _start(body), body.exclude)
                return fast(route_out(p, out))

        return await asyncio.to_thread(work)

    @app.post("/api/maps/{map_id}/mlr", response_model=M.MlrOut, tags=["routes"],
              responses=responses(404, *BODY_ERRORS))
    async def mlr(map_id: str, body: M.RouteIn) -> M.MlrOut:
        return await asyncio.to_thread(_mlr, map_id, body)

    def _mlr(map_id: str, body: M.RouteIn) -> Response:
        slot = route_slot(store, map_id, body.mission_id)
        with slot.lock:
            p = slot.planner
            out = p.route(body.goal, _start(body), body.exclude)
            ro = route_out(p, out)
            if not out.ok:
                return fast(M.MlrOut(route=ro, lanes=[]))
            m = p.mlr(out.route)
            lanes = []
            for ln in m.lanes:
                pts = stretch_xy(ln.polyline.xy, ln.polyline.stations, ln.s_start_m,
                                  ln.s_end_m)
                lanes.append(M.MlrLaneOut(
                    index=ln.index, group=ln.group,
                    lane=None if ln.lane is None else str(ln.lane), zone=ln.zone, role=ln.role,
                    s_start_m=r3(ln.s_start_m), s_end_m=r3(ln.s_end_m), left=ln.left,
                    right=ln.right, opposing=list(ln.opposing), next=ln.next, prev=ln.prev,
                    xy=[(r3(x), r3(y)) for x, y in pts]))
            return fast(M.MlrOut(route=ro, lanes=lanes))
