"""The service's ASGI layers, each a few lines of plain ASGI (no per-request objects), in the
order a request meets them:

* :class:`SecurityHeaders`: every answer carries a Content-Security-Policy (only this origin's
  scripts, styles and API; no framing), ``X-Content-Type-Options: nosniff``,
  ``X-Frame-Options: DENY`` and ``Referrer-Policy: no-referrer``; the API's answers but the
  robot's decision also ``Cache-Control: no-store`` (access keys, sessions, exports).
* :class:`HostCheck` (a server bound beyond loopback): a request whose Host header is not one
  of the server's names is refused (400).
* :class:`BodyLimit`: a body over the limit is refused (413) whether announced by
  Content-Length or not, and a body that is not JSON (its Content-Type) is refused (415)
  without being echoed back.
* :class:`DecisionCache`: a repeated ``POST /v1/decide`` body is answered from memory, and a new
  valid one is decided without the web framework's routing (an invalid one goes to the API).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable

from hrcopt.core.memo import BoundedCache

MAX_BODY_BYTES = 64 * 1024

CONTENT_SECURITY_POLICY = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; connect-src 'self'; "
                           "base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
SECURITY_HEADERS = [
    (b"content-security-policy", CONTENT_SECURITY_POLICY.encode()),
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
]


#: the answers of the participant's and the experimenter's API (access keys, sessions, exports):
#: never kept by a browser or a proxy
NO_STORE = [(b"cache-control", b"no-store")]


def secret(path: str) -> bool:
    """Whether the answer to ``path`` may hold what only its asker may see: every ``/v1/`` answer
    but the robot's decision (a pure function of its request)."""
    return path.startswith("/v1/") and path != "/v1/decide"


def error_response(status: int, message: str, headers: list[tuple[bytes, bytes]] = ()):  # noqa: ANN201 - an ASGI app
    """A plain ASGI answer ``{"detail": message}`` (for the layers below FastAPI)."""
    body = json.dumps({"detail": message}).encode()

    async def respond(scope, receive, send) -> None:  # noqa: ANN001
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), *headers]})
        await send({"type": "http.response.body", "body": body})

    return respond


async def read_body(receive, limit: int | None = None) -> bytes | None:  # noqa: ANN001 - ASGI receive
    """The whole request body (reading stops once past ``limit``); None if the client left."""
    body = bytearray()
    more = True
    while more:
        msg = await receive()
        if msg["type"] == "http.disconnect":
            return None
        body += msg.get("body", b"")
        more = msg.get("more_body", False)
        if limit is not None and len(body) > limit:
            break
    return bytes(body)


def replaying(body: bytes, receive):  # noqa: ANN001, ANN201 - ASGI receive
    """An ASGI receive that gives the already-read body once, then defers to ``receive``."""
    replayed = False

    async def replay():  # noqa: ANN202
        nonlocal replayed
        if not replayed:
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


class SecurityHeaders:
    """Add :data:`SECURITY_HEADERS` to every answer."""

    def __init__(self, app) -> None:  # noqa: ANN001 - an ASGI app
        self.app = app

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        extra = SECURITY_HEADERS + NO_STORE if secret(scope["path"]) else SECURITY_HEADERS

        async def with_headers(msg) -> None:  # noqa: ANN001
            if msg["type"] == "http.response.start":
                msg = {**msg, "headers": [*msg.get("headers", []), *extra]}
            await send(msg)

        await self.app(scope, receive, with_headers)


def _is_json(content_type: bytes) -> bool:
    media = content_type.split(b";", 1)[0].strip().lower()
    return media == b"application/json" or (media.startswith(b"application/") and media.endswith(b"+json"))


def host_name(header: bytes) -> str:
    """The name of a Host header without its port (``[::1]:8000`` -> ``::1``), lower case."""
    text = header.decode("latin-1").strip().lower()
    if text.startswith("["):
        return text[1:text.find("]")] if "]" in text else text
    return text.rsplit(":", 1)[0] if text.count(":") == 1 else text


class HostCheck:
    """Refuse a request whose Host header is not one of ``allowed`` (400, JSON): a server
    reachable beyond loopback answers only to its own names, so a page of another site cannot
    reach it through a name it controls (DNS rebinding)."""

    def __init__(self, app, allowed: Iterable[str]) -> None:  # noqa: ANN001 - an ASGI app
        self.app, self.allowed = app, frozenset(h.lower().strip("[]") for h in allowed)

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        if scope["type"] == "http":
            host = next((v for k, v in scope["headers"] if k == b"host"), b"")
            name = host_name(host)
            if name not in self.allowed:
                shown = name[:80] or "none"
                await error_response(400, f"Host header {shown!r} is not a name of this server; expected one of "
                                          f"{', '.join(sorted(self.allowed))} (hrcopt serve --allowed-host adds one)")(
                    scope, receive, send)
                return
        await self.app(scope, receive, send)


class BodyLimit:
    """Refuse bodies over ``limit`` bytes (413), whether announced by Content-Length or not,
    and bodies that are not JSON (415)."""

    def __init__(self, app, limit: int = MAX_BODY_BYTES) -> None:  # noqa: ANN001 - an ASGI app
        self.app, self.limit = app, limit
        self.too_large = error_response(413, f"request body too large: the limit is {limit} bytes")

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        content_type = b""
        for name, value in scope["headers"]:
            if name == b"content-length":
                try:
                    announced = int(value)
                except ValueError:
                    announced = 0
                if announced > self.limit:
                    await self.too_large(scope, receive, send)
                    return
            elif name == b"content-type":
                content_type = value
        if scope.get("method") not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        # Read the whole (small) body first: an oversized one never reaches the app.
        body = await read_body(receive, self.limit)
        if body is None:
            return
        if len(body) > self.limit:
            await self.too_large(scope, receive, send)
            return
        if body and not _is_json(content_type):
            shown = content_type.decode("latin-1")[:80] or "none"
            await error_response(415, f"the body must be JSON (Content-Type: application/json), got Content-Type {shown!r}")(
                scope, receive, send)
            return
        await self.app(scope, replaying(body, receive), send)


class DecisionCache:
    """``POST /v1/decide`` without routing: the decision is a pure function of the request
    body, so

    * a 200 answer is kept (bounded LRU, keyed by ``inputs()``, the content type and the exact
      body) and served again as it was. ``inputs()`` gives what the body's names stand for now
      (the service's: every registered task factory and metric set, the objects), so a name
      registered again is a new key and never gets the old answer. A robot controller sends a
      handful of distinct bodies (one task setting, three human actions), hence a hit nearly
      every time;
    * a body not seen before is given to ``answer`` (``body -> bytes | None``): the JSON
      document of the decision when the body is valid, None otherwise. Only when it gives None
      (or without ``answer``) does the request go through the API as usual, so that every error
      still gets the API's own message and status, and the valid ones skip the framework's
      routing, dependency solving and response building (the decision itself is computed as
      before; see :func:`hrcopt.service.app.create_app`)."""

    def __init__(self, app, path: str = "/v1/decide", size: int = 1024, max_key: int = 4096,  # noqa: ANN001
                 answer: Callable[[bytes], bytes | None] | None = None, inputs: Callable[[], tuple] = tuple) -> None:
        self.app, self.path, self.max_key, self.answer, self.inputs = app, path, max_key, answer, inputs
        self.cache = BoundedCache(size, lru=True)

    def _keep(self, key: tuple, headers: list, body: bytes) -> None:
        if len(key[2]) <= self.max_key:
            self.cache.put(key, (headers, body))

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        if scope["type"] != "http" or scope["path"] != self.path or scope["method"] != "POST":
            await self.app(scope, receive, send)
            return
        body = await read_body(receive)
        if body is None:
            return
        ctype = next((v for k, v in scope["headers"] if k == b"content-type"), b"")
        key = (self.inputs(), ctype, body)
        hit = self.cache.get(key)
        if hit is not None:
            await send({"type": "http.response.start", "status": 200, "headers": hit[0]})
            await send({"type": "http.response.body", "body": hit[1]})
            return
        document = None if self.answer is None else self.answer(body)
        if document is not None:
            headers = [(b"content-type", b"application/json"), (b"content-length", str(len(document)).encode())]
            self._keep(key, headers, document)
            await send({"type": "http.response.start", "status": 200, "headers": headers})
            await send({"type": "http.response.body", "body": document})
            return
        start: dict = {}
        chunks: list[bytes] = []

        async def capture(msg) -> None:  # noqa: ANN001
            if msg["type"] == "http.response.start":
                start.update(msg)
            elif msg["type"] == "http.response.body":
                chunks.append(msg.get("body", b""))
                if not msg.get("more_body") and start.get("status") == 200:
                    self._keep(key, list(start.get("headers", [])), b"".join(chunks))
            await send(msg)

        await self.app(scope, replaying(body, receive), capture)
