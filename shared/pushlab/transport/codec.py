"""The one JSON codec of pushlab's edges (Zenoh payloads, the classifier's HTTP bodies).

Floats are written in their shortest round-trip form (orjson's, or Python's repr when orjson is
not importable: the same numbers), so a float64 decoded on the other side is bit-identical to
the one sent. Non-finite floats have no JSON equivalent and are written as ``null``. Reading
falls back to the standard library, which also parses the non-standard ``NaN`` / ``Infinity``
literals, so that a validator downstream can name the offending field instead of "not JSON".
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

try:  # a declared dependency; the standard library path is the reference and stays tested
    import orjson as _orjson

    _ORJSON_OPTS = _orjson.OPT_SERIALIZE_NUMPY
except ImportError:  # pragma: no cover - depends on the environment
    _orjson = None
    _ORJSON_OPTS = 0


def _default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, tuple | set):
        return list(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _finite(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v) for v in o]
    if isinstance(o, np.ndarray):
        return _finite(o.tolist())
    if isinstance(o, np.generic):
        return _finite(o.item())
    return o


def dumps(obj: Any) -> bytes:
    """Strict, compact JSON bytes; NaN / inf become ``null``; numpy arrays and scalars are accepted."""
    if _orjson is not None:
        try:
            return _orjson.dumps(obj, default=_default, option=_ORJSON_OPTS)
        except TypeError:  # e.g. an int beyond 64 bits: let the standard library say it
            pass
    try:
        return json.dumps(obj, separators=(",", ":"), allow_nan=False, default=_default).encode()
    except ValueError:
        return json.dumps(_finite(obj), separators=(",", ":"), allow_nan=False, default=_default).encode()


def as_bytes(payload: Any) -> bytes:
    """The bytes of a payload given as bytes, str, ``zenoh.ZBytes`` (``to_bytes()``) or None."""
    if payload is None:
        return b""
    if isinstance(payload, bytes | bytearray | memoryview):
        return bytes(payload)
    if isinstance(payload, str):
        return payload.encode()
    to_bytes = getattr(payload, "to_bytes", None)
    if to_bytes is not None:
        return to_bytes()
    raise TypeError(f"unsupported payload type {type(payload).__name__}")


def loads(data: Any) -> Any:
    """Parse JSON from bytes / str / ZBytes; raise ``ValueError`` when it is not JSON at all."""
    raw = as_bytes(data)
    if _orjson is not None:
        try:
            return _orjson.loads(raw)
        except _orjson.JSONDecodeError:
            pass  # NaN / Infinity literals, or not JSON: the standard library decides
    return json.loads(raw)  # JSONDecodeError and UnicodeDecodeError are ValueErrors
