"""32 parallel clients mixing route, lane-change and session-step requests against the real
server: no errors, and every answer is the right one for its own request (distinct inputs,
so a crossed answer is detected)."""

from __future__ import annotations

import asyncio
import math
import random

import httpx

import rndf
from ssti_plan.config import default_config
from ssti_plan.config.adapters import routing_params
from ssti_plan.routing import NoRoute, RoutePlanner

N_CLIENTS = 32


def _route_cases(k: int) -> list[tuple[str, str, list[str] | None]]:
    """k (start, goal, expected nodes or None for no route) from the reference planner."""
    net = rndf.load_builtin("darpa_sample")
    ref = RoutePlanner(net, routing_params(default_config()))
    ids = [str(w.id) for lane in net.lanes() for w in lane.waypoints]
    rng = random.Random(7)
    out: list[tuple[str, str, list[str] | None]] = []
    while len(out) < k:
        a, b = rng.sample(ids, 2)
        try:
            out.append((a, b, [str(n) for n in ref.route(a, b).nodes]))
        except NoRoute:
            out.append((a, b, None))
    return out


async def _client(i: int, base: str, map_id: str, routes: list, errors: list[str]) -> int:
    checked = 0
    async with httpx.AsyncClient(base_url=base, timeout=120.0) as c:
        width = 3.0 + 0.05 * i  # distinct per client: a crossed answer ends at the wrong y
        direction = "left" if i % 2 == 0 else "right"
        speed = 5.0 + 0.25 * i
        sess = None
        if i % 4 == 0:
            r = await c.post("/api/sessions", json={"map_id": map_id, "start": "1.2.1",
                                                    "goal": "1.2.6"})
            if r.status_code != 201:
                errors.append(f"client {i}: session {r.status_code} {r.text}")
                return checked
            sess = r.json()
        for k in range(6):
            kind = (i + k) % 3
            if kind == 0 or (kind == 2 and sess is None):
                start, goal, expect = routes[(i * 6 + k) % len(routes)]
                r = await c.post(f"/api/maps/{map_id}/routes", json={"start": start,
                                                                      "goal": goal})
                if r.status_code != 200:
                    errors.append(f"client {i}: route {r.status_code} {r.text}")
                    continue
                doc = r.json()
                got = doc["nodes"] if doc["ok"] else None
                if got != expect:
                    errors.append(f"client {i}: route {start}->{goal} crossed/wrong")
            elif kind == 1:
                r = await c.post("/api/maneuvers/lane-change", json={
                    "speed_mps": speed, "lane_width_m": width, "direction": direction})
                if r.status_code != 200:
                    errors.append(f"client {i}: lane change {r.status_code} {r.text}")
                    continue
                doc = r.json()
                sign = 1.0 if direction == "left" else -1.0
                tr = doc["trajectory"]
                if not doc["feasible"] or abs(tr[-1][2] - sign * width) > 0.1 or \
                        abs(tr[0][4] - speed) > 1e-3:
                    errors.append(f"client {i}: lane change answer not its own "
                                  f"(y_end {tr[-1][2] if tr else None}, want {sign * width})")
            else:
                assert sess is not None
                x, y, yaw = sess["start_pose"]
                obj = {"id": f"car-{i}", "x_m": x + 20.0 * math.cos(yaw),
                       "y_m": y + 20.0 * math.sin(yaw), "yaw_rad": yaw}
                r = await c.post(f"/api/sessions/{sess['id']}/step", json={
                    "t_s": 0.1 * k, "x_m": x, "y_m": y, "yaw_rad": yaw, "v_mps": 2.0,
                    "objects": [obj]})
                if r.status_code != 200:
                    errors.append(f"client {i}: step {r.status_code} {r.text}")
                    continue
                doc = r.json()
                if doc["session_id"] != sess["id"] or doc["lead_id"] != f"car-{i}":
                    errors.append(f"client {i}: step answer of another session")
            checked += 1
        if sess is not None:
            await c.delete(f"/api/sessions/{sess['id']}")
    return checked


def test_parallel_mixed_clients(server, sample_map: str) -> None:
    routes = _route_cases(64)
    errors: list[str] = []

    async def main() -> list[int]:
        return await asyncio.gather(*(_client(i, server.url, sample_map, routes, errors)
                                      for i in range(N_CLIENTS)))

    counts = asyncio.run(main())
    assert not errors, errors[:5]
    assert sum(counts) == N_CLIENTS * 6
