"""Request limits: a pure ASGI middleware that answers 413 past a body size limit, and the JSON
nesting depth of a body (checked on the bytes, before any parser recurses into it)."""

from __future__ import annotations

import json
import re

import numpy as np

DEFAULT_MAX_BODY = 16 * 1024 * 1024
#: Deepest nesting of objects and arrays a request may have (an episode row is 3 deep).
MAX_JSON_DEPTH = 64
_STRUCTURE = b'"[]{}'
_OTHER_BYTES = bytes(b for b in range(256) if b not in _STRUCTURE)
_ESCAPE = re.compile(rb"\\.", re.S)


def json_depth(raw: bytes) -> int:
    """The nesting depth of the JSON text ``raw`` (brackets inside strings do not count; for text
    that is not JSON the number is meaningless, and the parser refuses it anyway). About 0.3 ms
    per 640 kB: only the quote and bracket bytes are looked at."""
    if b"\\" in raw:
        raw = _ESCAPE.sub(b"", raw)  # an escaped quote is not a string's end
    c = np.frombuffer(raw.translate(None, _OTHER_BYTES), dtype=np.uint8)
    if not len(c):
        return 0
    quote = c == 34
    inside = ((np.cumsum(quote) - quote) & 1).astype(bool) | quote
    step = np.where(inside, 0, np.where((c == 91) | (c == 123), 1, np.where((c == 93) | (c == 125), -1, 0)))
    return int(max(0, np.cumsum(step).max()))


class _TooLarge(Exception):
    pass


class BodyLimit:
    def __init__(self, app, max_body: int = DEFAULT_MAX_BODY):
        self.app = app
        self.max_body = int(max_body)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    if int(v) > self.max_body:
                        return await self._reject(send)
                except ValueError:
                    pass
                break
        seen = 0
        started = False

        async def counted():
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.max_body:
                    raise _TooLarge
            return msg

        async def tracked_send(msg):
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, counted, tracked_send)
        except _TooLarge:
            if not started:
                await self._reject(send)

    async def _reject(self, send) -> None:
        body = json.dumps({"detail": f"request body larger than {self.max_body} bytes"}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


async def _reply(send, status: int, detail: str) -> None:
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json")]})
    await send({"type": "http.response.body", "body": json.dumps({"detail": detail}).encode()})


class JsonDepthLimit:
    """Pure ASGI middleware: a request body nested deeper than ``max_depth`` gets 422 before any
    route parses it (the standard library's parser recurses, and fails past about 1,000 levels).
    It reads the whole body first, so it must sit inside :class:`BodyLimit`."""

    def __init__(self, app, max_depth: int = MAX_JSON_DEPTH):
        self.app = app
        self.max_depth = int(max_depth)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] not in ("POST", "PUT", "PATCH"):
            return await self.app(scope, receive, send)
        chunks: list[bytes] = []
        while True:
            msg = await receive()
            if msg["type"] != "http.request":  # the client went away: let the route see it
                return await self.app(scope, _replay([], msg, receive), send)
            chunks.append(msg.get("body", b""))
            if not msg.get("more_body", False):
                break
        body = b"".join(chunks)
        if body and json_depth(body) > self.max_depth:
            return await _reply(send, 422, f"the JSON body is nested deeper than {self.max_depth} levels")
        first = {"type": "http.request", "body": body, "more_body": False}
        await self.app(scope, _replay([first], None, receive), send)


def _replay(messages: list[dict], then: dict | None, receive):
    queue = list(messages) + ([then] if then is not None else [])

    async def replayed():
        return queue.pop(0) if queue else await receive()

    return replayed


def add_limits(app, settings, metrics) -> None:
    """The service's request middleware, outermost last: the request counter sees every answer,
    the size limit bounds what the depth limit buffers."""
    from pushlab.classifier.metrics import RequestCounter

    app.add_middleware(JsonDepthLimit, max_depth=settings.max_json_depth)
    app.add_middleware(BodyLimit, max_body=settings.max_body)
    app.add_middleware(RequestCounter, metrics=metrics)
