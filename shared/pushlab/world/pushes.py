"""The one push type: what to deliver (``PushSpec``, validated here and nowhere else) and what
was delivered (``PushRecord``), and the impulse a ball level stands for (``nominal_impulse_ns``).

A push is a named ball level, or an exact impulse (``impulse_ns`` set; its ``level`` is then
``PushMode.IMPULSE``). The CLI, the episode configuration, the world and the Zenoh requests all build
a ``PushSpec`` and call ``validate()``, so a push accepted in one place is accepted in all.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from pushlab.config import BALL_MASS_KG, BALL_REBOUND, PUSH_LEVEL_NAMES, PUSH_LEVELS
from pushlab.vocabulary import PushMode

#: Bounds of a push request (s, deg, m/s, N s).
MAX_PUSH_TIME_S = 3600.0
MAX_ANGLE_DEG = 360.0
MAX_BALL_SPEED_MPS = 20.0
MAX_IMPULSE_NS = 500.0
#: The ``level`` of a push: a ball level, or ``impulse`` for an exact impulse.
LEVEL_NAMES: tuple[str, ...] = (*PUSH_LEVEL_NAMES, PushMode.IMPULSE.value)


def _finite_in(name: str, value: object, lo: float, hi: float, lo_open: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"push {name} must be a finite number, got {value!r}")
    if value > hi or value < lo or (lo_open and value == lo):
        raise ValueError(f"push {name} must be in {'(' if lo_open else '['}{lo}, {hi}], got {value!r}")


@dataclass
class PushSpec:
    """A push to deliver: a named level (ball) or an exact impulse (``impulse_ns`` set)."""

    level: str
    time_s: float
    angle_deg: float = 0.0  # direction the push acts in, robot heading frame; 0 = forward
    speed_mps: float | None = None  # ball speed relative to the trunk; drawn from the level if None
    impulse_ns: float | None = None  # exact-impulse mode

    @property
    def mode(self) -> PushMode:
        return PushMode.BALL if self.impulse_ns is None else PushMode.IMPULSE

    def validate(self) -> PushSpec:
        """Raise ``ValueError`` with the reason unless this is a push the world can deliver."""
        if self.impulse_ns is None:
            if self.level not in PUSH_LEVEL_NAMES:
                raise ValueError(f"unknown push level {self.level!r}; one of {list(PUSH_LEVEL_NAMES)}")
        else:
            if self.level not in LEVEL_NAMES:
                raise ValueError(f"unknown push level {self.level!r}; one of {list(LEVEL_NAMES)}")
            _finite_in("impulse_ns", self.impulse_ns, 0.0, MAX_IMPULSE_NS, lo_open=True)
            if self.speed_mps is not None:
                raise ValueError("an exact-impulse push takes no ball speed_mps")
        _finite_in("time_s", self.time_s, 0.0, MAX_PUSH_TIME_S)
        _finite_in("angle_deg", self.angle_deg, -MAX_ANGLE_DEG, MAX_ANGLE_DEG)
        if self.speed_mps is not None:
            _finite_in("speed_mps", self.speed_mps, 0.0, MAX_BALL_SPEED_MPS, lo_open=True)
        return self

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class PushRecord:
    """A delivered push, as measured on the plant (the ``pushlab/<robot>/push`` message)."""

    level: str
    time_s: float
    angle_deg: float
    mode: str  # PushMode
    ball_speed_mps: float
    impulse_ns: float  # delivered impulse along angle_deg (ball momentum change, or force x window)
    impulse_vec: list[float]  # the delivered impulse, world frame [x, y, z], N s
    impulse_vec_ns: list[float]  # its [x, y] in the robot's heading frame at the push's start
    delivered_angle_deg: float  # direction of impulse_vec_ns, as angle_deg (0 = forward, 90 = left)
    delta_v_mps: float  # COM velocity change along the push direction
    com_vel_before: list[float]
    com_vel_after: list[float]

    def to_dict(self) -> dict:
        return asdict(self)


def ball_impulse_ns(speed_mps: float) -> float:
    """The impulse a ball at ``speed_mps`` (relative to the trunk) delivers on the bumper, N s."""
    return BALL_MASS_KG * speed_mps * (1.0 + BALL_REBOUND)


def nominal_impulse_ns(level: str) -> float:
    """A ball level's nominal impulse: the ball at the middle of the level's speeds, N s."""
    lvl = PUSH_LEVELS[level]
    return ball_impulse_ns(0.5 * (lvl.speed_min + lvl.speed_max))

