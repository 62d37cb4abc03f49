"""Drives (``POST /api/maps/{id}/drives``): a start and a goal, as waypoint ids or map points,
snapped, checked and driven in closed loop; every bad input a 422 naming its field; the
replay of a finished run (``GET /api/simulations/{id}/replay``)."""

from __future__ import annotations

import math
import time

import httpx
import pytest

import rndf
from rndf import WaypointId
from ssti_plan.service import limits as L
from ssti_plan.service import models as M
from ssti_plan.service.drives import snap, with_checkpoint


def _wait(client: httpx.Client, sim_id: str, timeout_s: float = 240.0) -> dict:
    t0 = time.monotonic()
    while True:
        st = client.get(f"/api/simulations/{sim_id}").json()
        if st["status"] in ("done", "failed"):
            return st
        assert time.monotonic() - t0 < timeout_s, f"simulation {sim_id} did not finish"
        time.sleep(0.25)


@pytest.fixture(scope="module")
def net() -> rndf.RoadNetwork:
    return rndf.load_builtin("darpa_sample")


# ---- snapping and the run's map, without the server -------------------------------------------
def test_points_snap_to_the_nearest_lane_waypoint(net) -> None:
    w = net.waypoint("4.1.3")
    s = snap(net, M.PointIn(x_m=w.x_m + 1.5, y_m=w.y_m - 2.0), "start")
    assert str(s.id) == "4.1.3" and s.snap_m == pytest.approx(2.5, abs=1e-6)
    assert s.checkpoint == 1
    # brute force over every lane waypoint: the same one
    p = (w.x_m + 17.0, w.y_m + 3.0)
    best = min((wp for lane in net.lanes() for wp in lane.waypoints),
               key=lambda wp: math.hypot(wp.x_m - p[0], wp.y_m - p[1]))
    assert snap(net, M.PointIn(x_m=p[0], y_m=p[1]), "goal").id == best.id


def test_a_goal_may_be_a_parking_spot_checkpoint_a_start_may_not(net) -> None:
    spot = net.waypoint("14.2.2")
    g = snap(net, M.PointIn(x_m=spot.x_m, y_m=spot.y_m), "goal")
    assert str(g.id) == "14.2.2" and g.checkpoint == 13
    s = snap(net, M.PointIn(x_m=spot.x_m, y_m=spot.y_m), "start")
    assert str(s.id) != "14.2.2" and s.id.parent in {lane.id for lane in net.lanes()}


def test_with_checkpoint_adds_one_and_keeps_the_geometry(net) -> None:
    wid = WaypointId.parse("6.1.4")
    derived, number = with_checkpoint(net, wid)
    assert number == max(int(c.checkpoint_id) for c in net.checkpoints()) + 1
    back = rndf.parse_rndf(rndf.write_rndf(derived))
    assert back.checkpoint(number) == wid
    assert back.frame == net.frame
    assert (back.waypoint(wid).x_m, back.waypoint(wid).y_m) == (net.waypoint(wid).x_m,
                                                                 net.waypoint(wid).y_m)
    assert sum(1 for _ in back.checkpoints()) == sum(1 for _ in net.checkpoints()) + 1
    assert not net.has_checkpoint(number)  # the map itself is unchanged


# ---- the endpoint ------------------------------------------------------------------------------
def test_drive_between_waypoints_completes_and_replays(client: httpx.Client, sample_map: str,
                                                       net) -> None:
    r = client.post(f"/api/maps/{sample_map}/drives", json={"start": "4.1.3", "goal": "4.1.6"})
    assert r.status_code == 202, r.text
    d = r.json()
    assert d["status"] == "queued" and d["map_id"] == sample_map
    assert d["start"] == {"id": "4.1.3", "x_m": round(net.waypoint("4.1.3").x_m, 3),
                          "y_m": round(net.waypoint("4.1.3").y_m, 3), "snap_m": 0.0,
                          "checkpoint": 1}
    assert d["goal"]["id"] == "4.1.6" and d["goal"]["checkpoint"] == 2
    assert d["route"]["ok"] and d["route"]["nodes"][0] == "4.1.3"
    assert d["route"]["nodes"][-1] == "4.1.6"
    assert d["time_limit_s"] == pytest.approx(2 * d["route"]["travel_time_s"] + 60.0, abs=0.01)
    st = _wait(client, d["id"])
    assert st["status"] == "done", st["error"]
    res = st["result"]
    assert res["outcome"] == "completed" and res["checkpoints_reached"] == [2]
    assert st["progress"]["done"] and st["progress"]["checkpoints_total"] == 1
    rp = client.get(f"/api/simulations/{d['id']}/replay")
    assert rp.status_code == 200, rp.text
    rp = rp.json()
    n = len(rp["t_s"])
    assert 50 < n <= L.MAX_REPLAY_FRAMES
    assert len(rp["pose"]) == len(rp["gear"]) == len(rp["behavior"]) == len(rp["obstacles"]) == n
    assert all(b > a for a, b in zip(rp["t_s"], rp["t_s"][1:], strict=False))
    assert rp["t_s"][-1] == pytest.approx(res["sim_time_s"], abs=0.1)
    start, goal = net.waypoint("4.1.3"), net.waypoint("4.1.6")
    assert math.dist(rp["pose"][0][:2], (start.x_m, start.y_m)) < 1.0
    assert math.dist(rp["pose"][-1][:2], (goal.x_m, goal.y_m)) < 8.0
    assert rp["vehicle"] == {k: res["vehicle"][k] for k in ("length_m", "width_m",
                                                            "rear_overhang_m")}
    assert rp["obstacle_ids"] == [] and all(f == [] for f in rp["obstacles"])
    assert [e["kind"] for e in rp["events"]][0] == "start"


def test_drive_from_points_to_a_waypoint_not_a_checkpoint(client: httpx.Client,
                                                           sample_map: str, net) -> None:
    a, b = net.waypoint("4.1.3"), net.waypoint("4.1.5")
    assert not any(c.waypoint_id == b.id for c in net.checkpoints())
    r = client.post(f"/api/maps/{sample_map}/drives", json={
        "start": {"x_m": a.x_m + 3.0, "y_m": a.y_m}, "goal": {"x_m": b.x_m, "y_m": b.y_m - 2.0}})
    assert r.status_code == 202, r.text
    d = r.json()
    assert d["start"]["id"] == "4.1.3" and d["start"]["snap_m"] == pytest.approx(3.0, abs=1e-3)
    assert d["goal"]["id"] == "4.1.5" and d["goal"]["snap_m"] == pytest.approx(2.0, abs=1e-3)
    new_cp = d["goal"]["checkpoint"]
    assert new_cp == 18  # the map has 17: the run's map gets one more, at the goal
    st = _wait(client, d["id"])
    assert st["status"] == "done", st["error"]
    assert st["result"]["outcome"] == "completed"
    assert st["result"]["checkpoints_reached"] == [new_cp]


def test_a_short_time_limit_ends_the_drive_with_that_outcome(client: httpx.Client,
                                                              sample_map: str) -> None:
    r = client.post(f"/api/maps/{sample_map}/drives",
                    json={"start": "4.1.3", "goal": "13.1.6", "time_limit_s": 15.0})
    assert r.status_code == 202, r.text
    assert r.json()["time_limit_s"] == 15.0
    st = _wait(client, r.json()["id"])
    assert st["result"]["outcome"] == "time_limit" and not st["result"]["completed"]


@pytest.mark.parametrize(("body", "field", "words"), [
    ({"start": {"x_m": 5000.0, "y_m": 0.0}, "goal": "4.1.6"}, "start", "off the map"),
    ({"start": "4.1.3", "goal": {"x_m": 0.0, "y_m": -9000.0}}, "goal", "off the map"),
    ({"start": "99.1.1", "goal": "4.1.6"}, "start", "no waypoint 99.1.1"),
    ({"start": "4.1.3", "goal": "4.9.6"}, "goal", "no waypoint 4.9.6"),
    ({"start": "14.0.1", "goal": "4.1.6"}, "start", "zone perimeter point"),
    ({"start": "14.2.2", "goal": "4.1.6"}, "start", "parking-spot waypoint"),
    ({"start": "4.1.3", "goal": "14.0.2"}, "goal", "zone perimeter point"),
    ({"start": "4.1.3", "goal": "4.1.3"}, "goal", "is the start"),
    ({"start": "4.1.3", "goal": "1.1.1"}, "goal", "no route from 4.1.3 to 1.1.1"),
    ({"start": "4.1.3", "goal": "4.1.6", "time_limit_s": 0.0}, "time_limit_s", ""),
    ({"start": "4.1.3", "goal": "4.1.6", "time_limit_s": L.MAX_DRIVE_TIME_S + 1}, "time_limit_s",
     ""),
    ({"start": {"x_m": float("nan"), "y_m": 0.0}, "goal": "4.1.6"}, "start", ""),
    ({"start": "4.1", "goal": "4.1.6"}, "start", ""),
    ({"goal": "4.1.6"}, "start", ""),
    ({"start": "4.1.3", "goal": "4.1.6", "speed": 3}, "speed", ""),
])
def test_bad_drives_are_422_naming_the_field(client: httpx.Client, sample_map: str,
                                              body: dict, field: str, words: str) -> None:
    n0 = client.get("/api/health").json()["simulations"]
    content = httpx.Request("POST", "/", json=body).content if "nan" not in str(body) else (
        b'{"start": {"x_m": NaN, "y_m": 0.0}, "goal": "4.1.6"}')
    r = client.post(f"/api/maps/{sample_map}/drives", content=content,
                    headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert any(field in [str(x) for x in e["loc"]] for e in detail), detail
    assert words in " ".join(e["msg"] for e in detail)
    if "no route" in words:
        assert detail[0]["type"] == "no_route"
    assert client.get("/api/health").json()["simulations"] == n0  # nothing was started


def test_drive_on_an_unknown_map_is_404(client: httpx.Client) -> None:
    r = client.post("/api/maps/mdoesnotexist/drives", json={"start": "4.1.3", "goal": "4.1.6"})
    assert r.status_code == 404 and r.json()["detail"][0]["loc"] == ["path", "map"]


def test_replay_of_an_unknown_simulation_is_404(client: httpx.Client) -> None:
    assert client.get("/api/simulations/rnope/replay").status_code == 404


def test_replay_draws_the_obstacles_over_time(client: httpx.Client, sample_map: str) -> None:
    sc = (f"name: mover\nmap: {sample_map}\nmission: [1, 2]\n"
          "traffic: [{kind: static, id: parked, waypoint: 9.2.2},\n"
          "          {kind: mover, id: walker, start: 9.1.1, speed: [{t_s: 0, v_mps: 3}]}]\n"
          "end: {time_limit_s: 120}\n")
    r = client.post("/api/simulations", json={"scenario": sc, "images": False})
    assert r.status_code == 202, r.text
    st = _wait(client, r.json()["id"])
    assert st["status"] == "done", st["error"]
    rp = client.get(f"/api/simulations/{r.json()['id']}/replay").json()
    assert rp["obstacle_ids"] == ["parked", "walker"]
    first, last = rp["obstacles"][0], rp["obstacles"][-1]
    by_id = {rp["obstacle_ids"][int(o[0])]: o for o in first}
    assert set(by_id) == {"parked", "walker"}
    parked_end = next(o for o in last if rp["obstacle_ids"][int(o[0])] == "parked")
    assert parked_end[1:4] == by_id["parked"][1:4]  # a parked car stays
    walker = [next((o for o in f if rp["obstacle_ids"][int(o[0])] == "walker"), None)
              for f in rp["obstacles"]]
    seen = [w for w in walker if w is not None]
    assert math.dist(seen[0][1:3], seen[-1][1:3]) > 20.0  # the mover moved
