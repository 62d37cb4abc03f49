"""Lanelet2 and CommonRoad maps through the HTTP service (issue 18, item 6): every Lanelet2
map of the shared data and a CommonRoad scenario uploaded as text (the format found by the
content), their info, geometry with the real lane bounds, a route and its MLR, a vehicle
session, a short drive and a simulation; bad documents answered 4xx naming the problem, and a
missing optional package answered 501 naming the ``interop`` extra.

Known answers: the bounds are the importer's own for the file; the route is the Python API's
on the file (``Planner(map=FILE)``); the simulation is ``ssti-plan run``'s of the same scenario
on the file. The tests skip, naming the folder or the extra, without the shared data or the
optional packages."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from ssti_plan.config import load_config
from ssti_plan.service import create_app
from tests.interop.data import (
    COMMONROAD_DIR,
    COMMONROAD_FILES,
    HAVE_COMMONROAD,
    HAVE_LANELET2,
    LANELET2_DIR,
    LANELET2_MAPS,
)

COMMONROAD_PICK = "USA_US101-3_3_T-1"
"""The CommonRoad scenario uploaded (a four-lane highway with two checkpoints)."""
IMPORTED = [*LANELET2_MAPS, *[f for f in COMMONROAD_FILES if f.stem == COMMONROAD_PICK]]
NO_DATA = (f"the shared Lanelet2/CommonRoad data is not at {LANELET2_DIR} / {COMMONROAD_DIR} "
           "(clone the project beside ../shared or set SSTI_SHARED_DATA to its rndf folder)")
EXTRA = 'needs the optional package {pkg!r} of the "interop" extra (pip install -e ".[interop]")'


def _need_reader(path: Path) -> None:
    if path.suffix == ".osm" and not HAVE_LANELET2:
        pytest.skip(EXTRA.format(pkg="lanelet2"))
    if path.suffix == ".xml" and not HAVE_COMMONROAD:
        pytest.skip(EXTRA.format(pkg="commonroad-io"))


def _files() -> list[Any]:
    return IMPORTED or [pytest.param(None, marks=pytest.mark.skip(reason=NO_DATA))]


each_file = pytest.mark.parametrize("path", _files(), ids=lambda p: getattr(p, "name", "none"))


def _app(tmp: Path) -> Any:
    return create_app(load_config(None).config, tmp)


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory):
    with TestClient(_app(tmp_path_factory.mktemp("imported-state"))) as c:
        yield c


_UPLOADS: dict[Path, dict[str, Any]] = {}


def upload(client: TestClient, path: Path) -> dict[str, Any]:
    """The file uploaded once per module as text with its name: the 201 answer."""
    _need_reader(path)
    if path not in _UPLOADS:
        r = client.post("/api/maps", json={"text": path.read_text("utf-8"), "name": path.name})
        assert r.status_code == 201, r.text
        _UPLOADS[path] = r.json()
    return _UPLOADS[path]


def pair(client: Any, mid: str, seed: int = 18,
         keep: Any = lambda start, goal: True) -> tuple[str, str, dict[str, Any]]:
    """A start and a goal lane waypoint of map ``mid`` with a route of 60 to 250 m between
    them (a seeded search; ``keep(start, goal)`` may refuse a pair), and that route."""
    geom = client.get(f"/api/maps/{mid}/geometry").json()
    rng = np.random.default_rng(seed)
    lanes = [ln for ln in geom["lanes"] if len(ln["waypoints"]) >= 2]
    for _ in range(400):
        a, b = rng.choice(len(lanes), 2, replace=False)
        start, goal = lanes[a]["waypoints"][0], lanes[b]["waypoints"][-1]
        if not keep(start, goal):
            continue
        r = client.post(f"/api/maps/{mid}/routes", json={"start": start, "goal": goal}).json()
        if r["ok"] and 60.0 <= r["length_m"] <= 250.0:
            return start, goal, r
    raise AssertionError(f"no pair with a 60-250 m route in 400 tries on {mid}")


def wait_done(client: TestClient, sim_id: str, limit_s: float = 300.0) -> dict[str, Any]:
    t0 = time.monotonic()
    while (st := client.get(f"/api/simulations/{sim_id}").json())["status"] not in (
            "done", "failed"):
        assert time.monotonic() - t0 < limit_s, "the simulation did not finish"
        time.sleep(0.2)
    assert st["status"] == "done", st
    return st


# ---- upload, info, geometry, routes ---------------------------------------------------------
@each_file
def test_upload_detects_the_format_and_answers_the_map(client: TestClient, path: Path) -> None:
    doc = upload(client, path)
    fmt = "lanelet2" if path.suffix == ".osm" else "commonroad"
    assert doc["format"] == fmt
    assert doc["imported"]["format"] == {"lanelet2": "Lanelet2", "commonroad": "CommonRoad"}[fmt]
    assert doc["lanes"] == doc["imported"]["lanes"] == len(doc["imported"]["lane_list"]) > 0
    again = client.get(f"/api/maps/{doc['id']}").json()
    assert {k: v for k, v in again.items() if k != "imported"} == {
        k: v for k, v in doc.items() if k != "imported"}
    # the same document with its format named is the same map (content-addressed)
    named = client.post("/api/maps", json={"text": path.read_text("utf-8"), "name": path.name,
                                           "format": fmt})
    assert named.status_code == 201 and named.json()["id"] == doc["id"]


@each_file
def test_geometry_draws_the_real_lane_bounds(client: TestClient, path: Path) -> None:
    from ssti_plan.interop import load_imported

    doc = upload(client, path)
    geom = client.get(f"/api/maps/{doc['id']}/geometry").json()
    assert geom["format"] == doc["format"]
    imported = load_imported(path)
    assert len(geom["lanes"]) == len(imported.bounds)
    for lane in geom["lanes"]:
        b = next(v for k, v in imported.bounds.items() if str(k) == lane["id"])
        np.testing.assert_allclose(lane["left_bound_m"], b.left_m, atol=1e-3)
        np.testing.assert_allclose(lane["right_bound_m"], b.right_m, atol=1e-3)
        assert len(lane["xy"]) == len(lane["waypoints"]) >= 2


@each_file
def test_route_and_mlr_are_the_python_apis_on_the_file(client: TestClient, path: Path) -> None:
    from ssti_plan import Planner

    doc = upload(client, path)
    start, goal, route = pair(client, doc["id"])
    ref = Planner(map=str(path)).route(goal, start=start)
    assert ref.ok and route["ok"]
    assert route["nodes"] == [str(n) for n in ref.route.nodes]
    assert route["length_m"] == pytest.approx(ref.route.length_m, abs=1e-3)
    mlr = client.post(f"/api/maps/{doc['id']}/mlr", json={"start": start, "goal": goal})
    assert mlr.status_code == 200, mlr.text
    lanes = mlr.json()["lanes"]
    on_route = {ln["lane"] for ln in lanes if ln["role"] == "route"}
    assert {n.rsplit(".", 1)[0] for n in route["nodes"]} <= on_route


@each_file
def test_session_steps_on_the_map(client: TestClient, path: Path) -> None:
    doc = upload(client, path)
    start, goal, _ = pair(client, doc["id"])
    sess = client.post("/api/sessions", json={"map_id": doc["id"], "start": start,
                                              "goal": goal})
    assert sess.status_code == 201, sess.text
    x, y, yaw = sess.json()["start_pose"]
    step = client.post(f"/api/sessions/{sess.json()['id']}/step",
                       json={"t_s": 0.0, "x_m": x, "y_m": y, "yaw_rad": yaw, "v_mps": 0.0})
    assert step.status_code == 200, step.text
    assert step.json()["command"]["gear"] and len(step.json()["trajectory"]) > 1


# ---- closed loop ----------------------------------------------------------------------------
@each_file
def test_short_drive_completes_on_the_map(client: TestClient, path: Path) -> None:
    doc = upload(client, path)
    start, goal, route = pair(client, doc["id"])
    r = client.post(f"/api/maps/{doc['id']}/drives", json={"start": start, "goal": goal})
    assert r.status_code == 202, r.text
    drive = r.json()
    assert drive["route"]["nodes"] == route["nodes"]
    st = wait_done(client, drive["id"])
    res = st["result"]
    assert res["outcome"] == "completed", res
    assert res["collisions"] == 0 and res["road_violations"] == 0
    assert res["checkpoints_reached"] == [drive["goal"]["checkpoint"]]
    rp = client.get(f"/api/simulations/{drive['id']}/replay").json()
    first, last = rp["pose"][0], rp["pose"][-1]
    s, g = drive["start"], drive["goal"]
    assert math.dist(first[:2], (s["x_m"], s["y_m"])) < 2.0  # (moved onto the road: < 1.5 m)
    assert math.dist(last[:2], (g["x_m"], g["y_m"])) < 8.0   # stopped at the goal


def test_simulation_on_a_commonroad_map_is_the_clis_run(client: TestClient,
                                                        tmp_path: Path) -> None:
    """A scenario naming the uploaded CommonRoad map's id runs as ``ssti-plan run`` runs the
    same scenario on the file (the real lane bounds as the road: the source file is the run's
    map)."""
    from ssti_plan.cli import main

    path = next((f for f in IMPORTED if f.suffix == ".xml"), None)
    if path is None:
        pytest.skip(NO_DATA)
    doc = upload(client, path)
    body = "mission: [1, 2]\nstart: {waypoint: 1.1.5}\nend: {time_limit_s: 60}\n"
    r = client.post("/api/simulations", json={
        "scenario": f"name: imported\nmap: {doc['id']}\n{body}", "images": False})
    assert r.status_code == 202, r.text
    service = wait_done(client, r.json()["id"])["result"]
    (tmp_path / "s.yaml").write_text(f"name: imported\nmap: {path}\n{body}", "utf-8")
    main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "out"), "--no-progress"])
    cli = json.loads((tmp_path / "out" / "run.json").read_text("utf-8"))
    assert service["outcome"] == "completed" == cli["outcome"]
    assert service["checkpoints_reached"] == [1, 2]
    assert service["sim_time_s"] == pytest.approx(cli["sim_time_s"], abs=0.05)
    assert service["road_violations"] == cli["road_violations"] == 0


# ---- bad documents --------------------------------------------------------------------------
def osm(*body: str) -> str:
    return "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\">\n" + \
        "\n".join(body) + "\n</osm>\n"


def osm_lanelet(length_deg: float) -> str:
    """One one-way road lanelet of two bounds, ``length_deg`` of latitude long."""
    nodes = [f'<node id="{i}" lat="{lat}" lon="{lon}"/>' for i, (lat, lon) in enumerate(
        [(49.0, 8.0), (49.0 + length_deg, 8.0), (49.0, 8.00005), (49.0 + length_deg, 8.00005)],
        start=1)]
    ways = ['<way id="10"><nd ref="1"/><nd ref="2"/><tag k="type" v="line_thin"/>'
            '<tag k="subtype" v="solid"/></way>',
            '<way id="11"><nd ref="3"/><nd ref="4"/><tag k="type" v="line_thin"/>'
            '<tag k="subtype" v="solid"/></way>']
    rel = ('<relation id="20"><member type="way" ref="10" role="left"/>'
           '<member type="way" ref="11" role="right"/><tag k="type" v="lanelet"/>'
           '<tag k="subtype" v="road"/><tag k="location" v="urban"/>'
           '<tag k="one_way" v="yes"/></relation>')
    return osm(*nodes, *ways, rel)


def refused(client: TestClient, body: dict[str, Any], status: int = 422) -> dict[str, Any]:
    r = client.post("/api/maps", json=body)
    assert r.status_code == status, r.text
    assert "Traceback" not in r.text
    (item,) = r.json()["detail"]
    return item


def test_truncated_osm_names_the_line(client: TestClient) -> None:
    path = next((f for f in LANELET2_MAPS), None)
    if path is None:
        pytest.skip(NO_DATA)
    _need_reader(path)
    text = path.read_text("utf-8")
    e = refused(client, {"text": text[: len(text) // 2], "name": "cut.osm"})
    assert e["type"] == "parse_error" and e["loc"] == ["body", "text"]
    assert e["file"] == "cut.osm" and e["line"] > 1
    assert "not a valid OSM" in e["msg"] and "/tmp" not in e["msg"]


def test_truncated_commonroad_names_the_line(client: TestClient) -> None:
    path = next((f for f in IMPORTED if f.suffix == ".xml"), None)
    if path is None:
        pytest.skip(NO_DATA)
    _need_reader(path)
    text = path.read_text("utf-8")
    e = refused(client, {"text": text[: len(text) // 3], "name": "cut.xml"})
    assert e["type"] == "parse_error" and e["file"] == "cut.xml" and e["line"] > 1, e
    assert "CommonRoad" in e["msg"]


@pytest.mark.skipif(not HAVE_LANELET2, reason=EXTRA.format(pkg="lanelet2"))
@pytest.mark.parametrize("text, match", [
    (osm('<node id="1" lat="49.0" lon="8.0"/>'), "no drivable lanelet"),
    (osm(), "no OSM node"),
], ids=["no-ways", "no-nodes"])
def test_osm_without_a_road_says_so(client: TestClient, text: str, match: str) -> None:
    e = refused(client, {"text": text, "name": "empty.osm"})
    assert e["type"] == "parse_error" and e["file"] == "empty.osm"
    assert match in e["msg"]


def test_binary_blob_is_not_a_text_document(client: TestClient) -> None:
    blob = bytes(range(256)).decode("latin-1") * 4
    e = refused(client, {"text": blob, "name": "blob.bin"})
    assert e["type"] == "parse_error" and "not a text document" in e["msg"]
    assert "U+0000" in e["msg"] and e["line"] == 1


@pytest.mark.parametrize("body, match", [
    ({"text": "<?xml version='1.0'?>\n<gpx><trk/></gpx>"}, "root element <gpx> is neither"),
    ({"text": osm().replace("<osm", '<!DOCTYPE osm [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                            "\n<osm")}, "<!DOCTYPE> declarations are not accepted"),
    ({"rndf": osm()}, "Lanelet2 document .* send it as `text`"),
    ({"text": "RNDF_name\tx\nnum_segments\t1\n", "format": "lanelet2"}, "not a valid OSM"),
], ids=["other-xml", "dtd", "osm-as-rndf", "rndf-as-lanelet2"])
def test_wrong_documents_name_the_problem(client: TestClient, body: dict[str, Any],
                                          match: str) -> None:
    if body.get("format") == "lanelet2" and not HAVE_LANELET2:
        pytest.skip(EXTRA.format(pkg="lanelet2"))
    e = refused(client, body)
    assert e["type"] == "parse_error", e
    import re

    assert re.search(match, e["msg"]), e["msg"]


def test_limits_apply_to_the_new_formats(client: TestClient) -> None:
    from ssti_plan.service import limits as L

    e = refused(client, {"text": "<osm>" + " " * L.MAX_MAP_DOCUMENT_CHARS})
    assert e["loc"] == ["body", "text"] and e["type"] == "string_too_long"
    rndf_text = "RNDF_name\tbig\n" + "x" * L.MAX_RNDF_CHARS
    e = refused(client, {"text": rndf_text})
    assert e["loc"] == ["body", "text"] and f"at most {L.MAX_RNDF_CHARS}" in e["msg"]
    if HAVE_LANELET2:   # a lanelet 60 km long: past MAX_MAP_EXTENT_M
        e = refused(client, {"text": osm_lanelet(0.55), "name": "long.osm"})
        assert e["loc"] == ["body", "text"] and "at most 50000 m" in e["msg"], e


@pytest.mark.parametrize("bom", ["", "\ufeff"], ids=["plain", "byte-order-mark"])
def test_a_small_osm_lanelet_loads(client: TestClient, bom: str) -> None:
    """The synthetic lanelet of the limit test is a valid map when short (so the limit test
    fails on the extent, not on the document), with or without a byte-order mark."""
    if not HAVE_LANELET2:
        pytest.skip(EXTRA.format(pkg="lanelet2"))
    r = client.post("/api/maps", json={"text": bom + osm_lanelet(0.001)})
    assert r.status_code == 201, r.text
    assert r.json()["lanes"] == 1 and r.json()["format"] == "lanelet2"


# ---- a missing optional package -------------------------------------------------------------
@pytest.mark.parametrize("modules, text, package", [
    (("lanelet2",), osm_lanelet(0.001), "lanelet2"),
    (("commonroad", "commonroad.common.file_reader"),
     '<?xml version="1.0"?>\n<commonRoad timeStepSize="0.1"></commonRoad>\n', "commonroad-io"),
], ids=["lanelet2", "commonroad-io"])
def test_missing_package_is_501_naming_the_extra(tmp_path: Path, monkeypatch, modules,
                                                 text: str, package: str) -> None:
    for m in modules:
        monkeypatch.setitem(sys.modules, m, None)  # `import m` raises ImportError
    with TestClient(_app(tmp_path)) as c:
        r = c.post("/api/maps", json={"text": text})
        assert r.status_code == 501, r.text
        (e,) = r.json()["detail"]
        assert e["type"] == "missing_dependency" and e["loc"] == ["body"]
        assert f"optional package {package!r}" in e["msg"] and "'interop' extra" in e["msg"]
        assert "Traceback" not in r.text
        assert c.get("/api/health").status_code == 200   # the service goes on


def test_a_point_at_a_join_snaps_to_where_a_lane_goes_on() -> None:
    """Lanelet maps join lanes at one point (a lane's last waypoint is its successor's first):
    a drive's start there is a waypoint its lane goes on from, a goal one its lane arrives at
    (``drives.snap``; the web map's click does the same)."""
    from ssti_plan.interop import load_imported
    from ssti_plan.service import models as M
    from ssti_plan.service.drives import snap

    path = next((f for f in LANELET2_MAPS), None)
    if path is None:
        pytest.skip(NO_DATA)
    _need_reader(path)
    net = load_imported(path).network
    joins = 0
    for lane in net.lanes():
        for ex in lane.exits:
            a, b = net.waypoint(ex.from_id), net.waypoint(ex.to_id)
            if math.dist((a.x_m, a.y_m), (b.x_m, b.y_m)) > 1e-6:
                continue
            joins += 1
            p = M.PointIn(x_m=a.x_m, y_m=a.y_m)
            s, g = snap(net, p, "start"), snap(net, p, "goal")
            assert s.snap_m < 1e-3 and g.snap_m < 1e-3
            assert net.lane(s.id.lane_id).waypoints[-1].id != s.id, (ex, s.id)
            assert net.lane(g.id.lane_id).waypoints[0].id != g.id, (ex, g.id)
    assert joins > 100
