"""The maneuver endpoints (through the worker's solver gate) and the vehicle sessions."""

from __future__ import annotations

import asyncio

from fastapi import FastAPI, Request
from fastapi.responses import Response

from ssti_plan.api import (
    LaneChangeQuery,
    ObjectState,
    Planner,
    PlannerError,
    TurnaroundQuery,
    WorldState,
)
from ssti_plan.schemas import events_out, finite, lane_change_out, turnaround_out
from ssti_plan.service import limits as L
from ssti_plan.service import models as M
from ssti_plan.service.common import (
    BODY_ERRORS,
    check_id,
    err,
    fast,
    r3,
    responses,
    route_out,
    route_slot,
)
from ssti_plan.service.limits import SolverGate
from ssti_plan.service.sessions import Store


def register(app: FastAPI, store: Store, gate: SolverGate) -> None:
    """Add the maneuver and vehicle-session endpoints to ``app``."""
    # ---- maneuvers -------------------------------------------------------------------------
    @app.post("/api/maneuvers/lane-change", response_model=M.LaneChangeOut,
              tags=["maneuvers"], responses=responses(503, *BODY_ERRORS))
    async def lane_change(body: M.LaneChangeIn, request: Request) -> M.LaneChangeOut:
        q = LaneChangeQuery(body.speed_mps, body.lane_width_m, body.direction, body.obstacle_s_m)

        def solve() -> M.LaneChangeOut:  # under the gate's lock
            return lane_change_out(store.maneuvers.planner.plan_lane_change(q))

        return fast(await gate.run(solve, "lane change", request.receive))

    @app.post("/api/maneuvers/turnaround", response_model=M.TurnaroundOut,
              tags=["maneuvers"], responses=responses(503, *BODY_ERRORS))
    async def turnaround(body: M.TurnaroundIn, request: Request) -> M.TurnaroundOut:
        from maneuvers import Box

        try:
            boxes = tuple(Box(b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m) for b in body.obstacles)
        except ValueError as exc:
            raise PlannerError(str(exc), "obstacles") from None
        q = TurnaroundQuery(body.road_width_m, body.lanes_each_way, body.space_ahead_m,
                            body.space_behind_m, boxes)

        def solve() -> M.TurnaroundOut:  # under the gate's lock
            p = store.maneuvers.planner
            return turnaround_out(p.plan_turnaround(q), p.vehicle)

        return fast(await gate.run(solve, "turnaround", request.receive))

    # ---- vehicle sessions ------------------------------------------------------------------
    @app.post("/api/sessions", response_model=M.SessionOut, status_code=201, tags=["sessions"],
              responses=responses(404, *BODY_ERRORS))
    async def add_session(body: M.SessionIn) -> M.SessionOut:
        return await asyncio.to_thread(_add_session, body)

    def _add_session(body: M.SessionIn) -> Response:
        slot = route_slot(store, body.map_id, body.mission_id)
        with slot.lock:
            base = slot.planner
            if body.goal is not None:
                out = base.route(body.goal, body.start)
            else:
                out = base.mission(body.start)
            ro = route_out(base, out)
        if not out.ok or out.route is None:
            return err(422, ["body", "goal"], f"no route: {out.reason}", "no_route")
        if out.route.length_m > L.MAX_SESSION_ROUTE_M:
            return err(422, ["body", "goal" if body.goal is not None else "mission_id"],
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
        return fast(M.SessionOut(id=sess.id, map_id=body.map_id, route=ro,
                                  start_pose=(r3(x), r3(y), round(float(yaw), 5))), 201)

    @app.post("/api/sessions/{session_id}/step", response_model=M.StepOut, tags=["sessions"],
              responses=responses(404, 409, *BODY_ERRORS))
    async def step(session_id: str, body: M.StepIn) -> M.StepOut:
        return await asyncio.to_thread(_step, session_id, body)

    def _step(session_id: str, body: M.StepIn) -> Response:
        sess = store.session(check_id("session", session_id))
        objs = tuple(ObjectState(o.id, o.x_m, o.y_m, o.yaw_rad, o.length_m, o.width_m,
                                 o.vx_mps, o.vy_mps) for o in body.objects)
        w = WorldState(body.t_s, body.x_m, body.y_m, body.yaw_rad, body.v_mps, body.accel_mps2,
                       body.steer_rad, objs, body.dt_s)
        with sess.slot.lock:
            r = sess.slot.planner.step(w)
            sess.steps += 1
            n = sess.steps
        c = r.command
        return fast(M.StepOut(
            session_id=session_id, step=n, behavior=r.behavior,
            command=M.CommandOut(steer_rad=c.steer_rad, accel_mps2=c.accel_mps2, gear=c.gear,
                                 turn_signal=c.turn_signal, source=c.source),
            trajectory=[(r3(a), r3(b), round(yw, 5), r3(v)) for a, b, yw, v in r.trajectory],
            lead_id=r.lead_id, lead_gap_m=finite(r.lead_gap_m), progress_m=r.progress_m,
            lateral_error_m=r.lateral_error_m, events=events_out(r.events),
            checkpoints_reached=[int(c) for c in r.checkpoints_reached], done=r.done,
            decision=r.decision, decision_reason=r.decision_reason, cim_mode=r.cim_mode))

    @app.delete("/api/sessions/{session_id}", status_code=204, tags=["sessions"],
                responses=responses(404, 409))
    async def drop_session(session_id: str) -> Response:
        await asyncio.to_thread(store.drop_session, check_id("session", session_id))
        return Response(status_code=204)
