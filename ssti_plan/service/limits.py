"""Request limits: what one request may ask of a worker and what a worker keeps.

* the body size cap (an ASGI middleware answering 413 with the JSON error);
* caps on the size of what a request may upload or ask for (the constants below, enforced by
  the request models with 422 naming the field, or by the handlers after parsing);
* the per-worker memory budget of kept maps and missions (:data:`MAX_HELD_SOURCE_BYTES`,
  least recently used evicted; see ``sessions.Store``);
* the maneuver solver gate: requests queue on the event loop (no thread is held while
  waiting), one solve runs at a time per worker, a request whose client has gone before its
  turn is not solved, and the wall-time limit (503) counts the solve, not the wait for the
  solver or its build.

Every CPU-bound handler body runs in a worker thread (``asyncio.to_thread``), so that
``GET /api/health`` and light requests are answered while a heavy one computes.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import threading
import traceback
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

T = TypeVar("T")
log = logging.getLogger("ssti_plan.service")

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]

# ---- what one request may upload or ask for ---------------------------------------------
MAX_RNDF_CHARS = 1_000_000
"""RNDF text of one uploaded map [characters] (the DARPA UCFE map is 57 kB)."""
MAX_MAP_DOCUMENT_CHARS = 3_000_000
"""A Lanelet2 OSM or CommonRoad XML document of one uploaded map [characters] (XML is verbose:
Lanelet2's ``mapping_example.osm`` is 595 kB for 388 lanes, CommonRoad's ARG_Carcarana 792 kB;
the request body cap ``service.max_body_bytes``, 4 MB by default, applies first)."""
MAX_MDF_CHARS = 200_000
"""MDF text of one uploaded mission [characters]."""
MAX_SCENARIO_CHARS = 200_000
"""Scenario YAML/JSON text of one simulation [characters]."""
MAX_CHECKPOINTS = 2_000
"""Checkpoints of one mission (a list or an MDF): a mission route costs one search per leg."""
MAX_EXCLUDE = 1_000
"""Excluded waypoints or lane stretches of one route query."""
MAX_OBJECTS = 1_000
"""Objects of one session step."""
MAX_MAP_EXTENT_M = 50_000.0
"""Width and height of an uploaded map's waypoint bounding box [m]: the drive geometry is
sampled along the lanes, so a map with far outliers would make every session on it huge."""
MAX_SESSION_ROUTE_M = 100_000.0
"""Route length of one vehicle session [m] (its drive plan is sampled along the route)."""
MAX_SNAP_M = 25.0
"""How far a drive's start or goal point may be from the waypoint it snaps to [m]: farther
is off the map (422 naming the field)."""
MAX_DRIVE_ROUTE_M = 20_000.0
"""Route length of one drive (``POST /api/maps/{id}/drives``) [m]."""
MAX_DRIVE_TIME_S = 3_600.0
"""Simulated time limit of one drive [s] (the default: twice the route's travel time and a
minute, at most this)."""
MAX_REPLAY_FRAMES = 2_000
"""Frames of a finished simulation's replay (evenly spaced in its recorded trace)."""

# ---- what one worker keeps ---------------------------------------------------------------
MAX_HELD_SOURCE_BYTES = 8_000_000
"""Summed RNDF/MDF source sizes of the maps and missions one worker keeps parsed [bytes]
(with ``service.max_maps`` as the count cap); the least recently used are evicted and
re-parsed from the state directory when asked for again. A parsed map and its lane graph
take about 30 to 50 times its source size (docs/api.md)."""

MAX_HELD_SESSION_ROUTE_M = 2_000_000.0
"""Summed route lengths of the vehicle sessions one worker keeps [m] (with
``service.max_sessions`` as the count cap); the least recently used (stepped) are evicted. A
session holds about 0.2 MB per km of route (its drive plan)."""

# ---- the maneuver solver -----------------------------------------------------------------
SOLVER_WAIT_FACTOR = 6.0
SOLVER_MIN_WAIT_S = 30.0
"""A maneuver request waits for its turn at the solver (other requests, the start-up build)
at most ``max(SOLVER_MIN_WAIT_S, SOLVER_WAIT_FACTOR * service.solver_time_limit_s)`` before
a 503."""


class SolverTimeout(Exception):
    """A solver ran past the per-request limit, or the request waited too long for its turn;
    the answer is 503 naming the limit."""

    def __init__(self, limit_s: float, what: str, waiting: bool = False) -> None:
        if waiting:
            msg = (f"{what}: waited {limit_s:g} s for the solver (busy; the wait is bounded "
                   f"by max({SOLVER_MIN_WAIT_S:g} s, {SOLVER_WAIT_FACTOR:g} x "
                   "service.solver_time_limit_s))")
        else:
            msg = (f"{what}: solver time limit of {limit_s:g} s exceeded "
                   "(service.solver_time_limit_s)")
        super().__init__(msg)
        self.limit_s = limit_s


class ClientGone(Exception):
    """The client disconnected before its solve started: the solve is skipped."""


def error_body(status_loc: list[str | int], msg: str, typ: str) -> bytes:
    """The JSON error body (``{"detail": [{"loc", "msg", "type"}]}``) as bytes."""
    return json.dumps({"detail": [{"loc": status_loc, "msg": msg, "type": typ}]}).encode()


async def _reject(send: Send, status: int, msg: str, loc: str) -> None:
    body = error_body([loc], msg, "body_too_large")
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})


class BodySizeLimit:
    """ASGI middleware: a request body larger than ``max_bytes`` gets 413 before any handler
    sees it (by its Content-Length, or by counting a chunked body as it streams)."""

    def __init__(self, app: Callable[..., Awaitable[None]], max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        msg = f"request body larger than {self.max_bytes} bytes (service.max_body_bytes)"
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    n = int(v)
                except ValueError:
                    n = -1
                if n > self.max_bytes:
                    await _reject(send, 413, msg, "body")
                    return
        seen = 0
        rejected = False

        async def guarded_send(message: dict[str, Any]) -> None:
            if not rejected:  # after a 413 the app's own answer is dropped
                await send(message)

        async def counting_receive() -> dict[str, Any]:
            nonlocal seen, rejected
            if rejected:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    rejected = True
                    await _reject(send, 413, msg, "body")
                    return {"type": "http.disconnect"}
            return message

        await self.app(scope, counting_receive, guarded_send)


async def run_limited(fn: Callable[[], T], limit_s: float, what: str) -> T:
    """Run blocking ``fn`` in a worker thread; raise :class:`SolverTimeout` after ``limit_s``.

    The solver thread cannot be killed: it finishes in the background, and the client already
    has its 503.
    """
    try:
        return await asyncio.wait_for(asyncio.to_thread(fn), timeout=limit_s)
    except TimeoutError:
        raise SolverTimeout(limit_s, what) from None


async def _watch_disconnect(receive: Receive, gone: asyncio.Event) -> None:
    """Set ``gone`` when the client disconnects (the request body is already read, so the
    next ASGI message is the disconnect)."""
    while True:
        message = await receive()
        if message.get("type") == "http.disconnect":
            gone.set()
            return


class SolverWarmup:
    """Build a worker's solvers once, in a thread, holding the maneuver ``lock``.

    :meth:`start` is called by the app's start-up and again by every maneuver request (it
    does nothing after the first call), so the build runs first even where the app's lifespan
    never ran (a ``TestClient`` used without ``with``): the calling thread takes the lock
    before it returns when the lock is free, so no solve can slip in before the build, and
    the solve's time limit never counts the build. ``done`` is set when the build has ended
    (a failed build is logged and costs the first request the build instead).
    """

    def __init__(self, lock: threading.Lock, build: Callable[[], None]) -> None:
        self.lock = lock
        self.build = build
        self.done = threading.Event()
        self._guard = threading.Lock()
        self._started = False

    def start(self) -> None:
        with self._guard:
            if self._started:
                return
            self._started = True
        held = self.lock.acquire(blocking=False)  # handed to the build thread, which frees it
        threading.Thread(target=self._run, args=(held,), name="ssti-warm", daemon=True).start()

    def _run(self, held: bool) -> None:
        try:
            if not held:
                self.lock.acquire()
            try:
                self.build()
            finally:
                self.lock.release()
        except Exception:  # a failed warm-up only costs the first request the build
            log.error("solver warm-up failed: %s", traceback.format_exc())
        finally:
            self.done.set()


class SolverGate:
    """One worker's maneuver solvers: shared, built once, one solve at a time.

    Requests queue on the event loop (an ``asyncio.Lock``), so a waiting request holds no
    thread. The solve runs in a thread under ``lock`` (a ``threading.Lock`` also held by the
    start-up build and by a timed-out solve still finishing). A request whose client
    disconnects, or whose wait ran out, before its solve starts is not solved. The time limit
    starts when the solve starts: neither the wait nor the solver build counts.

    ``solved`` and ``skipped`` count solves run and skipped (for tests and health).
    """

    def __init__(self, lock: threading.Lock, limit_s: float,
                 warmup: SolverWarmup | None = None) -> None:
        self.lock = lock
        self.limit_s = limit_s
        self.warmup = warmup
        self.wait_s = max(SOLVER_MIN_WAIT_S, SOLVER_WAIT_FACTOR * limit_s)
        self.solved = 0
        self.skipped = 0
        self._queue: asyncio.Lock | None = None

    async def run(self, fn: Callable[[], T], what: str, receive: Receive | None = None) -> T:
        if self.warmup is not None:  # the build first (a no-op once started)
            self.warmup.start()
        loop = asyncio.get_running_loop()
        if self._queue is None:
            self._queue = asyncio.Lock()
        gone = asyncio.Event()
        watcher = (asyncio.ensure_future(_watch_disconnect(receive, gone))
                   if receive is not None else None)
        gone_wait = asyncio.ensure_future(gone.wait())
        deadline = loop.time() + self.wait_s
        cancel = threading.Event()
        started = asyncio.Event()
        try:
            turn = asyncio.ensure_future(self._queue.acquire())
            await asyncio.wait({turn, gone_wait}, timeout=max(0.0, deadline - loop.time()),
                               return_when=asyncio.FIRST_COMPLETED)
            if not turn.done() or gone.is_set():
                turn.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await turn
                if turn.done() and not turn.cancelled():
                    self._queue.release()
                self.skipped += 1
                if gone.is_set():
                    raise ClientGone(what)
                raise SolverTimeout(self.wait_s, what, waiting=True)
            try:
                return await self._solve(fn, what, loop, deadline, cancel, started, gone_wait)
            finally:
                self._queue.release()
        finally:
            gone_wait.cancel()
            if watcher is not None:
                watcher.cancel()

    async def _solve(self, fn: Callable[[], T], what: str, loop: asyncio.AbstractEventLoop,
                     deadline: float, cancel: threading.Event, started: asyncio.Event,
                     gone_wait: asyncio.Future) -> T:
        def body() -> tuple[bool, Any]:
            with self.lock:  # the start-up build or a timed-out solve may still hold it
                if cancel.is_set():
                    return False, None
                loop.call_soon_threadsafe(started.set)
                return True, fn()

        job = asyncio.ensure_future(asyncio.to_thread(body))
        start_wait = asyncio.ensure_future(started.wait())
        try:
            await asyncio.wait({job, start_wait, gone_wait},
                               timeout=max(0.0, deadline - loop.time()),
                               return_when=asyncio.FIRST_COMPLETED)
            if not started.is_set() and not job.done():
                cancel.set()  # checked by the thread once it has the lock: not solved
                self.skipped += 1
                if gone_wait.done():
                    raise ClientGone(what)
                raise SolverTimeout(self.wait_s, what, waiting=True)
            done, _ = await asyncio.wait({job}, timeout=self.limit_s)
            if not done:
                raise SolverTimeout(self.limit_s, what)
            ran, value = job.result()
            if not ran:  # pragma: no cover - cancel is only set above
                self.skipped += 1
                raise ClientGone(what)
            self.solved += 1
            return value
        finally:
            start_wait.cancel()
