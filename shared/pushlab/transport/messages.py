"""Payloads of every pushlab Zenoh stream: schema-versioned JSON objects.

Every message is one JSON object (Zenoh encoding ``application/json``) whose ``schema`` field
names its kind and version, e.g. ``"pushlab.state/1"``; any client decodes it with a JSON
parser. Floats are written in their shortest round-trip form (Python's repr, or orjson's when
orjson is installed: the same numbers, about 30x faster), so a ``RobotState`` or
``JointCommand`` decoded on the other side is bit-identical to the one sent. Non-finite floats
(no JSON equivalent) become ``null``.

High-rate messages (state, command) are plain dicts checked by a small field table (fast);
control-verb requests are pydantic models so that a bad request gets a precise reason.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass
from dataclasses import fields as dataclass_fields
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from pushlab.config import CONTROL_HZ, GAIT_NAMES, PHYSICS_HZ, PUSH_LEVEL_NAMES
from pushlab.robot import JOINT_NAMES, NUM_JOINTS
from pushlab.state import JointCommand, RobotState

try:  # optional fast codec; the standard library gives the same messages
    import orjson as _orjson

    _ORJSON_OPTS = _orjson.OPT_SERIALIZE_NUMPY
except ImportError:  # pragma: no cover - depends on the environment
    _orjson = None
    _ORJSON_OPTS = 0

VERSION = 1
ENCODING = "application/json"
KINDS: tuple[str, ...] = (
    "state", "command", "joints", "zmp", "push", "strategy", "episode", "status", "bodies",
    "model", "reply", "prediction",
)
SCHEMAS: dict[str, str] = {k: f"pushlab.{k}/{VERSION}" for k in KINDS}
CLOCKS: tuple[str, ...] = ("lockstep", "realtime")


class DecodeError(ValueError):
    """A payload that is not a valid pushlab message; ``reason`` is a short counter label."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


# ----------------------------------------------------------------------------- encoding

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


def dumps(obj: dict) -> bytes:
    """Strict JSON bytes; NaN / inf become ``null``. Uses orjson when it is installed (the same
    JSON, shortest round-trip floats too, about 30x faster), else the standard library."""
    if _orjson is not None:
        try:
            return _orjson.dumps(obj, default=_default, option=_ORJSON_OPTS)
        except TypeError:  # e.g. an int beyond 64 bits: let the standard library say it
            pass
    try:
        return json.dumps(obj, separators=(",", ":"), allow_nan=False, default=_default).encode()
    except ValueError:
        return json.dumps(_finite(obj), separators=(",", ":"), allow_nan=False).encode()


def encode(kind: str, body: dict, robot: str | None = None) -> bytes:
    """``{"schema": ..., "robot": ..., **body}`` as JSON bytes."""
    head: dict[str, Any] = {"schema": SCHEMAS[kind]}
    if robot is not None:
        head["robot"] = robot
    head.update(body)
    return dumps(head)


# ----------------------------------------------------------------------------- decoding

def _as_bytes(payload: Any) -> bytes:
    if payload is None:
        return b""
    if isinstance(payload, bytes | bytearray | memoryview):
        return bytes(payload)
    if isinstance(payload, str):
        return payload.encode()
    to_bytes = getattr(payload, "to_bytes", None)  # zenoh.ZBytes
    if to_bytes is not None:
        return to_bytes()
    raise DecodeError("not_json", f"unsupported payload type {type(payload).__name__}")


def loads(payload: Any) -> Any:
    """Parse JSON from bytes / str / ZBytes; raise ``DecodeError("not_json")``."""
    raw = _as_bytes(payload)
    try:
        return _orjson.loads(raw) if _orjson is not None else json.loads(raw)
    except (UnicodeDecodeError, ValueError) as exc:  # orjson.JSONDecodeError is a ValueError
        raise DecodeError("not_json", f"payload is not JSON ({exc})") from None


def decode(payload: Any, kind: str) -> dict:
    """Parse a message of ``kind``: a JSON object with the right ``schema`` and required fields."""
    obj = loads(payload)
    if not isinstance(obj, dict):
        raise DecodeError("not_object", f"expected a JSON object, got {type(obj).__name__}")
    schema = obj.get("schema")
    if schema != SCHEMAS[kind]:
        raise DecodeError("bad_schema", f"expected schema {SCHEMAS[kind]!r}, got {schema!r}")
    missing = [f for f in REQUIRED.get(kind, ()) if f not in obj]
    if missing:
        raise DecodeError("missing_field", f"{kind} message lacks {missing}")
    return obj


# Field checks for the messages services consume (fast: no pydantic on the 200 Hz path). The
# tables follow the dataclasses' annotations, so a field added to RobotState is checked too.
def _num(x: Any) -> bool:
    return (type(x) is float and math.isfinite(x)) or type(x) is int


def _nums(v: Any, n: int | None = None) -> bool:
    """A list of finite numbers (of length ``n``): one ``sum`` in C instead of a Python loop
    (strings, None, lists and dicts make it raise; NaN / inf make the total non-finite)."""
    if type(v) is not list or (n is not None and len(v) != n):
        return False
    try:
        return math.isfinite(sum(v))
    except TypeError:
        return False


def _int(v: Any) -> bool:
    return type(v) is int and v >= 0


def _check_for(annotation: str, length: int | None = None):
    a = annotation.replace(" ", "")
    nullable = a.endswith("|None")
    a = a.removesuffix("|None")
    if a == "int":
        base = _int
    elif a == "float":
        base = _num
    elif a == "str":
        base = lambda v: isinstance(v, str)  # noqa: E731
    elif a == "bool":
        base = lambda v: isinstance(v, bool)  # noqa: E731
    elif a == "list[float]":
        base = lambda v: _nums(v, length)  # noqa: E731
    elif a == "list[list[float]]":
        base = lambda v: isinstance(v, list) and all(_nums(x) for x in v)  # noqa: E731
    elif a == "list[list[float]|None]":
        base = lambda v: isinstance(v, list) and all(x is None or _nums(x) for x in v)  # noqa: E731
    else:
        base = lambda v: True  # noqa: E731
    if nullable:
        return lambda v: v is None or base(v)
    return base


def _table(cls, lengths: dict[str, int]) -> dict:
    return {f.name: _check_for(str(f.type), lengths.get(f.name)) for f in dataclass_fields(cls)}


_STATE_FIELDS = _table(RobotState, {"q": NUM_JOINTS, "qd": NUM_JOINTS})
_COMMAND_FIELDS = _table(JointCommand, {n: NUM_JOINTS for n in ("q_des", "qd_des", "kp", "kd", "tau_ff")})
REQUIRED: dict[str, tuple[str, ...]] = {
    "state": ("robot", "episode", "segment", "origin", "config", *_STATE_FIELDS),
    "command": ("robot", "episode", "segment", *_COMMAND_FIELDS),
}


def _check_fields(obj: dict, table: dict, kind: str) -> None:
    for name, check in table.items():
        if not check(obj[name]):
            raise DecodeError("bad_field", f"{kind}.{name} has a bad value: {obj[name]!r:.80}")


def _check_envelope(obj: dict, kind: str) -> None:
    if not isinstance(obj["robot"], str):
        raise DecodeError("bad_field", f"{kind}.robot must be a string")
    if not isinstance(obj["episode"], str):
        raise DecodeError("bad_field", f"{kind}.episode must be a string")
    if not _int(obj["segment"]):
        raise DecodeError("bad_field", f"{kind}.segment must be a non-negative integer")


# ----------------------------------------------------------------------------- state / command

@dataclass
class StateMsg:
    """A state on the wire.

    ``episode`` names the episode, ``segment`` the part of it one controller core drives (0, then
    +1 each time control is handed back after a lost controller); ``config`` is the
    ``EpisodeConfig.to_dict()`` for that segment (its ``steps`` are the steps still to walk) and
    ``origin`` the world pose ``[x, y, yaw]`` where that segment's plan starts.
    """

    robot: str
    episode: str
    segment: int
    origin: list[float]
    config: dict
    state: RobotState


@dataclass
class CommandMsg:
    robot: str
    episode: str
    segment: int
    command: JointCommand
    ctrl_us: float | None = None  # the controller's own time for this answer


_STATE_NAMES = tuple(f.name for f in dataclass_fields(RobotState))
_COMMAND_NAMES = tuple(f.name for f in dataclass_fields(JointCommand))


def _shallow(obj: Any, names: tuple[str, ...]) -> dict:
    """``to_dict()`` without ``asdict``'s deep copy (same JSON: the fields are lists of floats)."""
    return {n: getattr(obj, n) for n in names}


def encode_state(
    robot: str, episode: str, config: dict, state: RobotState, segment: int = 0,
    origin: list[float] | None = None,
) -> bytes:
    body = {"episode": episode, "segment": segment, "origin": origin or [0.0, 0.0, 0.0], "config": config}
    return encode("state", {**body, **_shallow(state, _STATE_NAMES)}, robot)


def decode_state(payload: Any) -> StateMsg:
    obj = decode(payload, "state")
    _check_envelope(obj, "state")
    if not isinstance(obj["config"], dict):
        raise DecodeError("bad_field", "state.config must be an object")
    if not _nums(obj["origin"], 3):
        raise DecodeError("bad_field", "state.origin must be [x, y, yaw]")
    _check_fields(obj, _STATE_FIELDS, "state")
    state = RobotState(**{k: obj[k] for k in _STATE_NAMES})
    return StateMsg(obj["robot"], obj["episode"], obj["segment"], obj["origin"], obj["config"], state)


def encode_command(robot: str, episode: str, cmd: JointCommand, segment: int = 0,
                   **extra: Any) -> bytes:
    """``extra`` (e.g. ``ctrl_us``, the controller's time for this answer) rides in the envelope."""
    body = {"episode": episode, "segment": segment, **extra, **_shallow(cmd, _COMMAND_NAMES)}
    return encode("command", body, robot)


def decode_command(payload: Any) -> CommandMsg:
    obj = decode(payload, "command")
    _check_envelope(obj, "command")
    _check_fields(obj, _COMMAND_FIELDS, "command")
    cmd = JointCommand(**{k: obj[k] for k in _COMMAND_NAMES})  # the table checked JointCommand.validate()
    ctrl_us = obj.get("ctrl_us")
    return CommandMsg(obj["robot"], obj["episode"], obj["segment"], cmd,
                      float(ctrl_us) if _num(ctrl_us) else None)


# ----------------------------------------------------------------------------- sim streams

def joints_body(state: RobotState, cmd: JointCommand | None) -> dict:
    """``pushlab/<robot>/joints``: angles / velocities of all 12 joints, named."""
    return {
        "seq": state.seq, "t": state.t, "names": list(JOINT_NAMES), "q": state.q, "qd": state.qd,
        "q_des": None if cmd is None else cmd.q_des,
    }


def zmp_body(seq: int, t: float, measurement: dict) -> dict:
    """``pushlab/<robot>/zmp``: ``ZmpMeasurement.to_dict()`` (zmp, zmp_ref, support_polygon,
    region, margin, capture_point, com) stamped with seq and t."""
    return {"seq": seq, "t": t, **measurement}


# ----------------------------------------------------------------------------- drop counters

class DropCounter:
    """Counts dropped messages by key and reason (what ``status.dropped`` reports)."""

    def __init__(self) -> None:
        self._by: Counter[tuple[str, str]] = Counter()

    def add(self, key: str, reason: str) -> None:
        self._by[(str(key), reason)] += 1

    @property
    def total(self) -> int:
        return sum(self._by.values())

    def count(self, key: str | None = None, reason: str | None = None) -> int:
        return sum(
            n for (k, r), n in self._by.items()
            if (key is None or k == key) and (reason is None or r == reason)
        )

    def as_dict(self) -> dict:
        by_key: dict[str, dict[str, int]] = {}
        for (k, r), n in sorted(self._by.items()):
            by_key.setdefault(k, {})[r] = n
        return {"total": self.total, "by_key": by_key}


# ----------------------------------------------------------------------------- control requests

class RequestError(ValueError):
    """A control request that cannot be served; the message is what ``reply_err`` carries."""


class _Req(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class PushItem(_Req):
    """One scheduled push (``PushSpec``): a named level, or an exact impulse with ``impulse_ns``."""

    level: Literal[PUSH_LEVEL_NAMES]  # type: ignore[valid-type]
    time_s: float = Field(ge=0.0, le=3600.0, allow_inf_nan=False)
    angle_deg: float = Field(0.0, ge=-360.0, le=360.0, allow_inf_nan=False)
    speed_mps: float | None = Field(None, gt=0.0, le=20.0, allow_inf_nan=False)
    impulse_ns: float | None = Field(None, gt=0.0, le=500.0, allow_inf_nan=False)


class StartRequest(_Req):
    """``control/start``: begin an episode (replaces a running one only after ``stop``)."""

    gait: Literal[GAIT_NAMES]  # type: ignore[valid-type]
    steps: int = Field(10, ge=0, le=1000)
    speed: float | None = Field(None, gt=0.0, le=2.0, allow_inf_nan=False)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    clock: Literal["lockstep", "realtime"] = "lockstep"
    pushes: list[PushItem] = Field(default_factory=list, max_length=64)
    control_hz: int = Field(CONTROL_HZ, ge=1, le=PHYSICS_HZ)
    strategies: str = "ankle+hip+step"

    @field_validator("control_hz")
    @classmethod
    def _divides_physics(cls, v: int) -> int:
        if PHYSICS_HZ % v:
            raise ValueError(f"must divide the physics rate {PHYSICS_HZ} Hz")
        return v

    def episode_dict(self) -> dict:
        """The ``EpisodeConfig.to_dict()`` shape (without ``clock``)."""
        d = self.model_dump(exclude={"clock"})
        d["pushes"] = [p.model_dump(exclude_none=True) for p in self.pushes]
        return d


class PushRequest(_Req):
    """``control/push``: push the running episode now (or at ``time_s`` of sim time)."""

    level: Literal[PUSH_LEVEL_NAMES]  # type: ignore[valid-type]
    angle_deg: float = Field(0.0, ge=-360.0, le=360.0, allow_inf_nan=False)
    time_s: float | None = Field(None, ge=0.0, allow_inf_nan=False)


class EmptyRequest(_Req):
    """``control/stop`` and ``control/reset`` take no fields."""


REQUESTS: dict[str, type[_Req]] = {
    "start": StartRequest, "push": PushRequest, "stop": EmptyRequest, "reset": EmptyRequest,
}


def parse_request(verb: str, payload: Any) -> _Req:
    """Validate a control request; raise ``RequestError`` with a precise reason."""
    model = REQUESTS.get(verb)
    if model is None:
        raise RequestError(f"unknown verb {verb!r}; one of {sorted(REQUESTS)}")
    raw = _as_bytes(payload)
    if not raw.strip():
        obj: Any = {}
    else:
        try:
            obj = loads(raw)
        except DecodeError as exc:
            raise RequestError(f"{verb}: request is not JSON ({exc.detail})") from None
    if not isinstance(obj, dict):
        raise RequestError(f"{verb}: request must be a JSON object, got {type(obj).__name__}")
    obj.pop("schema", None)  # clients may stamp requests; the verb defines the shape
    try:
        return model.model_validate(obj)
    except ValidationError as exc:
        reasons = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or '(request)'}: {e['msg']}" for e in exc.errors()
        )
        raise RequestError(f"{verb}: {reasons}") from None


def reply(verb: str, robot: str, **body: Any) -> bytes:
    """A successful control reply: ``{"schema": "pushlab.reply/1", "robot", "verb", "ok": true, ...}``."""
    return encode("reply", {"verb": verb, "ok": True, **body}, robot)


def error_body(verb: str, robot: str, reason: str) -> bytes:
    """What ``reply_err`` carries: ``{"schema": "pushlab.reply/1", "ok": false, "error": reason}``."""
    return encode("reply", {"verb": verb, "ok": False, "error": reason}, robot)
