"""Rates, gaits, push levels and the ball: the tunable facts of pushlab, each defined once."""

from __future__ import annotations

import os
from dataclasses import dataclass

from pushlab.vocabulary import PushLevel

PHYSICS_HZ = 1000
CONTROL_HZ = 200  # default; any divisor of PHYSICS_HZ up to PHYSICS_HZ works
GRAVITY = 9.81

#: Margin by which each sole is shrunk to give the paper's grey "safe" regions (Fig. 1).
SAFE_MARGIN_M = 0.01
#: Half-width of the band around the COG path that counts as the paper's green line.
COG_PATH_BAND_M = 0.015
#: A foot is in contact when its normal force exceeds this fraction of the robot's weight.
CONTACT_FRACTION = 0.03
#: The trunk below this height (m) means the robot fell.
FALL_HEIGHT_M = 0.35


@dataclass(frozen=True)
class Gait:
    """A walking style: the crouch levels lower the hip (more knee flexion) at the same cadence."""

    name: str
    hip_height: float  # pelvis (hip axis) height above the floor while walking, m
    step_period: float = 0.8  # s per step (single + double support)
    double_support_ratio: float = 0.4
    step_width: float = 0.18  # lateral distance between the feet centres, m
    swing_height: float = 0.05  # m
    default_speed: float = 0.25  # m/s

    def step_length(self, speed: float) -> float:
        return speed * self.step_period


GAITS: dict[str, Gait] = {
    "normal": Gait("normal", hip_height=0.60),
    "crouch1": Gait("crouch1", hip_height=0.58),
    "crouch2": Gait("crouch2", hip_height=0.56),
    "crouch3": Gait("crouch3", hip_height=0.54),
    "crouch4": Gait("crouch4", hip_height=0.52),
}
GAIT_NAMES: tuple[str, ...] = tuple(GAITS)
DEFAULT_GAIT = "normal"


@dataclass(frozen=True)
class BallLevel:
    """The ball of a push level: launched at a speed drawn from ``[speed_min, speed_max]``."""

    level: PushLevel
    speed_min: float  # m/s, relative to the trunk
    speed_max: float  # m/s


#: The rigid ball of the ball pushes (``pushlab.world.push_delivery``).
BALL_MASS_KG = 2.0
BALL_GAP_M = 0.03  # the ball starts this far from the trunk's bumper, along the push line
#: The ball's rebound speed over its impact speed (relative to the trunk), so that it delivers
#: ``BALL_MASS_KG * speed * (1 + BALL_REBOUND)``: measured on the bumper at 0 deg, standing robot,
#: each level's mid speed (0.093 .. 0.109). Aimed at the trunk's COM, it hits at the COM's height.
BALL_REBOUND = 0.10
BALL_PARK_AFTER_S = 0.3  # the ball is parked again this long after launch

PUSH_LEVELS: dict[PushLevel, BallLevel] = {
    PushLevel.LOW: BallLevel(PushLevel.LOW, 1.5, 2.0),
    PushLevel.MEDIUM: BallLevel(PushLevel.MEDIUM, 3.0, 3.5),
    PushLevel.MEDIUM_HIGH: BallLevel(PushLevel.MEDIUM_HIGH, 4.5, 5.0),
    PushLevel.HIGH: BallLevel(PushLevel.HIGH, 6.5, 7.0),
}
#: The level names as plain strings (pydantic ``Literal`` choices, argparse choices).
PUSH_LEVEL_NAMES: tuple[str, ...] = tuple(level.value for level in PUSH_LEVELS)
#: Duration of the exact-impulse push mode (a constant force on the trunk over this window).
IMPULSE_WINDOW_S = 0.05


def every_core() -> int:
    """The local processes a sweep (dataset, boundary, push table, map) uses by default: one per core."""
    return os.cpu_count() or 1
