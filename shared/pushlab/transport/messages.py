"""Payloads of every pushlab Zenoh stream: schema-versioned JSON objects, typed at both ends.

Every message is one JSON object (Zenoh encoding ``application/json``) whose ``schema`` field
names its kind and version, e.g. ``"pushlab.state/1"``; any client decodes it with a JSON
parser (``pushlab.transport.codec`` writes shortest round-trip floats, so ``SensorReadings``, a
``JointCommand`` or a ``GroundTruth`` decoded on the other side is bit-identical to the one sent).

Each stream has one dataclass here and one decoder (``decode_<stream>``, or ``decode_stream``):
the envelope (object, schema), then every field checked by ``pushlab.transport.fields`` (strict
JSON types, finite numbers, bounded lists). Fields a message does not name are ignored, so a
newer sender stays readable. Control requests are in ``pushlab.transport.requests``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from dataclasses import fields as dataclass_fields
from enum import StrEnum
from typing import Any

from pushlab.episode.config import EpisodeConfig
from pushlab.robot import JOINT_NAMES, NUM_JOINTS
from pushlab.state import JointCommand, SensorReadings
from pushlab.transport import codec
from pushlab.transport.fields import MAX_ITEMS, Row, is_nums, is_vectors, table
from pushlab.vocabulary import Clock, PushMode, Region, SensorProfile, Strategy, StrategySet
from pushlab.world.pushes import LEVEL_NAMES, PushSpec
from pushlab.world.truth import GroundTruth

PushLevelName = str  # a PushLevel or "impulse" (pushlab.world.pushes.LEVEL_NAMES)
VERSION = 1
ENCODING = "application/json"
KINDS: tuple[str, ...] = (
    "state", "command", "truth", "joints", "zmp", "push", "strategy", "episode", "status", "bodies",
    "model", "reply", "prediction",
)
SCHEMAS: dict[str, str] = {k: f"pushlab.{k}/{VERSION}" for k in KINDS}
dumps = codec.dumps


class DecodeError(ValueError):
    """A payload that is not a valid pushlab message; ``reason`` is a short counter label."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


# ----------------------------------------------------------------------------- envelope

def loads(payload: Any) -> Any:
    """Parse JSON from bytes / str / ZBytes; raise ``DecodeError("not_json")``."""
    try:
        return codec.loads(payload)
    except (TypeError, ValueError) as exc:
        raise DecodeError("not_json", f"payload is not JSON ({exc})") from None


def encode(kind: str, body: dict, robot: str | None = None) -> bytes:
    """``{"schema": ..., "robot": ..., **body}`` as JSON bytes."""
    head: dict[str, Any] = {"schema": SCHEMAS[kind]}
    if robot is not None:
        head["robot"] = robot
    head.update(body)
    return dumps(head)


def decode(payload: Any, kind: str) -> dict:
    """Parse the envelope of a message of ``kind``: a JSON object with the right ``schema``."""
    obj = loads(payload)
    if not isinstance(obj, dict):
        raise DecodeError("not_object", f"expected a JSON object, got {type(obj).__name__}")
    schema = obj.get("schema")
    if schema != SCHEMAS[kind]:
        raise DecodeError("bad_schema", f"expected schema {SCHEMAS[kind]!r}, got {schema!r}")
    return obj


def fill(rows: tuple[Row, ...], obj: dict, kind: str) -> dict[str, Any]:
    """The checked (and converted) values of ``rows`` in ``obj``; a missing optional is left out."""
    missing = [r.name for r in rows if r.required and r.name not in obj]
    if missing:
        raise DecodeError("missing_field", f"{kind} message lacks {missing}")
    out: dict[str, Any] = {}
    for r in rows:
        if r.name not in obj:
            continue
        v = obj[r.name]
        if not r.check(v):
            raise DecodeError("bad_field", f"{kind}.{r.name} has a bad value: {v!r:.80}")
        out[r.name] = v if r.convert is None else r.convert(v)
    return out


# ----------------------------------------------------------------------------- state / command

@dataclass
class StateMsg:
    """The sensor readings of one tick on the wire (``pushlab/<robot>/state``, to the controller).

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
    state: SensorReadings


@dataclass
class CommandMsg:
    robot: str
    episode: str
    segment: int
    command: JointCommand
    ctrl_us: float | None = None  # the controller's own time for this answer


@dataclass
class _Envelope:
    robot: str
    episode: str
    segment: int


@dataclass
class _StateEnvelope(_Envelope):
    origin: list[float]
    config: dict


@dataclass
class _CommandEnvelope(_Envelope):
    ctrl_us: float | None = None


#: Lengths of the lists of the control loop (per joint, or fixed by the robot: 2 feet, xyz, wxyz).
LENGTHS: dict[str, int] = {
    **{n: NUM_JOINTS for n in ("q", "qd", "q_des", "qd_des", "kp", "kd", "tau_ff", "names")},
    **{n: 3 for n in ("base_pos", "base_linvel", "base_angvel", "com", "com_vel", "com_ref",
                      "impulse_vec", "com_vel_before", "com_vel_after",
                      "est_base_pos", "est_base_linvel", "est_com", "est_com_vel")},
    **{n: 2 for n in ("foot_force", "foot_pos", "foot_yaw", "zmp", "foot_cop", "zmp_ref", "capture_point",
                      "contact", "est_zmp", "est_foot_force")},
    "base_quat": 4, "quat": 4, "pos": 3, "est_base_quat": 4,
    "impulse_vec_ns": 2,  # DeliveredPush: [x, y] in the robot's heading frame
}
#: Nested lists of a fixed shape: the IMU samples of a tick (1 to MAX_ITEMS xyz vectors, one per
#: physics step since the previous tick), the two ankles' force / torque and the two soles' xyz.
SHAPES: dict[str, Any] = {
    **{n: lambda v: is_vectors(v, 3) for n in ("accel", "gyro")},
    **{n: lambda v: is_vectors(v, 3, 2) for n in ("ankle_force", "ankle_torque", "foot_pos")},
}
_PUSH_SPEC_ROWS = table(PushSpec)


def _rows_ok(rows: tuple[Row, ...], v: Any) -> bool:
    """``v`` is an object whose fields are all ``rows``' and pass their strict checks."""
    if type(v) is not dict or not v.keys() <= {r.name for r in rows}:
        return False
    return all(r.check(v[r.name]) for r in rows if r.name in v)


def _is_push_specs(v: Any) -> bool:
    return type(v) is list and len(v) <= MAX_ITEMS and all(_rows_ok(_PUSH_SPEC_ROWS, p) for p in v)


_CONFIG_ROWS = table(EpisodeConfig, extra={"list[PushSpec]": _is_push_specs})
#: The state's ``config``: an ``EpisodeConfig.to_dict()`` with strict JSON types (no "4" or true
#: for a number); its rules are ``EpisodeConfig.validate``'s when the controller builds a core.
SHAPES["config"] = lambda v: _rows_ok(_CONFIG_ROWS, v)
_STATE_ROWS = table(_StateEnvelope, {"origin": 3}, checks=SHAPES) + table(SensorReadings, LENGTHS, checks=SHAPES)
_COMMAND_ROWS = table(_CommandEnvelope) + table(JointCommand, LENGTHS)
_STATE_NAMES = tuple(f.name for f in dataclass_fields(SensorReadings))
_COMMAND_NAMES = tuple(f.name for f in dataclass_fields(JointCommand))
_TRUTH_NAMES = tuple(f.name for f in dataclass_fields(GroundTruth))


def _shallow(obj: Any, names: tuple[str, ...]) -> dict:
    """``to_dict()`` without ``asdict``'s deep copy (same JSON: the fields are lists of floats)."""
    return {n: getattr(obj, n) for n in names}


def encode_state(
    robot: str, episode: str, config: dict, state: SensorReadings, segment: int = 0,
    origin: list[float] | None = None, **extra: Any,
) -> bytes:
    """The ``state`` message: the sensors' readings (never ground truth) and the segment's plan;
    ``extra`` (e.g. ``lease``, the control lease's epoch) rides in the envelope."""
    body = {"episode": episode, "segment": segment, "origin": origin or [0.0, 0.0, 0.0], "config": config,
            **extra}
    return encode("state", {**body, **_shallow(state, _STATE_NAMES)}, robot)


def decode_state(payload: Any) -> StateMsg:
    v = fill(_STATE_ROWS, decode(payload, "state"), "state")
    state = SensorReadings(**{k: v[k] for k in _STATE_NAMES})
    return StateMsg(v["robot"], v["episode"], v["segment"], v["origin"], v["config"], state)


def encode_command(robot: str, episode: str, cmd: JointCommand, segment: int = 0,
                   **extra: Any) -> bytes:
    """``extra`` (e.g. ``ctrl_us``, the controller's time for this answer) rides in the envelope."""
    body = {"episode": episode, "segment": segment, **extra, **_shallow(cmd, _COMMAND_NAMES)}
    return encode("command", body, robot)


def decode_command(payload: Any) -> CommandMsg:
    obj = decode(payload, "command")
    for name in _COMMAND_NAMES:  # the dataclass's defaults are for building, not for the wire
        if name not in obj:
            raise DecodeError("missing_field", f"command message lacks [{name!r}]")
    v = fill(_COMMAND_ROWS, obj, "command")
    cmd = JointCommand(**{k: v[k] for k in _COMMAND_NAMES})  # the rows checked JointCommand.validate()
    return CommandMsg(v["robot"], v["episode"], v["segment"], cmd, v.get("ctrl_us"))


# ----------------------------------------------------------------------------- sim streams

def _member_of(values) -> Any:
    allowed = frozenset(str(v) for v in values)
    return lambda v: type(v) is str and v in allowed


#: Annotations of stream fields that name a vocabulary word, and their checks.
VOCABULARY = {
    "Strategy": _member_of(Strategy), "StrategySet": _member_of(StrategySet), "Region": _member_of(Region),
    "Clock": _member_of(Clock), "PushMode": _member_of(PushMode), "PushLevelName": _member_of(LEVEL_NAMES),
    "SensorProfile": _member_of(SensorProfile),
    "EndReason": lambda v: type(v) is str and v in _END_REASONS,
}


@dataclass
class TruthMsg(GroundTruth):
    """``pushlab/<robot>/truth``: the plant's exact state of one tick, for the recorder and the
    evaluation only (the controller reads ``state``, the sensors' readings, and never this)."""

    episode: str
    robot: str | None = None

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(**{n: getattr(self, n) for n in _TRUTH_NAMES})


@dataclass
class JointsMsg:
    """``pushlab/<robot>/joints``: true angles / velocities of all 12 joints, named; ``q_des`` of
    the command that led to this state (None for the first)."""

    episode: str
    seq: int
    t: float
    names: list[str]
    q: list[float]
    qd: list[float]
    q_des: list[float] | None
    robot: str | None = None


@dataclass
class ZmpMsg:
    """``pushlab/<robot>/zmp``: ``ZmpMeasurement.to_dict()`` stamped with seq and t."""

    episode: str
    seq: int
    t: float
    zmp: list[float] | None
    zmp_ref: list[float]
    support_polygon: list[list[float]]
    safe_polygon: list[list[float]]
    region: Region
    margin: float | None
    safe_margin: float | None
    capture_point: list[float]
    cp_margin: float | None
    com: list[float]
    contact: list[bool]
    robot: str | None = None


@dataclass
class BodyPose:
    pos: list[float]  # world, m
    quat: list[float]  # w, x, y, z


@dataclass
class BodiesMsg:
    """``pushlab/<robot>/bodies``: the world pose of each body (trunk, links, feet, ball)."""

    episode: str
    seq: int
    t: float
    bodies: dict[str, BodyPose]
    robot: str | None = None


@dataclass
class DeliveredPush:
    """The fields of a delivered push (``pushlab.world.pushes.PushRecord``)."""

    level: PushLevelName
    time_s: float
    angle_deg: float
    mode: PushMode
    ball_speed_mps: float
    impulse_ns: float
    impulse_vec: list[float]
    impulse_vec_ns: list[float]
    delivered_angle_deg: float
    delta_v_mps: float
    com_vel_before: list[float]
    com_vel_after: list[float]


@dataclass
class PushMsg(DeliveredPush):
    """``pushlab/<robot>/push``: a delivered push, once its effect is measured."""

    episode: str
    seq: int
    robot: str | None = None


@dataclass
class StrategyMsg:
    """``pushlab/<robot>/strategy``: the active strategy changed at ``seq``."""

    episode: str
    seq: int
    t: float
    strategy: Strategy
    previous: Strategy | None
    robot: str | None = None


class EndReason(StrEnum):
    """Why an episode ended (``end_reason`` of its summary)."""

    DONE = "done"
    FELL = "fell"
    STOPPED = "stopped"  # control/stop
    STOPPED_EARLY = "stopped early"  # the start request's ``stop_steps``: walking again after the pushes
    INTERRUPTED = "interrupted"  # the worker shut down
    NO_CONTROLLER = "no controller"  # degraded longer than the sim's give-up time


@dataclass
class PushOutcome(DeliveredPush):
    """One push of an episode summary: the delivered push and what the controller did about it."""

    strategy: Strategy
    steps_taken: int
    recovered: bool
    capture_point_margin_m: float | None


@dataclass
class EpisodeMsg:
    """``pushlab/<robot>/episode``: the summary ``pushlab walk --json`` prints; the sim adds its
    transport counters (optional here: an in-process replay has none)."""

    gait: str
    speed_mps: float
    steps_planned: int
    seed: int
    control_hz: int
    strategies: StrategySet
    fell: bool
    steps_completed: int
    sim_time_s: float
    wall_time_s: float
    distance_m: float
    zmp_in_support_ratio: float
    zmp_margin_min_m: float | None
    zmp_tracking_rms_m: float | None
    pushes: list[PushOutcome]
    trajectory_sha256: str
    sensors: SensorProfile | None = None
    estimation: dict | None = None  # the estimate's RMS errors against ground truth
    episode_id: str | None = None
    end_reason: EndReason | None = None
    clock: Clock | None = None
    deadline_misses: int | None = None
    late_commands: int | None = None
    resends: int | None = None
    degraded_events: int | None = None
    degraded_s: float | None = None
    handovers: int | None = None
    segments: int | None = None
    control_rtt_us: dict | None = None
    transport_rtt_us: dict | None = None
    tick_us: dict | None = None
    dropped: dict | None = None  # the sim's drops during the episode ({total, by_key: {key: {reason: n}}})
    lease: dict | None = None  # the control lease the episode ended under ({holder, epoch, claimed})
    stopped_early: bool | None = None  # ended by an early stop (``EarlyStop``; ``stop_steps`` of the start request)
    robot: str | None = None
    lateral_offset_m: float | None = None  # the COM's sideways offset from its start at the end (walks go along +x)


@dataclass
class StatusMsg:
    """``pushlab/<robot>/status`` of the sim (``role`` sim) or of a controller (``role`` controller)."""

    role: str = "sim"
    state: str | None = None  # sim: idle | waiting | running | degraded | finished | stopped
    health: str | None = None  # ok | degraded
    degraded: bool = False
    degrade_reason: str | None = None
    episode: str | None = None
    clock: Clock | None = None
    segment: int | None = None
    seq: int | None = None
    t: float | None = None
    controller: bool | None = None
    controllers: int | None = None
    episodes: int | None = None
    deadline_misses: int | None = None
    late_commands: int | None = None
    resends: int | None = None
    handovers: int | None = None
    degraded_s: float | None = None
    dropped: dict | None = None
    instance: str | None = None  # controller
    states: int | None = None
    commands: int | None = None
    resent: int | None = None
    cores: int | None = None
    cores_built: int | None = None
    step_us_mean: float | None = None
    lease: dict | None = None  # sim: {holder, epoch, claimed}; controller: {epoch} of the lease it holds
    robot: str | None = None


@dataclass
class PredictionMsg:
    """``pushlab/<robot>/prediction``: a classifier answer published into the episode's recording."""

    episode: str
    task: str
    label: str
    model_id: str | None = None
    truth: str | None = None
    t: float | None = None  # sim time it refers to; None: the end of the episode
    robot: str | None = None


def _is_bodies(v: Any) -> bool:
    return type(v) is dict and len(v) <= MAX_ITEMS and all(
        type(k) is str and type(p) is dict and is_nums(p.get("pos"), 3) and is_nums(p.get("quat"), 4)
        for k, p in v.items())


_END_REASONS = frozenset(EndReason)
_OUTCOME_ROWS = table(PushOutcome, LENGTHS, VOCABULARY)


def _is_outcomes(v: Any) -> bool:
    if type(v) is not list or len(v) > MAX_ITEMS or any(type(p) is not dict for p in v):
        return False
    try:
        for p in v:
            fill(_OUTCOME_ROWS, p, "episode.pushes")
    except DecodeError:
        return False
    return True


_CONVERT = {
    "bodies": lambda v: {k: BodyPose(p["pos"], p["quat"]) for k, p in v.items()},
    "pushes": lambda v: [PushOutcome(**fill(_OUTCOME_ROWS, p, "episode.pushes")) for p in v],
}
_TYPES = {**VOCABULARY, "dict[str,BodyPose]": _is_bodies, "list[PushOutcome]": _is_outcomes}
#: The typed message of each stream the sim publishes (and of predictions).
STREAMS: dict[str, type] = {
    "truth": TruthMsg, "joints": JointsMsg, "zmp": ZmpMsg, "bodies": BodiesMsg, "push": PushMsg,
    "strategy": StrategyMsg, "episode": EpisodeMsg, "status": StatusMsg, "prediction": PredictionMsg,
}
_ROWS = {kind: table(cls, LENGTHS, _TYPES, _CONVERT, SHAPES) for kind, cls in STREAMS.items()}


def decode_body(kind: str, obj: dict) -> Any:
    """The typed message of ``kind`` from its parsed envelope (``decode(payload, kind)``)."""
    return STREAMS[kind](**fill(_ROWS[kind], obj, kind))


def decode_stream(kind: str, payload: Any) -> Any:
    """Parse and check a message of one of ``STREAMS``: a ``JointsMsg``, ``ZmpMsg``, ..."""
    return decode_body(kind, decode(payload, kind))


def truth_body(truth: GroundTruth) -> dict:
    """The body of a ``truth`` message (without its episode)."""
    return _shallow(truth, _TRUTH_NAMES)


def joints_body(state: GroundTruth, cmd: JointCommand | None) -> dict:
    """The body of a ``joints`` message (without its episode): the plant's true joint state."""
    return {
        "seq": state.seq, "t": state.t, "names": list(JOINT_NAMES), "q": state.q, "qd": state.qd,
        "q_des": None if cmd is None else cmd.q_des,
    }


def zmp_body(seq: int, t: float, measurement: dict) -> dict:
    """The body of a ``zmp`` message: ``ZmpMeasurement.to_dict()`` stamped with seq and t."""
    return {"seq": seq, "t": t, **measurement}


def bodies_body(seq: int, t: float, poses: dict) -> dict:
    """The body of a ``bodies`` message: ``{name: {pos, quat}}`` at seq and t."""
    return {"seq": seq, "t": t, "bodies": poses}


def strategy_body(seq: int, t: float, strategy: str, previous: str | None) -> dict:
    return {"seq": seq, "t": t, "strategy": strategy, "previous": previous}


# ----------------------------------------------------------------------------- drop counters

class DropCounter:
    """Counts dropped messages by key and reason (what ``status.dropped`` reports). At most
    ``MAX_KEYS`` keys are named; drops on further keys (e.g. a flood on made-up robot ids) count
    under ``OTHER_KEY``, so neither the counter nor the status message grows without bound."""

    MAX_KEYS = 64
    OTHER_KEY = "(other keys)"

    def __init__(self) -> None:
        self._by: Counter[tuple[str, str]] = Counter()
        self._keys: set[str] = set()

    def add(self, key: str, reason: str) -> None:
        key = str(key)
        if key not in self._keys:
            if len(self._keys) >= self.MAX_KEYS:
                key = self.OTHER_KEY
            else:
                self._keys.add(key)
        self._by[(key, reason)] += 1

    @property
    def total(self) -> int:
        return sum(self._by.values())

    def count(self, key: str | None = None, reason: str | None = None) -> int:
        return sum(
            n for (k, r), n in self._by.items()
            if (key is None or k == key) and (reason is None or r == reason)
        )

    def snapshot(self) -> Counter[tuple[str, str]]:
        return Counter(self._by)

    def as_dict(self, since: Counter[tuple[str, str]] | None = None) -> dict:
        """``{total, by_key: {key: {reason: n}}}``; only the drops after ``since`` (a snapshot)."""
        by = self._by if since is None else self._by - since
        by_key: dict[str, dict[str, int]] = {}
        for (k, r), n in sorted(by.items()):
            by_key.setdefault(k, {})[r] = n
        return {"total": sum(by.values()), "by_key": by_key}
