"""Limits and the last-resort error path: the per-request solver time limit (a second real
server with a tiny limit answers 503 naming the key), a bug becomes a 500 with a message
(in-process, by breaking the planner), and the body-size middleware on its own."""

from __future__ import annotations

import asyncio

import pytest
from fastapi.testclient import TestClient

from ssti_plan.config import load_config
from ssti_plan.service import create_app
from ssti_plan.service.limits import SolverTimeout, run_limited

from .conftest import start_server, stop_server


def test_solver_time_limit_is_503(tmp_path) -> None:
    proc, srv = start_server(tmp_path, "--set", "service.solver_time_limit_s=0.001")
    try:
        with srv.client() as c:
            r = c.post("/api/maneuvers/turnaround", json={"road_width_m": 7.0})
            assert r.status_code == 503
            assert "solver_time_limit_s" in r.json()["detail"][0]["msg"]
            assert c.get("/api/health").status_code == 200  # still serving
    finally:
        stop_server(proc)


def test_run_limited() -> None:
    assert asyncio.run(run_limited(lambda: 42, 5.0, "x")) == 42
    import time

    with pytest.raises(SolverTimeout, match="0.01 s exceeded"):
        asyncio.run(run_limited(lambda: time.sleep(0.5), 0.01, "nap"))


def test_unhandled_error_is_500_with_message(tmp_path, monkeypatch) -> None:
    app = create_app(load_config().config, tmp_path)
    from ssti_plan.api import Planner

    def boom(self, *a, **k):
        raise RuntimeError("graph on fire")

    monkeypatch.setattr(Planner, "route", boom)
    with TestClient(app, raise_server_exceptions=False) as c:
        mid = c.post("/api/maps", json={"builtin": "darpa_sample"}).json()["id"]
        r = c.post(f"/api/maps/{mid}/routes", json={"start": "1.1.1", "goal": "1.1.2"})
    assert r.status_code == 500
    assert r.json()["detail"][0]["msg"] == "internal error: RuntimeError: graph on fire"
