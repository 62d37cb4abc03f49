"""``--workers 2``: every worker answers any map/mission id (content-addressed, shared state
directory) with the same route; a session step reaching the other worker is a 409 naming the
owner, never a 404 or a 500; a simulation started on one worker can be polled on any."""

from __future__ import annotations

import time

import httpx

from .conftest import start_server, stop_server


def _fresh(url: str, method: str, path: str, **kw) -> httpx.Response:
    # a new connection per request, so that the kernel spreads them over the workers
    with httpx.Client(base_url=url, timeout=60.0) as c:
        return c.request(method, path, **kw)


def test_two_workers_share_maps_and_simulations(tmp_path) -> None:
    proc, srv = start_server(tmp_path, "--workers", "2")
    try:
        mid = _fresh(srv.url, "POST", "/api/maps", json={"builtin": "darpa_sample"}).json()["id"]
        answers, pids = set(), set()
        for _ in range(16):
            r = _fresh(srv.url, "POST", f"/api/maps/{mid}/routes",
                       json={"start": "1.1.1", "goal": "6.1.3"})
            assert r.status_code == 200, r.text
            answers.add(tuple(r.json()["nodes"]))
            pids.add(_fresh(srv.url, "GET", "/api/health").json()["worker_pid"])
        assert len(answers) == 1
        s = _fresh(srv.url, "POST", "/api/sessions",
                   json={"map_id": mid, "start": "1.2.1", "goal": "1.2.6"}).json()
        x, y, yaw = s["start_pose"]
        for _ in range(8):
            r = _fresh(srv.url, "POST", f"/api/sessions/{s['id']}/step",
                       json={"t_s": 0, "x_m": x, "y_m": y, "yaw_rad": yaw, "v_mps": 0})
            assert r.status_code in (200, 409), r.text
            if r.status_code == 409:
                assert "lives in worker process" in r.json()["detail"][0]["msg"]
        sim = _fresh(srv.url, "POST", "/api/simulations", json={
            "scenario": f"name: w\nmap: {mid}\nmission: [2]\nstart: {{waypoint: 4.1.4}}\n"
                        "end: {time_limit_s: 120}\n", "images": False}).json()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:
            st = _fresh(srv.url, "GET", f"/api/simulations/{sim['id']}")
            assert st.status_code == 200
            if st.json()["status"] in ("done", "failed"):
                break
            time.sleep(0.3)
        assert st.json()["status"] == "done", st.json()
    finally:
        stop_server(proc)
