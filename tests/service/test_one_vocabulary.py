"""One vocabulary over every interface (issue 19.5): for each concept (a route, a no-route
answer, map info, a maneuver, events, a run summary), the CLI's ``--json`` document and the
service's answer for the same input validate against the JSON schema of the same pydantic model
of :mod:`ssti_plan.schemas` and have the same keys (the model's fields, plus only the
documented envelope keys: the service's resource ``id``, the CLI's ``error`` and ``plot``)."""

from __future__ import annotations

import json
import time
from typing import Any

import jsonschema
import pytest
from fastapi.testclient import TestClient

from ssti_plan import schemas as S
from ssti_plan.cli import main
from ssti_plan.config import load_config
from ssti_plan.service import create_app

CLI_ENVELOPE = {"error", "plot"}
SERVICE_ENVELOPE = {"id"}
MAP_ENVELOPE = {"id", "format", "imported"}
"""A map's answer also says its source format and, for a Lanelet2 or CommonRoad map, holds
the CLI's ``map info --json FILE`` document of it (compared in test_imported_map_info)."""

RUN_SCENARIO = ("name: vocab\nmap: darpa_sample\nmission: [2]\nstart: {waypoint: 4.1.4}\n"
                "end: {time_limit_s: 20}\n")


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory):
    cfg = load_config(None).config
    app = create_app(cfg, tmp_path_factory.mktemp("vocab-state"))
    with TestClient(app) as c:
        yield c


@pytest.fixture(scope="module")
def map_id(client: TestClient) -> str:
    return client.post("/api/maps", json={"builtin": "darpa_sample"}).json()["id"]


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> Any:
    main(list(argv))
    return json.loads(capsys.readouterr().out)  # exactly one JSON document


def same_schema(model: type[S.Out], cli_doc: dict, service_doc: dict,
                service_envelope: set[str] = SERVICE_ENVELOPE) -> None:
    """Both documents validate against ``model``'s JSON schema and have its keys."""
    schema = model.model_json_schema()
    fields = set(model.model_fields)
    for who, doc, envelope in (("cli", cli_doc, CLI_ENVELOPE),
                               ("service", service_doc, service_envelope)):
        assert set(doc) - envelope == fields, (
            f"{model.__name__}: {who} keys differ from the model's: "
            f"extra {sorted(set(doc) - envelope - fields)}, "
            f"missing {sorted(fields - set(doc))}")
        jsonschema.validate({k: v for k, v in doc.items() if k not in envelope}, schema)
    assert set(cli_doc) - CLI_ENVELOPE == set(service_doc) - service_envelope


def both_routes(capsys, client: TestClient, map_id: str, exclude: str) -> tuple[dict, dict]:
    """``ssti-plan route`` and ``POST /api/maps/{id}/routes`` from 1.1.1 to 1.2.6."""
    c = cli(capsys, "route", "darpa_sample", "--from", "1.1.1", "--to", "1.2.6",
            "--exclude", exclude, "--json")
    s = client.post(f"/api/maps/{map_id}/routes",
                    json={"start": "1.1.1", "goal": "1.2.6", "exclude": [exclude]}).json()
    same_schema(S.RouteOut, c, s)
    return c, s


def test_route(capsys, client: TestClient, map_id: str) -> None:
    c, s = both_routes(capsys, client, map_id, "1.2.3")
    for leg_c, leg_s in zip(c["legs"], s["legs"], strict=True):
        same_schema(S.LegOut, leg_c, leg_s)
    for k in ("nodes", "length_m", "excluded", "segments", "kinds", "xy", "legs", "map"):
        assert c[k] == s[k], k
    assert c["query_s"] > 0 and s["query_s"] > 0


def test_no_route_names_the_real_exclusions(capsys, client: TestClient, map_id: str) -> None:
    c, s = both_routes(capsys, client, map_id, "1.2.5-1.2.6")
    same_schema(S.NoRouteOut, c["no_route"], s["no_route"])
    assert c["ok"] is s["ok"] is False
    assert c["excluded"] == s["excluded"] == ["1.2.5", "1.2.6"]
    assert c["no_route"] == s["no_route"]
    assert c["no_route"]["leg"] == 0 and c["no_route"]["to_id"] == "1.2.6"


def test_mission_no_route_names_the_leg_and_its_checkpoint(capsys, client: TestClient,
                                                           map_id: str) -> None:
    """Legs from 0, checkpoints the MDF's numbers: leg 1 of the sample mission (checkpoint 2
    -> 3) with checkpoint 3's waypoint excluded, on both interfaces."""
    c = cli(capsys, "route", "darpa_sample", "darpa_sample_mdf", "--exclude", "13.1.6", "--json")
    mission = client.post(f"/api/maps/{map_id}/missions",
                          json={"builtin": "darpa_sample_mdf"}).json()["id"]
    s = client.post(f"/api/missions/{mission}/route", json={"exclude": ["13.1.6"]}).json()
    same_schema(S.RouteOut, c, s)
    assert c["no_route"] == s["no_route"] == {
        "leg": 1, "from_id": "4.1.6", "to_id": "13.1.6", "checkpoint": 3,
        "excluded": ["13.1.6"], "reason": "the goal 13.1.6 is excluded", "t_s": None}
    assert c["mission"] == s["mission"] and c["mission"]


def test_shared_models_need_no_fastapi() -> None:
    """The CLI imports ssti_plan.schemas without the ``service`` extra."""
    import subprocess
    import sys

    code = ("import sys, ssti_plan.schemas; "
            "assert not {'fastapi', 'starlette'} & set(sys.modules), sorted(sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_map_info(capsys, client: TestClient, map_id: str) -> None:
    c = cli(capsys, "map", "info", "darpa_sample", "--json")
    s = client.get(f"/api/maps/{map_id}").json()
    same_schema(S.MapInfoOut, c, s, MAP_ENVELOPE)
    assert {k: v for k, v in s.items() if k not in MAP_ENVELOPE} == c
    assert s["format"] == "rndf" and s["imported"] is None


@pytest.mark.parametrize("argv, path, body, model", [
    (["lane-change", "--speed-mps", "10", "--lane-width-m", "3.66", "--direction", "left"],
     "lane-change", {"speed_mps": 10.0, "lane_width_m": 3.66, "direction": "left"},
     S.LaneChangeOut),
    (["turnaround", "--road-width-m", "7", "--lanes-each-way", "1"],
     "turnaround", {"road_width_m": 7.0, "lanes_each_way": 1}, S.TurnaroundOut),
])
def test_maneuver(capsys, client: TestClient, argv: list[str], path: str, body: dict,
                  model: type[S.Out]) -> None:
    c = cli(capsys, "maneuver", *argv, "--json")
    s = client.post(f"/api/maneuvers/{path}", json=body).json()
    same_schema(model, c, s)
    assert (c["kind"], c["feasible"], c["status"]) == (s["kind"], s["feasible"], s["status"])


@pytest.fixture(scope="module")
def service_run(client: TestClient) -> dict:
    sim = client.post("/api/simulations", json={"scenario": RUN_SCENARIO, "images": False}
                      ).json()["id"]
    t0 = time.monotonic()
    while (st := client.get(f"/api/simulations/{sim}").json())["status"] not in (
            "done", "failed"):
        assert time.monotonic() - t0 < 120, "simulation did not finish"
        time.sleep(0.2)
    assert st["status"] == "done", st
    st["replay"] = client.get(f"/api/simulations/{sim}/replay").json()
    return st


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    import contextlib
    import io

    d = tmp_path_factory.mktemp("vocab-run")
    (d / "s.yaml").write_text(RUN_SCENARIO, "utf-8")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(["run", str(d / "s.yaml"), "--out", str(d / "out"), "--json", "--no-progress"])
    return json.loads(buf.getvalue())


def test_run_summary(cli_run: dict, service_run: dict) -> None:
    same_schema(S.RunSummaryOut, cli_run, service_run["result"])
    assert cli_run["outcome"] == service_run["result"]["outcome"]
    assert cli_run["checkpoints_reached"] == service_run["result"]["checkpoints_reached"]


def test_events(cli_run: dict, service_run: dict, client: TestClient, map_id: str) -> None:
    sess = client.post("/api/sessions", json={"map_id": map_id, "start": "1.2.1",
                                              "goal": "1.2.6"}).json()
    x, y, yaw = sess["start_pose"]
    step = client.post(f"/api/sessions/{sess['id']}/step",
                       json={"t_s": 0.0, "x_m": x, "y_m": y, "yaw_rad": yaw, "v_mps": 0.0}
                       ).json()
    service_events = [*service_run["result"]["events"], *service_run["replay"]["events"],
                      *step["events"]]
    assert cli_run["events"] and service_events
    for e in service_events:
        same_schema(S.EventOut, cli_run["events"][0], e)
    assert cli_run["events"] == service_run["result"]["events"]


def _imported_files() -> list:
    from tests.interop.data import COMMONROAD_FILES, LANELET2_MAPS

    return [*LANELET2_MAPS, *[f for f in COMMONROAD_FILES if f.stem == "USA_US101-3_3_T-1"]]


@pytest.mark.parametrize("path", _imported_files() or [None],
                         ids=lambda p: getattr(p, "name", "none"))
def test_imported_map_info(capsys, client: TestClient, path) -> None:
    """A Lanelet2 or CommonRoad file: ``ssti-plan map info --json FILE`` and the ``imported``
    document of the service's answer for the same file's text are the same
    ``ImportedMapInfoOut`` (but for the load time)."""
    from tests.interop.data import HAVE_COMMONROAD, HAVE_LANELET2, LANELET2_DIR

    if path is None:
        pytest.skip(f"the shared Lanelet2/CommonRoad data is not beside {LANELET2_DIR}")
    if not (HAVE_LANELET2 if path.suffix == ".osm" else HAVE_COMMONROAD):
        pytest.skip('needs the optional packages of the "interop" extra')
    c = cli(capsys, "map", "info", str(path), "--json")
    s = client.post("/api/maps", json={"text": path.read_text("utf-8"), "name": path.name})
    assert s.status_code == 201, s.text
    doc = s.json()
    assert doc["format"] == ("lanelet2" if path.suffix == ".osm" else "commonroad")
    same_schema(S.ImportedMapInfoOut, c, doc["imported"])

    def timeless(d: dict) -> dict:
        return {k: ({kk: vv for kk, vv in v.items() if kk != "load_ms"}
                    if k == "source_counts" else v) for k, v in d.items() if k != "load_s"}

    assert timeless(doc["imported"]) == timeless(c)
    # the RNDF-model part of the answer counts the same network
    assert (doc["lanes"], doc["segments"], doc["exits"]) == (c["lanes"], c["segments"],
                                                             c["exits"])
