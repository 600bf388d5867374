"""The service's HTTP protocol writes each answer in one system call: the writes of one event
loop pass reach the socket as one ``writelines``, in order; closing writes what is pending
first; and over a real socket uvicorn's answers (keep-alive, HEAD, ``Connection: close``,
a large body) are byte for byte what they were."""

from __future__ import annotations

import asyncio
import socket

import pytest
import uvicorn
import uvloop

from hrcopt.service.transport import CoalescingHttpToolsProtocol, CoalescingTransport


class Recorder:
    """A transport that records what it is asked to do."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, object]] = []
        self.closing = False

    def write(self, data: bytes) -> None:
        self.calls.append(("write", data))

    def writelines(self, data) -> None:  # noqa: ANN001
        self.calls.append(("writelines", list(data)))

    def close(self) -> None:
        self.closing = True
        self.calls.append(("close", None))

    def is_closing(self) -> bool:
        return self.closing

    def get_write_buffer_size(self) -> int:
        return 7

    def get_extra_info(self, name: str, default=None):  # noqa: ANN001, ANN201
        return ("127.0.0.1", 1) if name == "peername" else default


def test_the_writes_of_one_pass_leave_in_one_call_in_order():
    async def main() -> list:
        real = Recorder()
        t = CoalescingTransport(real, asyncio.get_running_loop())
        t.write(b"HTTP/1.1 200 OK\r\n\r\n")
        t.write(b"body")
        t.writelines([b"-", b"more"])
        assert real.calls == []  # nothing before the pass is over
        assert t.get_write_buffer_size() == 7 + 19 + 4 + 5
        await asyncio.sleep(0)
        t.write(b"next")
        await asyncio.sleep(0)
        assert t.get_extra_info("peername") == ("127.0.0.1", 1)  # the rest is the transport's
        return real.calls

    assert asyncio.run(main()) == [("writelines", [b"HTTP/1.1 200 OK\r\n\r\n", b"body", b"-", b"more"]),
                                   ("writelines", [b"next"])]


def test_closing_writes_what_is_pending_first_and_nothing_is_written_after():
    async def main() -> list:
        real = Recorder()
        t = CoalescingTransport(real, asyncio.get_running_loop())
        t.write(b"last answer")
        t.close()
        t.write(b"after close")  # a write on a closing transport is dropped, as asyncio's are
        await asyncio.sleep(0)
        return real.calls

    assert asyncio.run(main()) == [("writelines", [b"last answer"]), ("close", None)]


async def _app(scope, receive, send) -> None:  # noqa: ANN001 - a plain ASGI app
    if scope["type"] != "http":
        return
    await receive()
    body = b"x" * (300_000 if scope["path"] == "/large" else 11)
    await send({"type": "http.response.start", "status": 200,
                "headers": [(b"content-type", b"text/plain"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


async def _exchange(protocol: type, requests: list[bytes]) -> tuple[bytes, list[int]]:
    """Everything a uvicorn server with ``protocol`` answers to ``requests`` sent one after the
    other on one connection (the last one closes it), and the number of calls that wrote to
    the socket for each connection."""
    written: list[int] = []

    class Counted(protocol):
        def connection_made(self, transport) -> None:  # noqa: ANN001
            original_write, original_writelines = transport.write, transport.writelines
            written.append(0)

            class Counting:
                def write(self, data: bytes) -> None:
                    written[-1] += 1
                    original_write(data)

                def writelines(self, data) -> None:  # noqa: ANN001
                    written[-1] += 1
                    original_writelines(data)

                def __getattr__(self, name: str):  # noqa: ANN204
                    return getattr(transport, name)

            super().connection_made(Counting())

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(_app, http=Counted, loop="none", log_level="warning", lifespan="off",
                                           date_header=False))
    serving = asyncio.create_task(server.serve(sockets=[sock]))
    while not server.started:
        await asyncio.sleep(0.01)
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    received = bytearray()
    for request in requests:
        writer.write(request)
        head = await reader.readuntil(b"\r\n\r\n")
        received += head
        length = int(next(line for line in head.split(b"\r\n") if line.startswith(b"content-length:")).split(b":")[1])
        received += b"" if request.startswith(b"HEAD") else await reader.readexactly(length)
        received += b"|"
    assert await reader.read() == b""  # the server closed the connection after the last answer
    writer.close()
    server.should_exit = True
    await serving
    return bytes(received), written


REQUESTS = [b"GET /a HTTP/1.1\r\nHost: x\r\n\r\n", b"HEAD /a HTTP/1.1\r\nHost: x\r\n\r\n",
            b"GET /large HTTP/1.1\r\nHost: x\r\n\r\n", b"GET /a HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"]


@pytest.mark.parametrize("run", [asyncio.run, uvloop.run], ids=["asyncio", "uvloop"])
def test_a_real_server_answers_as_uvicorn_does_with_one_write_an_answer(run):
    from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

    ours, our_writes = run(_exchange(CoalescingHttpToolsProtocol, REQUESTS))
    theirs, their_writes = run(_exchange(HttpToolsProtocol, REQUESTS))
    assert ours == theirs
    assert ours.count(b"HTTP/1.1 200 OK") == 4 and ours.endswith(b"x" * 11 + b"|")
    assert b"connection: close" in ours.split(b"|")[3]
    assert our_writes == [4]  # one call an answer: head and body together
    assert their_writes == [7]  # uvicorn's own: each head, then each body (a HEAD answer has none)
