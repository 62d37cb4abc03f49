"""A real uvicorn server (``ssti-plan serve``) on a free loopback port, shared by the service
tests of one session, with a small body limit so that oversize bodies are cheap to send."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

MAX_BODY_BYTES = 200_000


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass(frozen=True)
class Server:
    url: str
    state_dir: Path
    log: Path

    def client(self, **kw: object) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=60.0, **kw)  # type: ignore[arg-type]


def start_server(tmp: Path, *extra: str) -> tuple[subprocess.Popen, Server]:
    port = free_port()
    log = tmp / "server.log"
    state = tmp / "state"
    cmd = [sys.executable, "-m", "ssti_plan.cli", "serve", "--host", "127.0.0.1", "--port",
           str(port), "--state-dir", str(state), "--set",
           f"service.max_body_bytes={MAX_BODY_BYTES}", *extra]
    fh = log.open("wb")
    proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60.0
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {log.read_text(errors='replace')}")
        try:
            if httpx.get(url + "/api/health", timeout=1.0).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"server did not start: {log.read_text(errors='replace')}")
        time.sleep(0.2)
    return proc, Server(url, state, log)


def stop_server(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    proc, srv = start_server(tmp_path_factory.mktemp("serve"))
    yield srv
    stop_server(proc)


@pytest.fixture(scope="session")
def client(server: Server) -> Iterator[httpx.Client]:
    with server.client() as c:
        yield c


@pytest.fixture(scope="session")
def sample_map(client: httpx.Client) -> str:
    r = client.post("/api/maps", json={"builtin": "darpa_sample"})
    assert r.status_code == 201, r.text
    return r.json()["id"]


@pytest.fixture(scope="session")
def sample_mission(client: httpx.Client, sample_map: str) -> str:
    r = client.post(f"/api/maps/{sample_map}/missions", json={"builtin": "darpa_sample_mdf"})
    assert r.status_code == 201, r.text
    return r.json()["id"]
