"""Issue 14 against the real server: text fields are text (no server file is ever opened, and
the answers do not tell whether one exists), strict request types, the JSON error body for
undecodable bodies, 405 with ``Allow``, the documented error statuses in the OpenAPI schema
(valid OpenAPI 3.1), and the size caps."""

from __future__ import annotations

import json
from importlib import resources

import httpx
import jsonschema_rs
import pytest
from schemathesis.specs.openapi.definitions import OPENAPI_31_VALIDATOR

from ssti_plan.service import limits as L

SAMPLE_RNDF = str(resources.files("rndf").joinpath("data/darpa_sample_rndf_rev1.5.rndf"))
SAMPLE_MDF = str(resources.files("rndf").joinpath("data/darpa_sample_mdf_rev1.4.mdf"))
PATHS = [SAMPLE_RNDF, SAMPLE_MDF, "/etc/shadow", "/etc/passwd", "/no/such/file.rndf",
         "rndf/data/darpa_sample_rndf_rev1.5.rndf", "../../etc/passwd", "darpa_sample"]


def _loc(r: httpx.Response) -> list[str]:
    return [str(x) for x in r.json()["detail"][0]["loc"]]


def _same_answer(r: httpx.Response, path: str) -> str:
    """The answer with the client's own text taken out: what it says about the path."""
    return r.text.replace(json.dumps(path)[1:-1], "<TEXT>").replace(repr(path), "<TEXT>")


# ---- 1. the service never opens a client's path --------------------------------------------
def test_rndf_text_is_never_a_path(client: httpx.Client) -> None:
    answers = set()
    for path in PATHS:
        r = client.post("/api/maps", json={"rndf": path, "name": "x.rndf"})
        assert r.status_code == 422, (path, r.text)
        err = r.json()["detail"][0]
        assert err["type"] == "parse_error" and err["file"] == "x.rndf", r.text
        assert err["line"] == 1
        # nothing of the real file comes back: not its name, not a coordinate
        assert "Sample_RNDF" not in r.text and "38.87" not in r.text and "-77.2" not in r.text
        answers.add(_same_answer(r, path))
    # a real RNDF, a secret, a missing file: one answer (but for the echoed text)
    assert len(answers) == 1, answers


def test_mdf_text_is_never_a_path(client: httpx.Client, sample_map: str) -> None:
    answers = set()
    for path in PATHS:
        r = client.post(f"/api/maps/{sample_map}/missions", json={"mdf": path, "name": "m.mdf"})
        assert r.status_code == 422, (path, r.text)
        err = r.json()["detail"][0]
        assert err["type"] == "parse_error" and err["file"] == "m.mdf", r.text
        assert "Sample_MDF" not in r.text
        answers.add(_same_answer(r, path))
    assert len(answers) == 1, answers


@pytest.mark.parametrize("source", [SAMPLE_RNDF, "/etc/passwd", "map.rndf", "../map.rndf",
                                    "darpa_sample_mdf"])
def test_scenario_map_is_never_a_path(client: httpx.Client, source: str) -> None:
    # map.rndf is the name the service itself gives an uploaded map in a run directory
    r = client.post("/api/simulations", json={
        "scenario": f"name: t\nmap: {json.dumps(source)}\nmission: [2]\n", "images": False})
    assert r.status_code == 422, r.text
    assert _loc(r)[:2] == ["body", "scenario"]


@pytest.mark.parametrize("source", [SAMPLE_MDF, "/etc/passwd", "mission.mdf", "darpa_sample"])
def test_scenario_mission_is_never_a_path(client: httpx.Client, source: str) -> None:
    r = client.post("/api/simulations", json={
        "scenario": f"name: t\nmap: darpa_sample\nmission: {json.dumps(source)}\n",
        "images": False})
    assert r.status_code == 422, r.text
    assert _loc(r)[:2] == ["body", "scenario"]


def test_scenario_yaml_aliases_refused(client: httpx.Client) -> None:
    bomb = ("name: t\nmap: darpa_sample\nmission: [2]\n"
            "config: {a: &a [1, 1, 1, 1, 1, 1, 1, 1], b: &b [*a, *a, *a, *a, *a, *a, *a, *a],"
            " c: [*b, *b, *b, *b, *b, *b, *b, *b]}\n")
    r = client.post("/api/simulations", json={"scenario": bomb, "images": False})
    assert r.status_code == 422 and "aliases" in r.json()["detail"][0]["msg"], r.text


def test_builtin_names_still_load(client: httpx.Client) -> None:
    r = client.post("/api/maps", json={"builtin": "ucfe"})
    assert r.status_code == 201 and r.json()["lanes"] > 21
    m = client.post(f"/api/maps/{r.json()['id']}/missions", json={"builtin": "ucfe_mdf_1"})
    assert m.status_code == 201 and len(m.json()["checkpoints"]) > 1


# ---- 8. contract: strict types, undecodable bodies, 405 ------------------------------------
@pytest.mark.parametrize("path, body, field", [
    ("/api/maneuvers/lane-change", {"speed_mps": True, "lane_width_m": 3.5,
                                    "direction": "left"}, "speed_mps"),
    ("/api/maneuvers/lane-change", {"speed_mps": "8", "lane_width_m": 3.5,
                                    "direction": "left"}, "speed_mps"),
    ("/api/maneuvers/turnaround", {"road_width_m": 10.0, "lanes_each_way": True},
     "lanes_each_way"),
    ("/api/maneuvers/turnaround", {"road_width_m": 10.0, "lanes_each_way": 1.0},
     "lanes_each_way"),
    ("/api/simulations", {"builtin": "default", "images": 1}, "images"),
])
def test_strict_types(client: httpx.Client, path: str, body: dict, field: str) -> None:
    r = client.post(path, json=body)
    assert r.status_code == 422 and field in _loc(r), r.text


def test_strict_checkpoints(client: httpx.Client, sample_map: str) -> None:
    r = client.post(f"/api/maps/{sample_map}/missions", json={"checkpoints": [1, True]})
    assert r.status_code == 422 and "checkpoints" in _loc(r), r.text


@pytest.mark.parametrize("raw", [b'{"speed_mps": "\xff"}', b'\xff\xfe\x00', b"\x80"])
def test_undecodable_body_is_json_error(client: httpx.Client, raw: bytes) -> None:
    r = client.post("/api/maneuvers/lane-change", content=raw,
                    headers={"content-type": "application/json"})
    assert r.status_code in (400, 422), r.text
    assert r.headers["content-type"] == "application/json"
    assert _loc(r)[0] == "body" and r.json()["detail"][0]["msg"]


def test_wrong_content_type_is_json_error(client: httpx.Client) -> None:
    r = client.post("/api/maneuvers/lane-change", content=b"speed=8",
                    headers={"content-type": "text/plain"})
    assert r.status_code == 422 and r.headers["content-type"] == "application/json"
    assert _loc(r)[0] == "body"


@pytest.mark.parametrize("method, path, allow", [
    ("PUT", "/api/health", "GET"), ("TRACE", "/api/maps", "POST"),
    ("GET", "/api/maneuvers/lane-change", "POST"), ("PATCH", "/api/sessions/abc", "DELETE")])
def test_405_has_allow(client: httpx.Client, method: str, path: str, allow: str) -> None:
    r = client.request(method, path)
    assert r.status_code == 405, r.text
    assert r.headers["allow"] == allow
    assert r.json()["detail"][0]["type"] == "method_not_allowed"


def test_openapi_is_valid_31_with_error_statuses(client: httpx.Client) -> None:
    doc = client.get("/openapi.json").json()
    assert doc["openapi"].startswith("3.1")
    assert OPENAPI_31_VALIDATOR.is_valid(doc)
    for name, schema in doc["components"]["schemas"].items():
        assert jsonschema_rs.meta.is_valid(schema), name
    bounds = doc["components"]["schemas"]["MapOut"]["properties"]["bounds_m"]
    assert bounds["type"] == "array" and bounds["items"] == {"type": "number"}
    assert bounds["minItems"] == bounds["maxItems"] == 4
    ops = {(m.upper(), p): op for p, item in doc["paths"].items() for m, op in item.items()}
    want = {("POST", "/api/maps"): {"400", "413", "422"},
            ("GET", "/api/maps/{map_id}"): {"404"},
            ("POST", "/api/maps/{map_id}/routes"): {"400", "404", "413", "422"},
            ("POST", "/api/maneuvers/lane-change"): {"400", "413", "422", "503"},
            ("POST", "/api/sessions/{session_id}/step"): {"400", "404", "409", "413", "422"},
            ("DELETE", "/api/sessions/{session_id}"): {"404", "409"},
            ("POST", "/api/simulations"): {"400", "413", "422", "429"},
            ("GET", "/api/simulations/{sim_id}/files/{name}"): {"404"}}
    for key, codes in want.items():
        got = set(ops[key]["responses"])
        assert codes <= got, (key, got)
        for c in codes:
            ref = ops[key]["responses"][c]["content"]["application/json"]["schema"]["$ref"]
            assert ref.endswith("/ErrorOut"), (key, c)


# ---- caps ----------------------------------------------------------------------------------
def test_checkpoint_cap(client: httpx.Client, sample_map: str) -> None:
    n = L.MAX_CHECKPOINTS + 1
    r = client.post(f"/api/maps/{sample_map}/missions", json={"checkpoints": [1, 2] * (n // 2 + 1)})
    assert r.status_code == 422 and "checkpoints" in _loc(r), r.text
    mdf = ("MDF_name big\nRNDF Sample\nformat_version 1.0\ncheckpoints\n"
           f"num_checkpoints {n}\n" + "1\n2\n" * (n // 2) + "1\n" * (n % 2)
           + "end_checkpoints\nspeed_limits\nnum_speed_limits 0\nend_speed_limits\nend_file\n")
    r = client.post(f"/api/maps/{sample_map}/missions", json={"mdf": mdf})
    assert r.status_code == 422, r.text
    assert "mdf" in _loc(r) and str(L.MAX_CHECKPOINTS) in r.json()["detail"][0]["msg"], r.text


def test_exclude_cap(client: httpx.Client, sample_map: str) -> None:
    r = client.post(f"/api/maps/{sample_map}/routes", json={
        "start": "1.1.1", "goal": "6.1.3", "exclude": ["1.1.2"] * (L.MAX_EXCLUDE + 1)})
    assert r.status_code == 422 and "exclude" in _loc(r), r.text
