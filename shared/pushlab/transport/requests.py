"""Control requests (``pushlab/<robot>/control/<verb>``) and their replies.

The request models check the shape only (known fields, strict JSON types: no string or bool
where a number belongs); the rules are the domain's own: every push is a
``pushlab.world.pushes.PushSpec`` checked by its ``validate()``, a start request an
``EpisodeConfig`` checked by its ``validate()``. So a push or an episode accepted in-process is
accepted over Zenoh with the same bounds, and a refused one gets the same reason.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from pushlab.episode.config import EpisodeConfig
from pushlab.transport import auth
from pushlab.transport.codec import as_bytes
from pushlab.transport.limits import MAX_PAYLOAD_BYTES, payload_len
from pushlab.transport.messages import DecodeError, encode, loads
from pushlab.vocabulary import Clock, PushMode, SensorProfile
from pushlab.world.pushes import PushSpec

MAX_PUSHES = 64
MAX_SEED = 2**32 - 1
MAX_STOP_STEPS = 1000


class ControlRequestError(ValueError):
    """A control request that cannot be served; the message is what ``reply_err`` carries."""


class _Req(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class _PushFields(_Req):
    """A push as a request names it: a level, or an exact impulse (``impulse_ns``; level optional)."""

    level: str | None = None
    angle_deg: float = 0.0
    speed_mps: float | None = None
    impulse_ns: float | None = None

    def spec(self, time_s: float) -> PushSpec:
        """The ``PushSpec`` at ``time_s``, validated (``ValueError`` with the reason)."""
        level = self.level
        if level is None:
            if self.impulse_ns is None:
                raise ValueError("level: a push needs a level, or an exact impulse_ns")
            level = PushMode.IMPULSE
        return PushSpec(level=level, time_s=time_s, angle_deg=self.angle_deg, speed_mps=self.speed_mps,
                        impulse_ns=self.impulse_ns).validate()


class PushItem(_PushFields):
    """One scheduled push of a ``start`` request."""

    time_s: float

    @model_validator(mode="after")
    def _valid(self) -> PushItem:
        self.spec(self.time_s)
        return self


class StartRequest(_Req):
    """``control/start``: begin an episode (replaces a running one only after ``stop``)."""

    gait: str
    steps: int = EpisodeConfig.steps
    speed: float | None = None
    seed: int = Field(EpisodeConfig.seed, ge=0, le=MAX_SEED)
    clock: Clock = Field(Clock.LOCKSTEP, strict=False)  # strict mode would take only the enum object
    pushes: list[PushItem] = Field(default_factory=list, max_length=MAX_PUSHES)
    control_hz: int = EpisodeConfig.control_hz
    strategies: str = EpisodeConfig.strategies
    sensors: SensorProfile | None = Field(None, strict=False)  # None: the sim worker's profile (--sensors)
    # End the episode once its pushes are delivered and the controller has walked this many whole
    # footsteps since (``pushlab.episode.runner.EarlyStop``); None: run to the end of the plan or a fall.
    stop_steps: int | None = Field(None, ge=1, le=MAX_STOP_STEPS)

    @model_validator(mode="after")
    def _valid(self) -> StartRequest:
        self.episode_config()
        return self

    def episode_dict(self) -> dict:
        """The ``EpisodeConfig.to_dict()`` shape (without ``clock``; pushes without their unset fields)."""
        d = self.episode_config().to_dict()
        d["pushes"] = [{k: v for k, v in p.items() if v is not None} for p in d["pushes"]]
        return d

    def episode_config(self, sensors: str = EpisodeConfig.sensors) -> EpisodeConfig:
        """The episode, checked by ``EpisodeConfig.validate`` (``ValueError`` with the reason);
        ``sensors`` is its profile when the request names none."""
        d = self.model_dump(exclude={"clock", "pushes", "sensors", "stop_steps"})
        return EpisodeConfig(**d, sensors=str(self.sensors or sensors), pushes=[p.spec(p.time_s) for p in self.pushes])


class PushRequest(_PushFields):
    """``control/push``: push the running episode now (or at ``time_s`` of sim time)."""

    time_s: float | None = None

    @model_validator(mode="after")
    def _valid(self) -> PushRequest:
        self.spec(0.0 if self.time_s is None else self.time_s)
        return self


class EmptyRequest(_Req):
    """``control/stop`` and ``control/reset`` take no fields."""


_INSTANCE = rf"^[0-9a-f]{{{auth.INSTANCE_HEX}}}$"


class LeaseRequest(_Req):
    """``pushlab/<robot>/lease``: a controller instance asks for (or gives away) the control lease,
    proving it is ``instance`` with its ``secret``."""

    instance: str = Field(pattern=_INSTANCE)
    secret: str = Field(min_length=auth.SECRET_HEX, max_length=auth.SECRET_HEX)
    op: Literal["acquire", "release"] = "acquire"
    to: str | None = Field(None, pattern=_INSTANCE)  # release: hand the lease to this instance


REQUESTS: dict[str, type[_Req]] = {
    "start": StartRequest, "push": PushRequest, "stop": EmptyRequest, "reset": EmptyRequest,
    "lease": LeaseRequest,
}


def _reasons(exc: ValidationError) -> str:
    def one(e: Any) -> str:
        msg = e["msg"].removeprefix("Value error, ")  # a domain validator's own sentence
        return f"{'.'.join(str(p) for p in e['loc'])}: {msg}" if e["loc"] else msg

    return "; ".join(one(e) for e in exc.errors())


def parse_request(verb: str, payload: Any) -> _Req:
    """Validate a control request; raise ``ControlRequestError`` with a precise reason."""
    model = REQUESTS.get(verb)
    if model is None:
        raise ControlRequestError(f"unknown verb {verb!r}; one of {sorted(REQUESTS)}")
    if payload_len(payload) > MAX_PAYLOAD_BYTES:
        raise ControlRequestError(f"{verb}: request larger than {MAX_PAYLOAD_BYTES} bytes")
    raw = as_bytes(payload)
    if not raw.strip():
        obj: Any = {}
    else:
        try:
            obj = loads(raw)
        except DecodeError as exc:
            raise ControlRequestError(f"{verb}: request is not JSON ({exc.detail})") from None
    if not isinstance(obj, dict):
        raise ControlRequestError(f"{verb}: request must be a JSON object, got {type(obj).__name__}")
    obj.pop("schema", None)  # clients may stamp requests; the verb defines the shape
    try:
        return model.model_validate(obj)
    except ValidationError as exc:
        raise ControlRequestError(f"{verb}: {_reasons(exc)}") from None


def reply(verb: str, robot: str, **body: Any) -> bytes:
    """A successful control reply: ``{"schema": "pushlab.reply/1", "robot", "verb", "ok": true, ...}``."""
    return encode("reply", {"verb": verb, "ok": True, **body}, robot)


def error_body(verb: str, robot: str, reason: str) -> bytes:
    """What ``reply_err`` carries: ``{"schema": "pushlab.reply/1", "ok": false, "error": reason}``."""
    return encode("reply", {"verb": verb, "ok": False, "error": reason}, robot)
