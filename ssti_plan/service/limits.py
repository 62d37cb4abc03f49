"""Request limits: the body size cap (an ASGI middleware answering 413) and the per-request
solver wall-time limit (answering 503)."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

T = TypeVar("T")

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]


class SolverTimeout(Exception):
    """A solver ran past the per-request limit; the answer is 503 naming the limit."""

    def __init__(self, limit_s: float, what: str) -> None:
        super().__init__(f"{what}: solver time limit of {limit_s:g} s exceeded "
                         "(service.solver_time_limit_s)")
        self.limit_s = limit_s


async def _reject(send: Send, status: int, msg: str, loc: str) -> None:
    body = json.dumps({"detail": [{"loc": [loc], "msg": msg, "type": "body_too_large"}]}).encode()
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

    The solver thread cannot be killed: it finishes in the background (holding its solver's
    lock), and the client already has its 503.
    """
    try:
        return await asyncio.wait_for(asyncio.to_thread(fn), timeout=limit_s)
    except TimeoutError:
        raise SolverTimeout(limit_s, what) from None
