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

Text is text: an uploaded map or mission is parsed here with ``rndf.parse_rndf`` /
``rndf.parse_mdf`` (a Lanelet2 or CommonRoad document by ``map_documents``, from a temporary
file the service writes) and the Planner gets the parsed object; a built-in is loaded by its
name. Nothing a client sends is ever opened as a path.

Memory: besides the count caps (``service.max_maps`` each for maps and missions,
``service.max_sessions``), the kept maps and missions are weighed by their source size and
the least recently used are evicted while the sum passes ``limits.MAX_HELD_SOURCE_BYTES``
(an evicted one is parsed again from the state directory when next asked for).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import queue
import threading
import time
import uuid
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rndf
from rndf.builtin import builtin_text
from ssti_plan.api import Planner, PlannerError
from ssti_plan.config import Config
from ssti_plan.service import limits as L
from ssti_plan.service import map_documents as D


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
    """A Planner and the lock that makes it one-thread-at-a-time; ``imported``: the Lanelet2 or
    CommonRoad map the Planner's network was built from (None for an RNDF), ``imported_info``
    its ``map info`` document once made."""

    planner: Planner
    lock: threading.Lock = field(default_factory=threading.Lock)
    imported: Any = None
    imported_info: Any = None


@dataclass
class Session:
    id: str
    map_id: str
    slot: PlannerSlot
    steps: int = 0
    created_s: float = field(default_factory=time.time)
    route_m: float = 0.0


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
        # maps and missions by last use, with their weights [bytes] (the memory budget)
        self._held: OrderedDict[tuple[str, str], int] = OrderedDict()
        self.held_bytes = 0
        self.session_route_m = 0.0  # summed route lengths of the kept sessions [m]
        self.maneuver_lock = threading.Lock()
        self.maneuvers = PlannerSlot(Planner(config))
        self._sim_pool: _DaemonPool | None = None  # made on the first simulation
        self.pid = os.getpid()

    # ---- maps ------------------------------------------------------------------------------
    def add_map(self, builtin: str | None, text: str | None, name: str | None,
                fmt: str | None = None, field: str = "rndf") -> tuple[str, PlannerSlot]:
        """Parse and register a map: a built-in name, or ``text`` of format ``fmt`` (None:
        detected by its content, see ``map_documents``) from request field ``field``; returns
        its id and its slot. Raises ParseError / PlannerError for bad input,
        MissingExtraError when the format's optional package is missing."""
        if builtin is not None:
            spec: dict[str, Any] = {"builtin": builtin}
        else:
            assert text is not None
            fmt = D.document_format(text, fmt, name or "upload", field)
            D.check_size(text, fmt, field)
            name = name or D.default_name(fmt)
            # an RNDF keeps the spec (and so the id) it always had
            spec = ({"rndf": text, "name": name} if fmt == "rndf" else
                    {"format": fmt, "text": text, "name": name})
        mid = "m" + _digest(json.dumps(spec, sort_keys=True))
        with self._lock:
            slot = self._maps.get(mid)
        if slot is None:
            slot = self._slot_from_spec(spec)
            self._write(self.dir / "maps" / f"{mid}.json", spec)
            slot = self._remember(self._maps, mid, slot, self.limits.max_maps,
                                  _map_weight(spec))
        return mid, slot

    def _slot_from_spec(self, spec: dict[str, Any]) -> PlannerSlot:
        """A Planner with the map of ``spec`` loaded: a built-in by its name, RNDF text parsed
        as text, a Lanelet2 or CommonRoad document read by ``map_documents`` (never a path the
        client gave)."""
        p = Planner(self.config)
        imported = None
        if spec.get("builtin") is not None:
            name = spec["builtin"]
            if name not in rndf.builtin_names() or "mdf" in name:
                raise PlannerError(f"unknown built-in map {name!r}", "builtin")
            net = rndf.load_builtin(name, strict=self.config.map.strict)
        elif spec.get("format") is not None:
            imported = D.load_document(spec["text"], spec["format"], spec["name"])
            net = imported.network
            _check_extent(net, "text")
        else:
            net = rndf.parse_rndf(spec["rndf"], filename=spec.get("name", "upload.rndf"),
                                  strict=self.config.map.strict)
            _check_extent(net)
        p.load_map(net)
        return PlannerSlot(p, imported=imported)

    def map_slot(self, mid: str) -> PlannerSlot:
        with self._lock:
            slot = self._maps.get(mid)
            if slot is not None:
                self.touch(self._maps, mid)
                return slot
        spec = self._read(self.dir / "maps" / f"{mid}.json", "map", mid)
        slot = self._slot_from_spec(spec)
        return self._remember(self._maps, mid, slot, self.limits.max_maps, _map_weight(spec))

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
            slot = self._remember(self._missions, sid, slot, self.limits.max_maps,
                                  self._mission_weight(spec))
        return sid, slot.planner.checkpoints

    def _mission_planner(self, spec: dict[str, Any], base: PlannerSlot | None = None
                         ) -> Planner:
        """A Planner with the map and the mission of ``spec``: a built-in MDF by its name, MDF
        text parsed as text (never opened as a path), or checkpoint numbers."""
        base = base or self.map_slot(spec["map_id"])
        p = Planner(self.config, map=base.planner.network)
        source: Any
        if spec.get("builtin") is not None:
            name = spec["builtin"]
            source = (rndf.load_builtin(name, strict=self.config.map.strict)
                      if name in rndf.builtin_names() else None)
            if not isinstance(source, rndf.Mission):
                raise PlannerError(f"unknown built-in MDF {name!r}", "builtin")
        elif spec.get("mdf") is not None:
            source = rndf.parse_mdf(spec["mdf"], filename=spec.get("name", "upload.mdf"),
                                    strict=self.config.map.strict)
        else:
            source = [int(c) for c in spec["checkpoints"]]
        n = len(source) if isinstance(source, list) else len(source.checkpoints)
        if n > L.MAX_CHECKPOINTS:
            raise PlannerError(f"the mission has {n} checkpoints; at most {L.MAX_CHECKPOINTS} "
                               "(a mission route searches once per leg)",
                               "mdf" if spec.get("mdf") is not None else "checkpoints")
        p.load_mission(source)
        return p

    def _mission_weight(self, spec: dict[str, Any]) -> int:
        """A mission's own lane graph is as large as its map's: weigh it like the map."""
        try:
            base = _map_weight(self.map_spec(spec["map_id"]))
        except NotFound:
            base = 0
        return base + len((spec.get("mdf") or "").encode("utf-8"))

    def mission_slot(self, sid: str) -> PlannerSlot:
        with self._lock:
            slot = self._missions.get(sid)
            if slot is not None:
                self.touch(self._missions, sid)
                return slot
        spec = self.mission_spec(sid)
        slot = PlannerSlot(self._mission_planner(spec))
        return self._remember(self._missions, sid, slot, self.limits.max_maps,
                              self._mission_weight(spec))

    def mission_spec(self, sid: str) -> dict[str, Any]:
        return self._read(self.dir / "missions" / f"{sid}.json", "mission", sid)

    # ---- sessions --------------------------------------------------------------------------
    def add_session(self, planner: Planner, route_m: float = 0.0) -> Session:
        """Keep a new session driving a route of ``route_m``; the least recently used are
        evicted past ``service.max_sessions`` or past ``limits.MAX_HELD_SESSION_ROUTE_M`` of
        routes in total (a session's drive plan grows with its route)."""
        sid = f"v{self.pid}x{uuid.uuid4().hex[:16]}"
        sess = Session(sid, "", PlannerSlot(planner), route_m=route_m)
        (self.dir / "sessions" / sid).write_text(str(self.pid), "utf-8")
        self._remember(self._sessions, sid, sess, self.limits.max_sessions)  # type: ignore[arg-type]
        with self._lock:
            self.session_route_m += route_m
            while self.session_route_m > L.MAX_HELD_SESSION_ROUTE_M and len(self._sessions) > 1:
                old = next(iter(self._sessions))
                if old == sid:
                    break
                self._drop_session_locked(old)
        return sess

    def _drop_session_locked(self, sid: str) -> None:
        gone = self._sessions.pop(sid, None)
        if gone is not None:
            self.session_route_m -= gone.route_m
        (self.dir / "sessions" / sid).unlink(missing_ok=True)

    def session(self, sid: str) -> Session:
        with self._lock:
            s = self._sessions.get(sid)
            if s is not None:
                self._sessions.move_to_end(sid)  # least recently used go first
        if s is not None:
            return s
        try:
            owner = (self.dir / "sessions" / sid).read_text("utf-8")
        except OSError:
            raise NotFound("session", sid) from None
        if owner != str(self.pid):
            raise WrongWorker(f"session {sid!r} lives in worker process {owner}, this is "
                              f"{self.pid}: run the service with --workers 1 for sessions")
        raise NotFound("session", sid)  # evicted (max_sessions, MAX_HELD_SESSION_ROUTE_M)

    def drop_session(self, sid: str) -> None:
        self.session(sid)
        with self._lock:
            self._drop_session_locked(sid)

    @property
    def n_sessions(self) -> int:
        return len(self._sessions)

    @property
    def n_maps(self) -> int:
        return len(self._maps)

    @property
    def n_missions(self) -> int:
        return len(self._missions)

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
        """Queue a simulation for the worker's simulation threads (daemon threads: a run in
        progress does not hold up the process's exit)."""
        with self._lock:
            if self._sim_pool is None:  # the first one, or the first after close()
                self._sim_pool = _DaemonPool(self.limits.simulation_threads)
            self._sim_pool.submit(fn)

    def set_status(self, d: Path, status: str, **extra: Any) -> None:
        self._write(d / "status.json", {"status": status, **extra})

    def status(self, sim_id: str) -> dict[str, Any]:
        return self._status(self.sim_dir(sim_id))

    def status_of(self, d: Path) -> dict[str, Any]:
        """The status of the simulation in folder ``d`` (``{}`` while it cannot be read)."""
        return self._status(d)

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
    def _remember(self, table: OrderedDict, key: str, value: Any, cap: int,
                  weight: int | None = None) -> Any:
        """Keep ``value`` under ``key`` (the one already kept wins), evicting the least
        recently used past ``cap``; maps and missions (``weight`` given) also past
        ``limits.MAX_HELD_SOURCE_BYTES`` in total."""
        with self._lock:
            cur = table.get(key)
            if cur is not None:
                return cur
            table[key] = value
            while len(table) > cap:
                old = next(iter(table))
                if table is self._sessions:
                    self._drop_session_locked(old)
                else:
                    self._forget(table, old, table.pop(old))
            if weight is not None:
                hk = (self._kind(table), key)
                self._held[hk] = weight
                self.held_bytes += weight
                while self.held_bytes > L.MAX_HELD_SOURCE_BYTES and len(self._held) > 1:
                    kind, old = next(iter(self._held))
                    if (kind, old) == hk:
                        break
                    other = self._maps if kind == "map" else self._missions
                    self._forget(other, old, other.pop(old, None))
            return value

    def _kind(self, table: OrderedDict) -> str:
        return "map" if table is self._maps else "mission"

    def _forget(self, table: OrderedDict, key: str, slot: Any = None) -> None:
        """Drop the weight of an evicted map/mission (``slot``: the evicted one), and the
        routing module's cached lane graph of its network when nothing kept here uses that
        network any more (under ``self._lock``)."""
        w = self._held.pop((self._kind(table), key), None)
        if w is not None:
            self.held_bytes -= w
        net = getattr(getattr(slot, "planner", None), "network", None)
        if net is None:
            return
        for other in (*self._maps.values(), *self._missions.values()):
            if other.planner.network is net:
                return
        _drop_lane_graphs(net)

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

    def touch(self, table: OrderedDict, key: str) -> None:
        """Mark a kept map or mission as just used (under ``self._lock``)."""
        table.move_to_end(key)
        hk = (self._kind(table), key)
        if hk in self._held:
            self._held.move_to_end(hk)

    def close(self) -> None:
        with self._lock:
            pool, self._sim_pool = self._sim_pool, None
        if pool is not None:
            pool.shutdown()


def _drop_lane_graphs(net: Any) -> None:
    """Free the routing module's cached lane graphs of an evicted map at once (the cache is
    bounded anyway; the Planners still using a graph keep their own reference)."""
    from ssti_plan.routing.graph import drop_cached

    drop_cached(net)


class _DaemonPool:
    """``n`` daemon threads running queued jobs; ``shutdown`` drops the jobs not started."""

    def __init__(self, n: int) -> None:
        self._jobs: queue.SimpleQueue[Any] = queue.SimpleQueue()
        for i in range(n):
            threading.Thread(target=self._run, name=f"ssti-sim-{i}", daemon=True).start()

    def submit(self, fn: Any) -> None:
        self._jobs.put(fn)

    def _run(self) -> None:
        while (fn := self._jobs.get()) is not None:
            fn()  # a simulation reports its own failure in its status

    def shutdown(self) -> None:
        with contextlib.suppress(queue.Empty):
            while True:
                self._jobs.get_nowait()
        for _ in range(64):
            self._jobs.put(None)


def _map_weight(spec: dict[str, Any]) -> int:
    """A map's weight in the memory budget: its source size [bytes] (RNDF, OSM or XML)."""
    if spec.get("builtin") is not None:
        try:
            return len(builtin_text(spec["builtin"]).encode("utf-8"))
        except rndf.ParseError:
            return 0
    return len((spec.get("rndf") or spec.get("text") or "").encode("utf-8"))


def _check_extent(net: rndf.RoadNetwork, field: str = "rndf") -> None:
    """Refuse a map whose waypoints spread over more than ``limits.MAX_MAP_EXTENT_M``."""
    xs = [w.x_m for w in net.waypoints()]
    ys = [w.y_m for w in net.waypoints()]
    if not xs:
        return
    w, h = max(xs) - min(xs), max(ys) - min(ys)
    if not (w <= L.MAX_MAP_EXTENT_M and h <= L.MAX_MAP_EXTENT_M):
        raise PlannerError(f"the map spans {w:.0f} m x {h:.0f} m; at most "
                           f"{L.MAX_MAP_EXTENT_M:.0f} m each way (far outlying waypoints?)",
                           field)
