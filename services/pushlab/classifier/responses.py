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


async def method_not_allowed(request, exc) -> Response:
    """405 with an ``Allow`` header naming every published method of the path (Starlette's names
    only the first route that matched the path, e.g. POST of ``/v1/models`` but not its GET)."""
    from starlette.routing import compile_path

    methods: set[str] = set()
    for template, ops in request.app.openapi()["paths"].items():
        if compile_path(template)[0].match(request.url.path):
            methods |= {m.upper() for m in ops}
    response = json_response({"detail": "Method Not Allowed"}, 405)
    allow = ", ".join(sorted(methods)) or (getattr(exc, "headers", None) or {}).get("Allow", "")
    response.headers["Allow"] = allow
    return response
