"""JSON responses written with the service codec (orjson)."""

from __future__ import annotations

from typing import Any

from fastapi.responses import Response

from pushlab.transport import codec


def json_response(obj: Any, status: int = 200) -> Response:
    return Response(codec.dumps(obj), status_code=status, media_type="application/json")


async def validation_error(request, exc) -> Response:
    """A request validation error as ``{"detail": reason}``: the one error shape of the API."""
    parts = []
    for e in exc.errors():
        loc = ".".join(str(x) for x in e.get("loc", ()))
        parts.append(f"{loc}: {e.get('msg', 'invalid')}" if loc else str(e.get("msg", "invalid")))
    return json_response({"detail": "; ".join(parts) or "invalid request"}, 422)
