"""The service's HTTP protocol: uvicorn's httptools protocol, with each answer written to the
socket in one system call.

uvicorn writes an answer's status line and headers when the application sends
``http.response.start``, then its body when it sends ``http.response.body``: two ``write``
calls on the transport, and uvloop's transport makes each one a ``write(2)`` at once. On
loopback every ``write(2)`` also runs the receiver's side of TCP, so the two cost the server
(and wake the client) twice for a few hundred bytes. :class:`CoalescingTransport` gathers the
writes of one pass of the event loop and gives them to the socket in one ``writev(2)``
(``writelines``) at the end of it; :class:`CoalescingHttpToolsProtocol` is uvicorn's protocol
on that transport (``uvicorn.Config(http=...)``).

uvicorn's own answer to a request it cannot parse (400) is JSON with the security headers
here, as every other answer of the service (without httptools and uvloop, uvicorn's h11
protocol serves, and that answer is its plain text). Nothing else changes: the bytes, their
order and flow control are the transport's own (a write that fills the socket's buffer pauses the protocol as before, one pass later at most),
and closing the transport writes what was gathered first.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from hrcopt.service.asgi import SECURITY_HEADERS


class CoalescingTransport:
    """An ``asyncio.Transport`` façade over ``transport`` whose :meth:`write` gathers the data
    of one event-loop pass and writes it with one ``writelines`` call (``writev(2)``) once
    the pass is over. Every other attribute is the transport's."""

    __slots__ = ("_transport", "_loop", "_pending")

    def __init__(self, transport: asyncio.Transport, loop: asyncio.AbstractEventLoop) -> None:
        self._transport = transport
        self._loop = loop
        self._pending: list[bytes] | None = None

    def write(self, data: bytes) -> None:
        if self._pending is None:
            self._pending = [data]
            self._loop.call_soon(self._flush)
        else:
            self._pending.append(data)

    def writelines(self, data: Any) -> None:
        for chunk in data:
            self.write(chunk)

    def _flush(self) -> None:
        pending, self._pending = self._pending, None
        if pending and not self._transport.is_closing():
            self._transport.writelines(pending)

    def close(self) -> None:
        self._flush()
        self._transport.close()

    def write_eof(self) -> None:
        self._flush()
        self._transport.write_eof()

    def get_write_buffer_size(self) -> int:
        return self._transport.get_write_buffer_size() + sum(map(len, self._pending or ()))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._transport, name)


class CoalescingHttpToolsProtocol(HttpToolsProtocol):
    """uvicorn's httptools HTTP/1.1 protocol writing through a :class:`CoalescingTransport`:
    an answer's head and body leave in one system call."""

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(CoalescingTransport(transport, self.loop))  # type: ignore[arg-type]

    def send_400_response(self, msg: str) -> None:
        """A request uvicorn cannot parse (bad HTTP, an invalid header) is answered as the
        service answers every error: JSON ``{"detail": ...}`` with the security headers, not
        uvicorn's plain text."""
        body = json.dumps({"detail": f"malformed HTTP request: {msg}"}).encode()
        head = [b"HTTP/1.1 400 Bad Request\r\n"]
        for name, value in [*self.server_state.default_headers, (b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()), (b"connection", b"close"), *SECURITY_HEADERS]:
            head.extend([name, b": ", value, b"\r\n"])
        self.transport.write(b"".join([*head, b"\r\n", body]))
        self.transport.close()
