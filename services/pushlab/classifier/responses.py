"""JSON responses written with the service codec (orjson)."""

from __future__ import annotations

from typing import Any

from fastapi.responses import Response

from pushlab.transport import codec


def json_response(obj: Any, status: int = 200) -> Response:
    return Response(codec.dumps(obj), status_code=status, media_type="application/json")
