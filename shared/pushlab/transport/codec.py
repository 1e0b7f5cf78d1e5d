"""JSON for the service edges: orjson (fast), with the standard library as the fallback that
reads the non-standard ``NaN`` / ``Infinity`` literals so that the reply can name them."""

from __future__ import annotations

import json
from typing import Any

import orjson


def loads(data: bytes | str) -> Any:
    """Parse a body; raises ValueError when it is not JSON at all."""
    try:
        return orjson.loads(data)
    except orjson.JSONDecodeError:
        return json.loads(data)  # NaN / Infinity literals: parsed, then rejected by validation


def dumps(obj: Any) -> bytes:
    return orjson.dumps(obj)
