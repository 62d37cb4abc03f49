"""Service state: maps, missions, vehicle sessions and simulations.

Maps and missions are content-addressed (their id is a hash of what was uploaded) and their
source is written to the server's state directory, so every worker process can serve any id
(each builds its own Planner, graph and solvers from it on first use: per-worker solver
instances). Simulations run in the worker that started them; status and outputs go to the
state directory, so any worker can answer a poll. Vehicle sessions hold controller state in
the worker that created them: with ``--workers N > 1`` a step reaching another worker is
answered 409 naming the owner (use one worker for sessions; see docs/api.md).

Within a worker, each map/mission Planner has its own lock (one thread at a time per
Planner, as the API requires); the maneuver solvers are shared per process and guarded by
one lock; each session has its own Planner and lock, so no state is shared between sessions.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time
import uuid
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ssti_plan.api import Planner
from ssti_plan.config import Config


class NotFound(KeyError):
    """An unknown id (answered 404); ``kind`` is what was looked up."""

    def __init__(self, kind: str, ident: str) -> None:
        super().__init__(f"{kind} {ident!r} not found")
        self.kind = kind
        self.ident = ident

    def __str__(self) -> str:
        return f"{self.kind} {self.ident!r} not found"


class WrongWorker(Exception):
    """A session owned by another worker process (answered 409)."""


def _digest(*parts: str) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode("utf-8"))
        h.update(b"\0")
    return h.hexdigest()[:20]


@dataclass
class PlannerSlot:
    """A Planner and the lock that makes it one-thread-at-a-time."""

    planner: Planner
    lock: threading.Lock = field(default_factory=threading.Lock)


@dataclass
class Session:
    id: str
    map_id: str
    slot: PlannerSlot
    steps: int = 0
    created_s: float = field(default_factory=time.time)


class Store:
    """One worker's view of the service state (see the module docstring)."""

    def __init__(self, config: Config, state_dir: Path) -> None:
        self.config = config
        self.limits = config.service
        self.dir = state_dir
        for sub in ("maps", "missions", "sims", "sessions"):
            (self.dir / sub).mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._maps: OrderedDict[str, PlannerSlot] = OrderedDict()
        self._missions: OrderedDict[str, PlannerSlot] = OrderedDict()
        self._sessions: OrderedDict[str, Session] = OrderedDict()
        self.maneuver_lock = threading.Lock()
        self.maneuvers = PlannerSlot(Planner(config))
        self._sim_pool = ThreadPoolExecutor(max_workers=self.limits.simulation_threads,
                                            thread_name_prefix="ssti-sim")
        self.pid = os.getpid()

    # ---- maps ------------------------------------------------------------------------------
    def add_map(self, builtin: str | None, text: str | None, name: str) -> tuple[str, Planner]:
        """Parse and register a map; returns its id and a Planner with it loaded. Raises
        ParseError / PlannerError for bad input."""
        spec = {"builtin": builtin} if builtin is not None else {"rndf": text, "name": name}
        mid = "m" + _digest(json.dumps(spec, sort_keys=True))
        with self._lock:
            slot = self._maps.get(mid)
        if slot is None:
            slot = PlannerSlot(self._planner_from_spec(spec))
            self._write(self.dir / "maps" / f"{mid}.json", spec)
            self._remember(self._maps, mid, slot, self.limits.max_maps)
        return mid, slot.planner

    def _planner_from_spec(self, spec: dict[str, Any]) -> Planner:
        p = Planner(self.config)
        if spec.get("builtin") is not None:
            p.load_map(spec["builtin"])
        else:
            p.load_map(spec["rndf"], name=spec.get("name", "upload.rndf"))
        return p

    def map_slot(self, mid: str) -> PlannerSlot:
        with self._lock:
            slot = self._maps.get(mid)
            if slot is not None:
                self._maps.move_to_end(mid)
                return slot
        spec = self._read(self.dir / "maps" / f"{mid}.json", "map", mid)
        slot = PlannerSlot(self._planner_from_spec(spec))
        return self._remember(self._maps, mid, slot, self.limits.max_maps)

    def map_spec(self, mid: str) -> dict[str, Any]:
        return self._read(self.dir / "maps" / f"{mid}.json", "map", mid)

    # ---- missions --------------------------------------------------------------------------
    def add_mission(self, mid: str, builtin: str | None, mdf: str | None,
                    checkpoints: list[int] | None, name: str) -> tuple[str, tuple[int, ...]]:
        base = self.map_slot(mid)  # 404 for an unknown map
        spec = {"map_id": mid, "builtin": builtin, "mdf": mdf, "checkpoints": checkpoints,
                "name": name}
        sid = "s" + _digest(json.dumps(spec, sort_keys=True))
        with self._lock:
            slot = self._missions.get(sid)
        if slot is None:
            slot = PlannerSlot(self._mission_planner(spec, base))
            self._write(self.dir / "missions" / f"{sid}.json", spec)
            self._remember(self._missions, sid, slot, self.limits.max_maps)
        return sid, slot.planner.checkpoints

    def _mission_planner(self, spec: dict[str, Any], base: PlannerSlot | None = None
                         ) -> Planner:
        base = base or self.map_slot(spec["map_id"])
        p = Planner(self.config, map=base.planner.network)
        if spec.get("builtin") is not None:
            p.load_mission(spec["builtin"])
        elif spec.get("mdf") is not None:
            p.load_mission(spec["mdf"], name=spec.get("name", "upload.mdf"))
        else:
            p.load_mission(list(spec["checkpoints"]))
        return p

    def mission_slot(self, sid: str) -> PlannerSlot:
        with self._lock:
            slot = self._missions.get(sid)
            if slot is not None:
                self._missions.move_to_end(sid)
                return slot
        spec = self.mission_spec(sid)
        slot = PlannerSlot(self._mission_planner(spec))
        return self._remember(self._missions, sid, slot, self.limits.max_maps)

    def mission_spec(self, sid: str) -> dict[str, Any]:
        return self._read(self.dir / "missions" / f"{sid}.json", "mission", sid)

    # ---- sessions --------------------------------------------------------------------------
    def add_session(self, planner: Planner) -> Session:
        sid = f"v{self.pid}x{uuid.uuid4().hex[:16]}"
        sess = Session(sid, "", PlannerSlot(planner))
        self._remember(self._sessions, sid, sess, self.limits.max_sessions)  # type: ignore[arg-type]
        (self.dir / "sessions" / sid).write_text(str(self.pid), "utf-8")
        return sess

    def session(self, sid: str) -> Session:
        with self._lock:
            s = self._sessions.get(sid)
        if s is not None:
            return s
        try:
            owner = (self.dir / "sessions" / sid).read_text("utf-8")
        except OSError:
            raise NotFound("session", sid) from None
        if owner != str(self.pid):
            raise WrongWorker(f"session {sid!r} lives in worker process {owner}, this is "
                              f"{self.pid}: run the service with --workers 1 for sessions")
        raise NotFound("session", sid)  # evicted (service.max_sessions)

    def drop_session(self, sid: str) -> None:
        self.session(sid)
        with self._lock:
            self._sessions.pop(sid, None)
        (self.dir / "sessions" / sid).unlink(missing_ok=True)

    @property
    def n_sessions(self) -> int:
        return len(self._sessions)

    @property
    def n_maps(self) -> int:
        return len(self._maps)

    # ---- simulations -----------------------------------------------------------------------
    def sim_dir(self, sim_id: str) -> Path:
        d = self.dir / "sims" / sim_id
        if not (d / "status.json").is_file():
            raise NotFound("simulation", sim_id)
        return d

    def new_sim(self) -> tuple[str, Path]:
        active = [p for p in (self.dir / "sims").iterdir()
                  if self._status(p).get("status") in ("queued", "running")]
        if len(active) >= self.limits.max_simulations:
            raise OverflowError(f"{len(active)} simulations are queued or running "
                                f"(service.max_simulations = {self.limits.max_simulations})")
        sim_id = "r" + uuid.uuid4().hex[:20]
        d = self.dir / "sims" / sim_id
        d.mkdir(parents=True)
        self.set_status(d, "queued")
        return sim_id, d

    def submit(self, fn: Any) -> None:
        self._sim_pool.submit(fn)

    def set_status(self, d: Path, status: str, **extra: Any) -> None:
        self._write(d / "status.json", {"status": status, **extra})

    def status(self, sim_id: str) -> dict[str, Any]:
        return self._status(self.sim_dir(sim_id))

    @property
    def n_simulations(self) -> int:
        return sum(1 for _ in (self.dir / "sims").iterdir())

    @staticmethod
    def _status(d: Path) -> dict[str, Any]:
        try:
            return json.loads((d / "status.json").read_text("utf-8"))
        except (OSError, ValueError):
            return {}

    # ---- helpers ---------------------------------------------------------------------------
    def _remember(self, table: OrderedDict, key: str, value: Any, cap: int) -> Any:
        with self._lock:
            cur = table.get(key)
            if cur is not None:
                return cur
            table[key] = value
            while len(table) > cap:
                old, _ = table.popitem(last=False)
                if table is self._sessions:
                    (self.dir / "sessions" / old).unlink(missing_ok=True)
            return value

    @staticmethod
    def _write(path: Path, doc: dict[str, Any]) -> None:
        tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
        tmp.write_text(json.dumps(doc), "utf-8")
        os.replace(tmp, path)

    @staticmethod
    def _read(path: Path, kind: str, ident: str) -> dict[str, Any]:
        try:
            return json.loads(path.read_text("utf-8"))
        except (OSError, ValueError):
            raise NotFound(kind, ident) from None

    def close(self) -> None:
        self._sim_pool.shutdown(wait=False, cancel_futures=True)
