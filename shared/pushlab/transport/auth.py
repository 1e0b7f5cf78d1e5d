"""Authenticated hot streams: the control lease's key, and HMAC-SHA256 seals on ``state`` / ``command``.

A sealed message is the JSON object exactly as encoded, with one last member appended:
``{...,"mac":"<64 hex>"}``. The MAC is HMAC-SHA256 under the lease's key over the bytes of the
object *without* that member (``{...}``): those bytes carry ``robot``, ``episode``, ``segment``,
``seq`` and ``lease``, so a seal binds a command to its tick and its lease. Checking a seal costs
one HMAC over the payload (10-16 µs for 1.7 kB on the lab's 2 shared vCPUs, where one SHA-256
of it is 6 µs) and happens before any JSON is parsed; any client can check one with ``hmac``
and ``hashlib`` alone.

A controller instance proves who it is with a secret: its public ``instance`` id (the chunk of
its liveliness token) is the start of ``sha256(secret)``, and only the holder of that secret can
ask the sim for the lease's key (see ``pushlab/<robot>/lease`` in docs/zenoh.md).
"""

from __future__ import annotations

import hashlib
import hmac
import secrets

MAC_FIELD = "mac"
KEY_BYTES = 32
INSTANCE_HEX = 16  # hex digits of an instance id
SECRET_HEX = 32
_HEAD = b',"' + MAC_FIELD.encode() + b'":"'
_TAIL = b'"}'
_HEX = 64
_SEALED_EXTRA = len(_HEAD) + _HEX + len(_TAIL)


def new_key() -> bytes:
    """A fresh random lease key."""
    return secrets.token_bytes(KEY_BYTES)


def instance_of(secret: str) -> str:
    """The public instance id of a controller's ``secret``."""
    return hashlib.sha256(secret.encode()).hexdigest()[:INSTANCE_HEX]


def new_identity() -> tuple[str, str]:
    """``(instance, secret)`` of a new controller instance."""
    secret = secrets.token_hex(SECRET_HEX // 2)
    return instance_of(secret), secret


def proves(instance: str, secret: object) -> bool:
    """Whether ``secret`` is the secret of ``instance``."""
    return (type(secret) is str and len(secret) == SECRET_HEX
            and hmac.compare_digest(instance_of(secret), instance))


def mac(key: bytes, body: bytes) -> str:
    """HMAC-SHA256 of ``body`` under ``key``, hex (the one-shot C path of ``hmac.digest``)."""
    return hmac.digest(key, body, "sha256").hex()


def seal(key: bytes, body: bytes) -> bytes:
    """``body`` (a JSON object's bytes) with its ``mac`` member appended."""
    if not body.endswith(b"}") or len(body) < 3:
        raise ValueError("seal: body must be a non-empty JSON object")
    return body[:-1] + _HEAD + mac(key, body).encode() + _TAIL


def unseal(key: bytes | None, payload: bytes) -> bytes | None:
    """The JSON object's bytes without its ``mac`` if the seal is valid under ``key``, else None."""
    if key is None or len(payload) < _SEALED_EXTRA + 2:
        return None
    cut = len(payload) - _SEALED_EXTRA
    if payload[cut:cut + len(_HEAD)] != _HEAD or not payload.endswith(_TAIL):
        return None
    body = payload[:cut] + b"}"
    tag = payload[cut + len(_HEAD):-len(_TAIL)]
    if not hmac.compare_digest(mac(key, body).encode(), tag):
        return None
    return body
