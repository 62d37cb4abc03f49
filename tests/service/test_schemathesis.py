"""schemathesis against the app in-process (ASGI): every operation of the OpenAPI schema with
every check (response-schema conformance, status codes, content types, headers, negative and
positive data, unsupported methods with ``Allow``, ...); 0 failures.

The path ids are a real map, mission, session and finished simulation, so that the handlers
behind the 404s are exercised too. Bounded: a few examples per operation and phase, no
deadline per example (the machine is shared), well under a minute in all.

Where a schema-valid body may still be refused with 422 (``positive_data_acceptance``): the
operations whose bodies carry what a JSON schema cannot say, each with its reason in
``SEMANTIC_422``; every other operation must accept every schema-valid body.
"""

from __future__ import annotations

import time

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings

from ssti_plan.config import load_config
from ssti_plan.service import create_app

SEMANTIC_422 = {
    "POST /api/maps": "RNDF text must parse",
    "POST /api/maps/{map_id}/missions": "MDF text must parse; checkpoints must be the map's",
    "POST /api/maps/{map_id}/routes": "waypoint ids must be nodes of the map",
    "POST /api/maps/{map_id}/mlr": "waypoint ids must be nodes of the map",
    "POST /api/missions/{mission_id}/route": "waypoint ids must be nodes of the map",
    "POST /api/sessions": "waypoint ids must be nodes of the map, with a route between",
    "POST /api/simulations": "scenario text must parse and name a known map",
    "POST /api/maps/{map_id}/drives": "start and goal must be lane waypoints of the map (or "
                                      "points near one), with a route between",
    "POST /api/maneuvers/turnaround": "a box needs x_min_m < x_max_m and y_min_m < y_max_m",
}

MAX_EXAMPLES = 10


def _ids(app) -> dict[str, str]:
    with TestClient(app) as c:
        mid = c.post("/api/maps", json={"builtin": "darpa_sample"}).json()["id"]
        sid = c.post(f"/api/maps/{mid}/missions", json={"builtin": "darpa_sample_mdf"}
                     ).json()["id"]
        sess = c.post("/api/sessions", json={"map_id": mid, "start": "1.2.1", "goal": "1.2.6"}
                      ).json()["id"]
        sim = c.post("/api/simulations", json={
            "scenario": f"name: t\nmap: {mid}\nmission: [2]\nstart: {{waypoint: 4.1.4}}\n"
                        "end: {time_limit_s: 20}\n", "images": False}).json()["id"]
        t0 = time.monotonic()
        while c.get(f"/api/simulations/{sim}").json()["status"] not in ("done", "failed"):
            assert time.monotonic() - t0 < 60, "simulation did not finish"
            time.sleep(0.2)
    return {"map_id": mid, "mission_id": sid, "session_id": sess, "sim_id": sim}


def make_schema(app) -> schemathesis.BaseSchema:
    ids = _ids(app)
    operations = [{"include-name": name,
                   "checks": {"positive_data_acceptance": {
                       "expected-statuses": ["2XX", "404", "409", "422", "429", "503"]}}}
                  for name in sorted(SEMANTIC_422)]
    cfg = schemathesis.Config.from_dict({
        "checks": {"enabled": True},
        "generation": {"max-examples": MAX_EXAMPLES},
        "parameters": {f"path.{k}": v for k, v in ids.items()},
        "operations": operations,
    })
    return schemathesis.openapi.from_asgi("/openapi.json", app, config=cfg)


@pytest.fixture(scope="module")
def api_schema(tmp_path_factory: pytest.TempPathFactory) -> schemathesis.BaseSchema:
    # one simulation at a time (the rest are 429s): the runs must not load the machine
    cfg = load_config(overrides=["service.max_simulations=1"]).config
    app = create_app(cfg, tmp_path_factory.mktemp("st"))
    return make_schema(app)


@pytest.fixture(autouse=True)
def _node_id_for_schemathesis(request: pytest.FixtureRequest) -> None:
    # schemathesis 4.32's lazy schema reads ``node._nodeid``, which pytest 9 no longer has
    if not hasattr(request.node, "_nodeid"):
        request.node._nodeid = request.node.nodeid


schema = schemathesis.pytest.from_fixture("api_schema")


@schema.parametrize()
@settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_api_conforms(case: schemathesis.Case) -> None:
    case.call_and_validate()
