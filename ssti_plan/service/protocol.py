"""uvicorn HTTP protocols whose own 400 answers (a request line or header the parser rejects,
before the application sees the request) carry the service's JSON error body instead of
uvicorn's plain text "Invalid HTTP request received.".

Run uvicorn with ``http=HTTP_PROTOCOL`` (an import string, so that ``--workers N`` worker
processes load it too)."""

from __future__ import annotations

import asyncio

from uvicorn.protocols.http.h11_impl import H11Protocol

from ssti_plan.service.limits import error_body

_MSG = "malformed HTTP request (request line, header or framing)"


def _bad_request_bytes(default_headers: list[tuple[bytes, bytes]]) -> bytes:
    body = error_body(["request"], _MSG, "bad_request")
    lines = [b"HTTP/1.1 400 Bad Request\r\n"]
    for name, value in default_headers:
        lines.append(name + b": " + value + b"\r\n")
    lines += [b"content-type: application/json\r\n",
              b"content-length: " + str(len(body)).encode("ascii") + b"\r\n",
              b"connection: close\r\n", b"\r\n", body]
    return b"".join(lines)


class JsonErrorH11Protocol(H11Protocol):
    """uvicorn's h11 protocol with the JSON 400."""

    def send_400_response(self, msg: str) -> None:
        self.transport.write(_bad_request_bytes(self.server_state.default_headers))
        self.transport.close()


JsonErrorProtocol: type[asyncio.Protocol]
try:
    from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
except ImportError:  # pragma: no cover - httptools is optional in uvicorn
    JsonErrorProtocol = JsonErrorH11Protocol
else:
    class JsonErrorHttpToolsProtocol(HttpToolsProtocol):
        """uvicorn's httptools protocol (its default when httptools is installed) with the
        JSON 400."""

        def send_400_response(self, msg: str) -> None:
            self.transport.write(_bad_request_bytes(self.server_state.default_headers))
            self.transport.close()

    JsonErrorProtocol = JsonErrorHttpToolsProtocol

HTTP_PROTOCOL = "ssti_plan.service.protocol:JsonErrorProtocol"
"""For ``uvicorn.run(..., http=HTTP_PROTOCOL)``."""
