"""The simulation endpoints: start a scenario run in the worker's simulation threads, its
status and progress (also as server-sent events), its driven path and output files."""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time
import traceback
from collections.abc import AsyncIterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import FastAPI
from fastapi.responses import FileResponse, Response, StreamingResponse

import rndf
from ssti_plan.api import Planner, PlannerError
from ssti_plan.config import ConfigError
from ssti_plan.schemas import run_summary_out
from ssti_plan.service import models as M
from ssti_plan.service.common import (
    BODY_ERRORS,
    SAFE_ID,
    check_id,
    err,
    fast,
    r3,
    responses,
    route_out,
)
from ssti_plan.service.drives import NoRoute, plan_drive, replay_doc
from ssti_plan.service.map_documents import SUFFIX
from ssti_plan.service.sessions import NotFound, Store

log = logging.getLogger("ssti_plan.service")

SIM_FILES = ("run.json", "trace.csv", "obstacles.csv", "map.geojson", "run.png", "traces.png",
             "run.png.json", "traces.png.json")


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




def run_in_background(store: Store, sim_id: str, d: Path, sc: Any, images: bool) -> None:
    """Queue scenario ``sc`` for the worker's simulation threads; the run writes its status
    (with the progress reports, at most every 0.5 s of wall time), outputs, driven path and
    replay into folder ``d``."""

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
            (d / "replay.json").write_text(json.dumps(replay_doc(result)), "utf-8")
            files = sorted(f.name for f in (d / "out").iterdir())
            summary = run_summary_out(doc).model_dump(mode="json")  # the CLI's names
            store.set_status(d, "done", result=summary, files=files,
                             progress=last)
        except Exception as exc:  # a failed run is a status, reported to the poller
            log.error("simulation %s failed: %s", sim_id, traceback.format_exc())
            store.set_status(d, "failed", error=f"{type(exc).__name__}: {exc}",
                             progress=last)

    store.submit(work)


def register(app: FastAPI, store: Store) -> None:
    """Add the simulation endpoints to ``app``."""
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
            spec = store.map_spec(sc.map) if SAFE_ID.match(sc.map) else None
            if spec is None:
                raise PlannerError(f"scenario map {sc.map!r}: give a built-in map or a map id",
                                   "scenario.map")
            if spec.get("builtin"):
                upd["map"] = spec["builtin"]
            elif spec.get("format"):  # Lanelet2 / CommonRoad: read with its real lane bounds
                name = "map" + SUFFIX[spec["format"]]
                (d / name).write_text(spec["text"], "utf-8")
                upd["map"] = name
            else:
                (d / "map.rndf").write_text(spec["rndf"], "utf-8")
                upd["map"] = "map.rndf"
        if isinstance(sc.mission, str) and sc.mission not in rndf.builtin_names():
            ms = store.mission_spec(sc.mission) if SAFE_ID.match(sc.mission) else None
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
              tags=["simulations"], responses=responses(429, *BODY_ERRORS))
    async def start_simulation(body: M.SimulationIn) -> M.SimulationOut:
        return await asyncio.to_thread(_start_simulation, body)

    def _start_simulation(body: M.SimulationIn) -> Response:
        try:
            sc, _ = _scenario(body)
        except ConfigError as exc:
            return err(422, ["body", "scenario"], str(exc), "scenario_error")
        sim_id, d = store.new_sim()
        try:
            sc = _resolve_sources(sc, d)
        except (PlannerError, NotFound) as exc:
            store.set_status(d, "failed", error=str(exc))
            return err(422, ["body", "scenario"], str(exc), "scenario_error")
        run_in_background(store, sim_id, d, sc, body.images)
        return fast(M.SimulationOut(id=sim_id, status="queued"), 202)

    @app.get("/api/simulations/{sim_id}", response_model=M.SimulationOut, tags=["simulations"],
             responses=responses(404))
    async def get_simulation(sim_id: str) -> M.SimulationOut:
        def work() -> Response:  # a finished run's status holds its run summary
            st = store.status(check_id("simulation", sim_id))
            res = st.get("result")
            return fast(M.SimulationOut(id=sim_id, status=st.get("status", "failed"),
                                         error=st.get("error", ""),
                                         result=None if res is None else run_summary_out(res),
                                         files=st.get("files", []),
                                         progress=st.get("progress")))

        return await asyncio.to_thread(work)

    @app.get("/api/simulations/{sim_id}/events", tags=["simulations"],
             responses={200: {"content": {"text/event-stream": {}},
                              "description": "server-sent events: `progress` with the "
                              "status and the progress report whenever they change, every "
                              "0.25 s at most, the last one when the run is done or failed"},
                        **responses(404)})
    async def sim_events(sim_id: str) -> StreamingResponse:
        d = await asyncio.to_thread(store.sim_dir, check_id("simulation", sim_id))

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
             responses=responses(404))
    async def sim_path(sim_id: str) -> M.PathOut:
        def work() -> Response:
            d = store.sim_dir(check_id("simulation", sim_id))
            f = d / "path.npy"
            if not f.is_file():
                raise NotFound("finished simulation", sim_id)
            xy = np.load(f, allow_pickle=False)
            step = max(1, len(xy) // 4000)
            return fast(M.PathOut(id=sim_id, xy=[(r3(x), r3(y)) for x, y in xy[::step].tolist()
                                                  if math.isfinite(x) and math.isfinite(y)]))

        return await asyncio.to_thread(work)

    @app.get("/api/simulations/{sim_id}/replay", response_model=M.ReplayOut,
             tags=["simulations"], responses=responses(404))
    async def sim_replay(sim_id: str) -> M.ReplayOut:
        def work() -> Response:
            f = store.sim_dir(check_id("simulation", sim_id)) / "replay.json"
            if not f.is_file():
                raise NotFound("finished simulation", sim_id)
            doc = json.loads(f.read_text("utf-8"))
            return fast(M.ReplayOut(id=sim_id, **doc))

        return await asyncio.to_thread(work)

    # ---- drives: a start and a goal on a map ---------------------------------------------
    @app.post("/api/maps/{map_id}/drives", response_model=M.DriveOut, status_code=202,
              tags=["simulations"], responses=responses(404, 429, *BODY_ERRORS))
    async def start_drive(map_id: str, body: M.DriveIn) -> M.DriveOut:
        return await asyncio.to_thread(_start_drive, map_id, body)

    def _start_drive(map_id: str, body: M.DriveIn) -> Response:
        from ssti_plan.sim.scenario import Scenario

        slot = store.map_slot(check_id("map", map_id))
        with slot.lock:
            try:
                drive = plan_drive(slot.planner, map_id, body, slot.imported)
            except NoRoute as exc:
                return err(422, ["body", "goal"], str(exc), "no_route")
            ro = route_out(slot.planner, drive.outcome)
        sim_id, d = store.new_sim()
        sc = Scenario.model_validate(drive.scenario)
        if drive.rndf_text is not None:  # the goal is no checkpoint: the map with one there
            (d / "map.rndf").write_text(drive.rndf_text, "utf-8")
            if drive.mdf_text is not None:
                (d / "mission.mdf").write_text(drive.mdf_text, "utf-8")
        else:
            sc = _resolve_sources(sc, d)
        run_in_background(store, sim_id, d, sc, body.images)
        return fast(M.DriveOut(id=sim_id, status="queued", map_id=map_id,
                               start=drive.start.out(), goal=drive.goal.out(), route=ro,
                               time_limit_s=round(drive.time_limit_s, 3)), 202)

    @app.get("/api/simulations/{sim_id}/files/{name}", tags=["simulations"],
             responses={200: {"content": {"application/json": {}, "image/png": {},
                                          "text/csv": {}}}, **responses(404)})
    async def sim_file(sim_id: str, name: str) -> FileResponse:
        d = store.sim_dir(check_id("simulation", sim_id))
        if name not in SIM_FILES or not (d / "out" / name).is_file():
            raise NotFound("simulation file", name)
        return FileResponse(d / "out" / name)
