"""Every endpoint against the real uvicorn server: answers checked against direct library
calls, bad input per field type (422 naming the field), parse errors with their line, unknown
ids (404), oversize bodies (413), infeasible maneuvers (200, feasible false)."""

from __future__ import annotations

import json
import math
import time
from importlib import resources

import httpx
import pytest

import rndf
from ssti_plan.config import default_config
from ssti_plan.config.adapters import routing_params
from ssti_plan.routing import Exclusion, RoutePlanner
from ssti_plan.schemas import run_summary_out

from .conftest import MAX_BODY_BYTES


def _loc(r: httpx.Response) -> list[str]:
    return [str(x) for x in r.json()["detail"][0]["loc"]]


def _sample_rndf_text() -> str:
    return resources.files("rndf").joinpath("data/darpa_sample_rndf_rev1.5.rndf").read_text(
        "utf-8")


@pytest.fixture(scope="module")
def reference() -> RoutePlanner:
    return RoutePlanner(rndf.load_builtin("darpa_sample"), routing_params(default_config()))


# ---- health, OpenAPI, web ------------------------------------------------------------------
def test_health_and_openapi(client: httpx.Client) -> None:
    h = client.get("/api/health")
    assert h.status_code == 200 and h.json()["status"] == "ok"
    spec = client.get("/openapi.json").json()
    for path in ("/api/maps", "/api/maps/{map_id}/routes", "/api/maneuvers/lane-change",
                 "/api/maneuvers/turnaround", "/api/sessions/{session_id}/step",
                 "/api/simulations", "/api/simulations/{sim_id}"):
        assert path in spec["paths"], path
    schemas = spec["components"]["schemas"]
    for model in ("RouteIn", "RouteOut", "LaneChangeIn", "LaneChangeOut",
                  "TurnaroundOut", "StepIn", "StepOut"):
        assert model in schemas, model
    assert "speed_mps" in schemas["LaneChangeIn"]["properties"]


def test_web_page_is_local(client: httpx.Client) -> None:
    page = client.get("/")
    assert page.status_code == 200 and "<svg" in page.text
    assert "http://" not in page.text.replace('xmlns="http://www.w3.org/2000/svg"', "")
    assert "https://" not in page.text
    js = client.get("/static/app.js")
    assert js.status_code == 200 and js.headers["content-type"].startswith("text/javascript")
    assert "https://" not in js.text and "cdn" not in js.text.lower()
    assert client.get("/static/../app.py").status_code == 404
    assert client.get("/static/nope.js").status_code == 404


# ---- maps ----------------------------------------------------------------------------------
def test_builtin_map_is_content_addressed(client: httpx.Client, sample_map: str) -> None:
    again = client.post("/api/maps", json={"builtin": "darpa_sample"})
    assert again.status_code == 201 and again.json()["id"] == sample_map
    net = rndf.load_builtin("darpa_sample")
    doc = client.get(f"/api/maps/{sample_map}").json()
    assert doc["lanes"] == len(list(net.lanes()))
    assert doc["segments"] == len(net.segments)
    assert doc["checkpoints"] == len(list(net.checkpoints()))


def test_uploaded_rndf_text(client: httpx.Client, sample_map: str) -> None:
    r = client.post("/api/maps", json={"rndf": _sample_rndf_text(), "name": "mine.rndf"})
    assert r.status_code == 201, r.text
    assert r.json()["id"] != sample_map and r.json()["lanes"] == 21


def test_rndf_parse_error_is_422_with_line(client: httpx.Client) -> None:
    lines = _sample_rndf_text().splitlines()
    assert lines[23].startswith("1.1.2 ")
    lines[23] = "1.1.2 38.875471 not-a-number"
    r = client.post("/api/maps", json={"rndf": "\n".join(lines) + "\n", "name": "bad.rndf"})
    assert r.status_code == 422
    err = r.json()["detail"][0]
    assert err["type"] == "parse_error" and err["line"] == 24 and err["file"] == "bad.rndf"
    assert err["msg"]


@pytest.mark.parametrize("body, field", [
    ({"builtin": "atlantis"}, "builtin"),
    ({"builtin": "darpa_sample_mdf"}, "builtin"),
    ({"builtin": 7}, "builtin"),
    ({"rndf": ""}, "rndf"),
    ({}, "body"),
    ({"builtin": "darpa_sample", "rndf": "x"}, "body"),
    ({"builtin": "darpa_sample", "path": "/etc/passwd"}, "path"),
])
def test_bad_map_bodies(client: httpx.Client, body: dict, field: str) -> None:
    r = client.post("/api/maps", json=body)
    assert r.status_code == 422, r.text
    assert field in _loc(r) or (field == "body" and _loc(r)[0] == "body")
    assert r.json()["detail"][0]["msg"]


def test_map_geometry_matches_the_model(client: httpx.Client, sample_map: str) -> None:
    g = client.get(f"/api/maps/{sample_map}/geometry").json()
    net = rndf.load_builtin("darpa_sample")
    assert {lane["id"] for lane in g["lanes"]} == {str(lane.id) for lane in net.lanes()}
    n_stops = sum(len(lane.stops) for lane in net.lanes())
    assert len(g["stops"]) == n_stops
    cp1 = next(c for c in g["checkpoints"] if c["checkpoint"] == 1)
    w = net.waypoint(net.checkpoint(1))
    assert math.isclose(cp1["x_m"], w.x_m, abs_tol=1e-3)
    assert len(g["zones"]) == len(net.zones) and g["zones"][0]["spots"]


@pytest.mark.parametrize("path", ["/api/maps/m0000", "/api/maps/m0000/geometry",
                                  "/api/maps/..%2F..%2Fetc/geometry", "/api/missions/s000",
                                  "/api/simulations/r000", "/api/simulations/r000/path",
                                  "/api/simulations/r000/files/run.json"])
def test_unknown_ids_get(client: httpx.Client, path: str) -> None:
    r = client.get(path)
    assert r.status_code == 404, r.text
    assert "not found" in r.json()["detail"][0]["msg"]


def test_unknown_ids_post(client: httpx.Client, sample_map: str) -> None:
    assert client.post("/api/maps/m0000/routes", json={"goal": "1.1.2", "start": "1.1.1"}
                       ).status_code == 404
    assert client.post(f"/api/maps/{sample_map}/routes",
                       json={"goal": "1.1.2", "start": "1.1.1", "mission_id": "s0000"}
                       ).status_code == 404
    assert client.post("/api/maps/m0000/missions", json={"checkpoints": [1]}).status_code == 404
    assert client.post("/api/sessions/v1x2/step", json={
        "t_s": 0, "x_m": 0, "y_m": 0, "yaw_rad": 0, "v_mps": 0}).status_code == 404
    assert client.delete("/api/sessions/nope").status_code == 404


# ---- missions ------------------------------------------------------------------------------
def test_missions(client: httpx.Client, sample_map: str, sample_mission: str) -> None:
    mdf = rndf.load_builtin("darpa_sample_mdf")
    doc = client.get(f"/api/missions/{sample_mission}").json()
    assert doc["checkpoints"] == [int(c) for c in mdf.checkpoints]
    r = client.post(f"/api/maps/{sample_map}/missions", json={"checkpoints": [1, 2]})
    assert r.status_code == 201 and r.json()["checkpoints"] == [1, 2]
    bad = client.post(f"/api/maps/{sample_map}/missions", json={"checkpoints": [1, 999]})
    assert bad.status_code == 422 and "999" in bad.json()["detail"][0]["msg"]
    assert _loc(bad)[-1] == "mission"
    neg = client.post(f"/api/maps/{sample_map}/missions", json={"checkpoints": [0]})
    assert neg.status_code == 422 and "checkpoints" in _loc(neg)
    typ = client.post(f"/api/maps/{sample_map}/missions", json={"checkpoints": "1,2"})
    assert typ.status_code == 422 and "checkpoints" in _loc(typ)
    perr = client.post(f"/api/maps/{sample_map}/missions",
                       json={"mdf": "MDF_name x\nRNDF Sample\nformat_version 1.0\n"
                                    "checkpoints\nnum_checkpoints two\n", "name": "m.mdf"})
    assert perr.status_code == 422
    e = perr.json()["detail"][0]
    assert e["type"] == "parse_error" and e["file"] == "m.mdf" and e["line"] >= 1


def test_mission_route_matches_reference(client: httpx.Client, sample_mission: str) -> None:
    r = client.post(f"/api/missions/{sample_mission}/route", json={}).json()
    net = rndf.load_builtin("darpa_sample")
    mdf = rndf.load_builtin("darpa_sample_mdf")
    ref = RoutePlanner(net, routing_params(default_config()), mission=mdf).mission()
    assert r["ok"] and len(r["legs"]) == len(ref.legs)
    assert math.isclose(r["length_m"], ref.length_m, abs_tol=1e-2)
    assert r["nodes"] == [str(n) for n in ref.nodes]


# ---- routes --------------------------------------------------------------------------------
def test_route_and_reroute(client: httpx.Client, sample_map: str,
                           reference: RoutePlanner) -> None:
    url = f"/api/maps/{sample_map}/routes"
    r = client.post(url, json={"start": "1.1.1", "goal": "6.1.3"}).json()
    ref = reference.route("1.1.1", "6.1.3")
    assert r["ok"] and r["nodes"] == [str(n) for n in ref.nodes]
    assert math.isclose(r["cost"], ref.cost, abs_tol=1e-2)
    assert r["nodes"][0] == "1.1.1" and r["nodes"][-1] == "6.1.3"
    assert len(r["xy"]) == len(r["nodes"]) and len(r["kinds"]) == len(r["nodes"]) - 1
    blocked = r["nodes"][len(r["nodes"]) // 2]
    rr = client.post(url, json={"start": "1.1.1", "goal": "6.1.3", "exclude": [blocked]}).json()
    ref2 = reference.route("1.1.1", "6.1.3", Exclusion.of(blocked))
    if rr["ok"]:
        assert blocked not in rr["nodes"] and rr["excluded"] == [blocked]
        assert rr["cost"] >= r["cost"] - 1e-6
        assert rr["nodes"] == [str(n) for n in ref2.nodes]


def test_route_from_pose(client: httpx.Client, sample_map: str, reference: RoutePlanner) -> None:
    w = rndf.load_builtin("darpa_sample").waypoint(rndf.WaypointId.parse("1.2.2"))
    yaw = math.atan2(0.0, 1.0)
    r = client.post(f"/api/maps/{sample_map}/routes", json={
        "start": {"x_m": w.x_m, "y_m": w.y_m, "yaw_rad": yaw}, "goal": "6.1.3"})
    assert r.status_code == 200, r.text
    assert r.json()["nodes"][-1] == "6.1.3"


def test_no_route_is_200(client: httpx.Client, sample_map: str) -> None:
    r = client.post(f"/api/maps/{sample_map}/routes",
                    json={"start": "1.1.1", "goal": "6.1.3", "exclude": ["6.1.3"]})
    assert r.status_code == 200
    assert r.json()["ok"] is False and r.json()["reason"]


@pytest.mark.parametrize("body, field", [
    ({"start": "1.1.1"}, "goal"),
    ({"start": "1.1.1", "goal": 613}, "goal"),
    ({"start": "1.1.1", "goal": "6.1"}, "goal"),
    ({"start": "1.1.1", "goal": "99.1.1"}, "goal"),
    ({"start": "1.1", "goal": "6.1.3"}, "start"),
    ({"start": {"x_m": "a", "y_m": 0, "yaw_rad": 0}, "goal": "6.1.3"}, "start"),
    ({"start": "1.1.1", "goal": "6.1.3", "exclude": "1.1.2"}, "exclude"),
    ({"start": "1.1.1", "goal": "6.1.3", "exclude": ["1.1.2-x"]}, "exclude"),
    ({"start": "1.1.1", "goal": "6.1.3", "colour": "red"}, "colour"),
    ({"goal": "6.1.3"}, "start"),
])
def test_bad_route_bodies(client: httpx.Client, sample_map: str, body: dict, field: str) -> None:
    r = client.post(f"/api/maps/{sample_map}/routes", json=body)
    assert r.status_code == 422, r.text
    assert field in _loc(r), r.json()


def test_mission_of_another_map(client: httpx.Client, sample_mission: str) -> None:
    other = client.post("/api/maps", json={"builtin": "ucfe"}).json()["id"]
    r = client.post(f"/api/maps/{other}/routes",
                    json={"goal": "1.1.2", "start": "1.1.1", "mission_id": sample_mission})
    assert r.status_code == 422 and "mission_id" in _loc(r)


def test_mlr(client: httpx.Client, sample_map: str) -> None:
    r = client.post(f"/api/maps/{sample_map}/mlr", json={"start": "1.1.1", "goal": "6.1.3"})
    doc = r.json()
    assert r.status_code == 200 and doc["route"]["ok"]
    roles = {lane["role"] for lane in doc["lanes"]}
    assert "route" in roles
    route_lanes = {lane["lane"] for lane in doc["lanes"] if lane["role"] == "route"}
    # every route lane of the MLR is a lane the route drives on
    driven = {".".join(n.split(".")[:2]) for n in doc["route"]["nodes"]}
    assert route_lanes <= driven | {None}
    for lane in doc["lanes"]:
        assert len(lane["xy"]) >= 2
        for ref in (lane["left"], lane["right"], lane["next"], lane["prev"], *lane["opposing"]):
            assert ref is None or 0 <= ref < len(doc["lanes"])


# ---- maneuvers -----------------------------------------------------------------------------
def test_lane_change(client: httpx.Client) -> None:
    r = client.post("/api/maneuvers/lane-change",
                    json={"speed_mps": 8.0, "lane_width_m": 3.5, "direction": "left"})
    doc = r.json()
    assert r.status_code == 200 and doc["feasible"] and doc["status"] == "solved"
    traj = doc["trajectory"]
    assert abs(traj[0][2]) < 0.05 and abs(traj[-1][2] - 3.5) < 0.1  # y: one lane to the left
    assert doc["length_m"] > 0 and doc["duration_s"] > 0
    right = client.post("/api/maneuvers/lane-change",
                        json={"speed_mps": 8.0, "lane_width_m": 3.5, "direction": "right"}).json()
    assert abs(right["trajectory"][-1][2] + 3.5) < 0.1


@pytest.mark.parametrize("body, field", [
    ({"speed_mps": -1, "lane_width_m": 3.5, "direction": "left"}, "speed_mps"),
    ({"speed_mps": "fast", "lane_width_m": 3.5, "direction": "left"}, "speed_mps"),
    ({"speed_mps": 8, "lane_width_m": 3.5, "direction": "up"}, "direction"),
    ({"speed_mps": 8, "lane_width_m": 3.5}, "direction"),
    ({"speed_mps": 8, "lane_width_m": 0.1, "direction": "left"}, "lane_width_m"),
    ({"speed_mps": 8, "lane_width_m": 3.5, "direction": "left", "obstacle_s_m": [1]},
     "obstacle_s_m"),
])
def test_bad_lane_change_bodies(client: httpx.Client, body: dict, field: str) -> None:
    r = client.post("/api/maneuvers/lane-change", json=body)
    assert r.status_code == 422 and field in _loc(r), r.text


@pytest.mark.parametrize("raw", ["NaN", "Infinity", "1e999"])
def test_non_finite_numbers_rejected(client: httpx.Client, raw: str) -> None:
    body = '{"speed_mps": ' + raw + ', "lane_width_m": 3.5, "direction": "left"}'
    r = client.post("/api/maneuvers/lane-change", content=body,
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and "speed_mps" in _loc(r), r.text


def test_malformed_json(client: httpx.Client) -> None:
    r = client.post("/api/maneuvers/lane-change", content=b'{"speed_mps": 8,',
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["msg"]


def test_turnaround_infeasible_is_200(client: httpx.Client) -> None:
    r = client.post("/api/maneuvers/turnaround", json={"road_width_m": 3.0})
    doc = r.json()
    assert r.status_code == 200 and doc["feasible"] is False and doc["reason"]
    assert doc["trajectory"] == []


def test_turnaround_u_turn(client: httpx.Client) -> None:
    r = client.post("/api/maneuvers/turnaround",
                    json={"road_width_m": 16.0, "lanes_each_way": 2})
    doc = r.json()
    assert r.status_code == 200 and doc["feasible"], doc
    assert doc["kind"] == "u_turn"
    t, x, y, yaw = doc["trajectory"][-1][:4]
    assert abs(math.cos(yaw) + 1.0) < 1e-2  # heading reversed
    assert y > 8.0  # in the far half of the road


@pytest.mark.parametrize("body, field", [
    ({"road_width_m": 0}, "road_width_m"),
    ({"road_width_m": 10, "lanes_each_way": 0}, "lanes_each_way"),
    ({"road_width_m": 10, "lanes_each_way": 1.5}, "lanes_each_way"),
    ({"road_width_m": 10, "obstacles": [{"x_min_m": 2, "y_min_m": 0, "x_max_m": 1,
                                         "y_max_m": 1}]}, "obstacles"),
])
def test_bad_turnaround_bodies(client: httpx.Client, body: dict, field: str) -> None:
    r = client.post("/api/maneuvers/turnaround", json=body)
    assert r.status_code == 422 and field in _loc(r), r.text


# ---- body size -----------------------------------------------------------------------------
def test_oversize_body_is_413(client: httpx.Client) -> None:
    big = {"rndf": "x" * (MAX_BODY_BYTES + 10)}
    r = client.post("/api/maps", json=big)
    assert r.status_code == 413
    assert "max_body_bytes" in r.json()["detail"][0]["msg"]


def test_oversize_chunked_body_is_413(server) -> None:
    def chunks():
        yield b'{"rndf": "'
        for _ in range(MAX_BODY_BYTES // 10_000 + 2):
            yield b"x" * 10_000
        yield b'"}'

    with server.client() as c:
        r = c.post("/api/maps", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413


# ---- vehicle sessions ----------------------------------------------------------------------
def _step(client: httpx.Client, sid: str, **kw: object) -> httpx.Response:
    return client.post(f"/api/sessions/{sid}/step", json=kw)


def test_session_drives_and_follows(client: httpx.Client, sample_map: str) -> None:
    s = client.post("/api/sessions", json={"map_id": sample_map, "start": "1.2.1",
                                           "goal": "1.2.6"})
    assert s.status_code == 201, s.text
    sid = s.json()["id"]
    x, y, yaw = s.json()["start_pose"]
    # a short closed loop with a unicycle model on the client side: the car speeds up
    v, t = 0.0, 0.0
    for _ in range(30):
        doc = _step(client, sid, t_s=t, x_m=x, y_m=y, yaw_rad=yaw, v_mps=v, dt_s=0.1).json()
        a = doc["command"]["accel_mps2"]
        x, y = x + v * math.cos(yaw) * 0.1, y + v * math.sin(yaw) * 0.1
        v, t = max(v + a * 0.1, 0.0), t + 0.1
    assert v > 0.3 and doc["step"] == 30 and doc["behavior"] == "drive"
    assert doc["trajectory"] and doc["progress_m"] > 0
    # a stopped car 15 m ahead on the path: the CIM (carried out by the step) stops for it
    tx, ty = doc["trajectory"][min(15, len(doc["trajectory"]) - 1)][:2]
    f = _step(client, sid, t_s=t, x_m=x, y_m=y, yaw_rad=yaw, v_mps=v,
              objects=[{"id": "lead", "x_m": tx, "y_m": ty, "yaw_rad": yaw}]).json()
    assert f["behavior"] == "stop" and f["lead_id"] == "lead" and f["lead_gap_m"] > 0
    assert f["command"]["accel_mps2"] < 0
    assert "lead" in f["decision_reason"] and f["decision"]
    assert client.delete(f"/api/sessions/{sid}").status_code == 204
    assert _step(client, sid, t_s=t, x_m=x, y_m=y, yaw_rad=yaw, v_mps=v).status_code == 404


@pytest.mark.parametrize("body, field", [
    ({"x_m": 0, "y_m": 0, "yaw_rad": 0, "v_mps": 0}, "t_s"),
    ({"t_s": 0, "x_m": "here", "y_m": 0, "yaw_rad": 0, "v_mps": 0}, "x_m"),
    ({"t_s": 0, "x_m": 0, "y_m": 0, "yaw_rad": 0, "v_mps": 500}, "v_mps"),
    ({"t_s": 0, "x_m": 0, "y_m": 0, "yaw_rad": 0, "v_mps": 0, "objects": [{"id": "a"}]},
     "objects"),
    ({"t_s": 0, "x_m": 0, "y_m": 0, "yaw_rad": 0, "v_mps": 0, "dt_s": 0}, "dt_s"),
])
def test_bad_step_bodies(client: httpx.Client, sample_map: str, body: dict, field: str) -> None:
    sid = client.post("/api/sessions", json={"map_id": sample_map, "start": "1.2.1",
                                             "goal": "1.2.6"}).json()["id"]
    r = client.post(f"/api/sessions/{sid}/step", json=body)
    assert r.status_code == 422 and field in _loc(r), r.text


def test_bad_session_bodies(client: httpx.Client, sample_map: str) -> None:
    r = client.post("/api/sessions", json={"map_id": sample_map, "start": "1.2.1"})
    assert r.status_code == 422
    r = client.post("/api/sessions", json={"map_id": "m0000", "start": "1.2.1", "goal": "1.2.6"})
    assert r.status_code == 404
    r = client.post("/api/sessions", json={"map_id": sample_map, "start": "1.2.1",
                                           "goal": "99.9.9"})
    assert r.status_code == 422 and "goal" in _loc(r)


# ---- simulations ---------------------------------------------------------------------------
SCENARIO = "name: t\nmap: {map}\nmission: [2]\nstart: {{waypoint: 4.1.4}}\n" \
           "end: {{time_limit_s: 120}}\n"


def _wait(client: httpx.Client, sim_id: str, limit_s: float = 120.0) -> dict:
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit_s:
        st = client.get(f"/api/simulations/{sim_id}").json()
        if st["status"] in ("done", "failed"):
            return st
        time.sleep(0.3)
    raise AssertionError(f"simulation {sim_id} did not finish")


def test_simulation_with_images(client: httpx.Client, sample_map: str) -> None:
    r = client.post("/api/simulations", json={"scenario": SCENARIO.format(map=sample_map)})
    assert r.status_code == 202, r.text
    st = _wait(client, r.json()["id"])
    assert st["status"] == "done", st
    assert st["result"]["completed"] is True and st["result"]["checkpoints_reached"] == [2]
    # the simulator's last progress report: the run ended with its one checkpoint
    prog = st["progress"]
    assert prog["done"] is True and prog["fraction"] == 1.0, prog
    assert prog["checkpoints_reached"] == prog["checkpoints_total"] == 1
    assert prog["t_s"] == pytest.approx(st["result"]["sim_time_s"], abs=0.05)
    sim = r.json()["id"]
    run = client.get(f"/api/simulations/{sim}/files/run.json")
    # run.json keeps the simulator's names; the result is it in the shared vocabulary
    assert run.status_code == 200
    assert run_summary_out(json.loads(run.text)).model_dump(mode="json") == st["result"]
    png = client.get(f"/api/simulations/{sim}/files/run.png")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get(f"/api/simulations/{sim}/files/passwd").status_code == 404
    path = client.get(f"/api/simulations/{sim}/path").json()["xy"]
    net = rndf.load_builtin("darpa_sample")
    start = net.waypoint(rndf.WaypointId.parse("4.1.4"))
    end = net.waypoint(net.checkpoint(2))
    assert math.dist(path[0], (start.x_m, start.y_m)) < 1.0
    assert math.dist(path[-1], (end.x_m, end.y_m)) < 8.0


def test_simulation_events_stream_progress(client: httpx.Client, sample_map: str) -> None:
    """``GET /api/simulations/{id}/events``: server-sent ``progress`` events while the run
    goes on, the last one when it is done; 404 for an unknown simulation."""
    r = client.post("/api/simulations", json={"scenario": SCENARIO.format(map=sample_map),
                                              "images": False})
    assert r.status_code == 202, r.text
    docs = []
    with client.stream("GET", f"/api/simulations/{r.json()['id']}/events") as resp:
        assert resp.status_code == 200
        assert resp.headers["content-type"].startswith("text/event-stream")
        event = None
        for line in resp.iter_lines():
            if line.startswith("event: "):
                event = line.removeprefix("event: ")
            elif line.startswith("data: "):
                assert event == "progress"
                docs.append(json.loads(line.removeprefix("data: ")))
    assert docs and docs[-1]["status"] == "done", docs[-3:]
    assert docs[-1]["progress"]["done"] is True and docs[-1]["progress"]["fraction"] == 1.0
    assert all(a != b for a, b in zip(docs, docs[1:], strict=False))  # only changes are sent
    ts = [d["progress"]["t_s"] for d in docs if d["progress"] is not None]
    assert ts == sorted(ts)
    assert client.get("/api/simulations/r999999/events").status_code == 404


@pytest.mark.parametrize("body, field", [
    ({"scenario": "name: t\nmap: /etc/passwd\nmission: [2]\n"}, "scenario"),
    ({"scenario": "name: t\nmap: darpa_sample\nmission: /etc/mdf\n"}, "scenario"),
    ({"scenario": "name: [t\n"}, "scenario"),
    ({"scenario": "name: t\nmap: darpa_sample\n"}, "scenario"),
    ({"builtin": "no_such_scenario"}, "builtin"),
    ({"builtin": "../x"}, "builtin"),
    ({}, "body"),
])
def test_bad_simulation_bodies(client: httpx.Client, body: dict, field: str) -> None:
    r = client.post("/api/simulations", json=body)
    assert r.status_code == 422, r.text
    assert field in _loc(r) or (field == "body" and _loc(r)[0] == "body"), r.json()
