"""The words of pushlab, each written once: strategies, strategy sets, support phases, the
paper's Fig. 1 regions, push levels and modes, sensor profiles, episode clocks.

They are ``StrEnum``s, so a member is its string (``Strategy.HIP == "hip"``) in JSON, Parquet
columns, Zenoh payloads and CLI choices; code names the member, never the literal.
"""

from __future__ import annotations

from enum import StrEnum


class Strategy(StrEnum):
    """What the controller is doing about balance (``JointCommand.strategy``)."""

    WALK = "walk"  # no push being recovered: the gait's own feedback
    ANKLE = "ankle"
    HIP = "hip"
    STEP = "step"
    HOLD = "hold"  # the sim's safe posture while no controller answers

    @property
    def rank(self) -> int:
        """Escalation order of the recovery strategies (``hold`` is outside it)."""
        return _RANK[self]


_RANK = {Strategy.WALK: 0, Strategy.ANKLE: 1, Strategy.HIP: 2, Strategy.STEP: 3, Strategy.HOLD: -1}
#: The recovery strategies in escalation order.
RECOVERY_STRATEGIES: tuple[Strategy, ...] = (Strategy.ANKLE, Strategy.HIP, Strategy.STEP)
#: The strategy need of an episode whose robot fell (the ``strategy`` task's fourth class).
FALL_NEED = "fall"


class StrategySet(StrEnum):
    """Which recovery strategies a controller may use (``--strategies``)."""

    NONE = "none"
    ANKLE = "ankle"
    ANKLE_HIP = "ankle+hip"
    ANKLE_HIP_STEP = "ankle+hip+step"

    @property
    def allowed(self) -> frozenset[Strategy]:
        return frozenset(RECOVERY_STRATEGIES[: list(StrategySet).index(self)])


#: The strategy sets' names, weakest first (the choices of every ``--strategies`` option).
STRATEGY_SET_NAMES: tuple[str, ...] = tuple(s.value for s in StrategySet)

class Support(StrEnum):
    """The planned support of a tick: both soles, or the one stance leg (named like ``robot.LEGS``)."""

    DOUBLE = "double"
    LEFT = "left"
    RIGHT = "right"


class Region(StrEnum):
    """Where the measured ZMP lies (the paper's Fig. 1; ``pushlab.support``)."""

    SINGLE_SUPPORT_SAFE = "single_support_safe"  # dark grey
    DOUBLE_SUPPORT_SAFE = "double_support_safe"  # light grey
    COG_PATH = "cog_path"  # the green line
    OUTSIDE = "outside"


class PushLevel(StrEnum):
    """The paper's four ball pushes (ball speeds in ``pushlab.config.PUSH_LEVELS``)."""

    LOW = "low"
    MEDIUM = "medium"
    MEDIUM_HIGH = "medium-high"
    HIGH = "high"


class PushMode(StrEnum):
    """How a push is delivered: a rigid ball, or an exact impulse (a constant force on the trunk)."""

    BALL = "ball"
    IMPULSE = "impulse"


class SensorProfile(StrEnum):
    """How the robot's sensors read the plant (figures in ``pushlab.world.sensors``)."""

    IDEAL = "ideal"  # exact readings, no latency: for regression and comparison
    REALISTIC = "realistic"  # datasheet noise, bias, quantisation and latency: the default


class Clock(StrEnum):
    """How the sim worker paces an episode over Zenoh."""

    LOCKSTEP = "lockstep"  # each tick waits for its command: bit-identical to in-process
    REALTIME = "realtime"  # wall-clock ticks; a late command is a deadline miss


__all__ = [
    "RECOVERY_STRATEGIES", "STRATEGY_SET_NAMES", "Clock", "PushLevel", "PushMode", "Region", "SensorProfile",
    "Strategy", "StrategySet", "Support",
]
