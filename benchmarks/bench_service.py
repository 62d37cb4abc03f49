"""HTTP service load: route and lane-change requests against a running ``ssti-plan serve``
(started here on a free loopback port, one worker unless SSTI_BENCH_WORKERS says otherwise),
driven over loopback at 1, 8, 32 and 64 concurrent clients by a minimal asyncio HTTP/1.1
keep-alive client (``RawClient``), and for comparison by async httpx (``*_httpx`` cases).

Each sample is one request's latency (send to parsed answer); ``throughput_rps`` is requests
over the wall time of the whole level. The load generator runs in this process and shares the
machine's cores with the server, so the numbers are a lower bound of what the server alone
does. Bounded: a fixed number of requests per level, loopback only.
"""

from __future__ import annotations

import asyncio
import atexit
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import time
from functools import cache
from typing import Any

import httpx

import rndf
from benchmarks.harness import Case
from ssti_plan.config import default_config
from ssti_plan.config.adapters import routing_params
from ssti_plan.routing import NoRoute, RoutePlanner

LEVELS = (1, 8, 32, 64)
_STATS: dict[str, dict[str, Any]] = {}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@cache
def _server() -> tuple[str, str]:
    """(base url, sample map id) of a server started for this run (stopped at exit)."""
    port = _free_port()
    workers = os.environ.get("SSTI_BENCH_WORKERS", "1")
    state = tempfile.mkdtemp(prefix="ssti-bench-")
    proc = subprocess.Popen(
        [sys.executable, "-m", "ssti_plan.cli", "serve", "--host", "127.0.0.1", "--port",
         str(port), "--workers", workers, "--state-dir", state],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    atexit.register(lambda: (proc.terminate(), proc.wait(10)))
    url = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            if httpx.get(url + "/api/health", timeout=1.0).status_code == 200:
                break
        except httpx.HTTPError:
            time.sleep(0.1)
    else:
        raise RuntimeError("the service did not start")
    mid = httpx.post(url + "/api/maps", json={"builtin": "darpa_sample"}).json()["id"]
    return url, mid


@cache
def _pairs() -> list[tuple[str, str, list[str]]]:
    """Routable (start, goal, expected nodes) pairs on the sample map."""
    net = rndf.load_builtin("darpa_sample")
    ref = RoutePlanner(net, routing_params(default_config()))
    ids = [str(w.id) for lane in net.lanes() for w in lane.waypoints]
    rng = random.Random(11)
    out: list[tuple[str, str, list[str]]] = []
    while len(out) < 200:
        a, b = rng.sample(ids, 2)
        try:
            out.append((a, b, [str(n) for n in ref.route(a, b).nodes]))
        except NoRoute:
            continue
    return out


def _request(kind: str, i: int, mid: str) -> tuple[str, dict[str, Any]]:
    if kind == "route":
        a, b, _ = _pairs()[i % len(_pairs())]
        return f"/api/maps/{mid}/routes", {"start": a, "goal": b}
    speed = 5.0 + (i % 20) * 0.5
    return "/api/maneuvers/lane-change", {"speed_mps": speed, "lane_width_m": 3.66,
                                          "direction": "left" if i % 2 else "right"}


class RawClient:
    """A minimal HTTP/1.1 keep-alive JSON client on asyncio streams (one connection): far
    less client CPU per request than httpx, so the numbers show more of the server."""

    def __init__(self, host: str, port: int) -> None:
        self.host, self.port = host, port
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def post(self, path: str, body: dict[str, Any]) -> tuple[int, bytes]:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        assert self.reader is not None
        data = json.dumps(body).encode()
        self.writer.write(f"POST {path} HTTP/1.1\r\nHost: {self.host}\r\nContent-Type: "
                          f"application/json\r\nContent-Length: {len(data)}\r\n\r\n"
                          .encode() + data)
        head = await self.reader.readuntil(b"\r\n\r\n")
        status = int(head.split(b" ", 2)[1])
        length = 0
        for line in head.split(b"\r\n")[1:]:
            k, _, v = line.partition(b":")
            if k.strip().lower() == b"content-length":
                length = int(v)
        payload = await self.reader.readexactly(length)
        return status, payload

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            await self.writer.wait_closed()


async def _drain(kind: str, mid: str, n: int, posts: list[Any]) -> tuple[list[float], float, int]:
    """Send ``n`` requests, each connection (``post(path, body) -> status``) sending its next
    one when its answer arrives; returns the latencies [s], the wall time [s], the errors."""
    queue: asyncio.Queue[int] = asyncio.Queue()
    for i in range(n):
        queue.put_nowait(i)
    lat: list[float] = []
    errors = 0

    async def worker(post: Any) -> None:
        nonlocal errors
        while True:
            try:
                i = queue.get_nowait()
            except asyncio.QueueEmpty:
                return
            path, body = _request(kind, i, mid)
            t0 = time.perf_counter()
            status = await post(path, body)
            lat.append(time.perf_counter() - t0)
            errors += status != 200

    t0 = time.perf_counter()
    await asyncio.gather(*(worker(post) for post in posts))
    return lat, time.perf_counter() - t0, errors


async def _level_raw(kind: str, clients: int, n: int) -> tuple[list[float], float, int]:
    url, mid = _server()
    host, port = url.removeprefix("http://").split(":")
    conns = [RawClient(host, int(port)) for _ in range(clients)]
    for k, c in enumerate(conns):  # connect and warm up, untimed
        await c.post(*_request(kind, k, mid))

    def poster(c: RawClient) -> Any:
        async def post(path: str, body: Any) -> int:
            status, payload = await c.post(path, body)
            json.loads(payload)
            return status
        return post

    out = await _drain(kind, mid, n, [poster(c) for c in conns])
    for c in conns:
        await c.close()
    return out


async def _level(kind: str, clients: int, n: int) -> tuple[list[float], float, int]:
    url, mid = _server()
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=60.0, limits=limits) as c:
        async def post(path: str, body: Any) -> int:
            r = await c.post(path, json=body)
            r.json()
            return r.status_code

        # one warm-up request per connection, untimed
        await asyncio.gather(*(post(*_request(kind, k, mid)) for k in range(clients)))
        return await _drain(kind, mid, n, [post] * clients)


def _case(kind: str, clients: int, repeats: int, quick: int, client: str = "raw") -> Case:
    name = f"service_{kind}_c{clients}" + ("_httpx" if client == "httpx" else "")
    level = _level if client == "httpx" else _level_raw

    def measure(n: int) -> list[float]:
        lat, wall, errors = asyncio.run(level(kind, clients, max(n, clients)))
        _STATS[name] = {"clients": clients, "requests": len(lat), "client": client,
                        "throughput_rps": round(len(lat) / wall, 1), "errors": errors,
                        "workers": int(os.environ.get("SSTI_BENCH_WORKERS", "1"))}
        return lat

    def check() -> None:
        url, mid = _server()
        a, b, want = _pairs()[0]
        got = httpx.post(f"{url}/api/maps/{mid}/routes", json={"start": a, "goal": b}).json()
        assert got["nodes"] == want, "the service's route differs from the reference"
        lc = httpx.post(url + "/api/maneuvers/lane-change", json=_request("lc", 1, mid)[1],
                        timeout=60).json()
        assert lc["feasible"], lc

    goal = 0.020 if kind == "route" and clients == 64 else None
    return Case(name=name, measure=measure, repeats=repeats, quick_repeats=quick,
                check=check, extra=lambda: dict(_STATS.get(name, {})), goal_s=goal,
                description=f"{kind} requests, {clients} concurrent clients (p99 goal at 64: "
                            "20 ms, >= 500 req/s)" if kind == "route" else
                            f"lane-change NMPC requests, {clients} concurrent clients")


def cases(quick: bool) -> list[Case]:
    out = [_case("route", c, 2000, 64) for c in LEVELS]
    out += [_case("lane_change", c, 160, 16) for c in LEVELS]
    out += [_case("route", c, 2000, 64, client="httpx") for c in (1, 64)]
    return out
