"""Rates, gaits and push levels: the tunable facts of pushlab, each defined once."""

from __future__ import annotations

from dataclasses import dataclass, replace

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

    def with_speed_limits(self, **kw) -> Gait:
        return replace(self, **kw)


GAITS: dict[str, Gait] = {
    "normal": Gait("normal", hip_height=0.60),
    "crouch1": Gait("crouch1", hip_height=0.58),
    "crouch2": Gait("crouch2", hip_height=0.56),
    "crouch3": Gait("crouch3", hip_height=0.54),
    "crouch4": Gait("crouch4", hip_height=0.52),
}
GAIT_NAMES: tuple[str, ...] = tuple(GAITS)


@dataclass(frozen=True)
class PushLevel:
    """A named push: a ball of ``ball_mass`` kg launched at a speed drawn from the range."""

    name: str
    speed_min: float  # m/s
    speed_max: float  # m/s


BALL_MASS_KG = 2.0
BALL_START_DISTANCE_M = 0.25  # from the trunk surface, along the push direction
BALL_HEIGHT_ABOVE_HIP_M = 0.25  # where on the torso the ball hits
BALL_PARK_AFTER_S = 0.3  # the ball is parked again this long after launch

PUSH_LEVELS: dict[str, PushLevel] = {
    "low": PushLevel("low", 1.5, 2.0),
    "medium": PushLevel("medium", 3.0, 3.5),
    "medium-high": PushLevel("medium-high", 4.5, 5.0),
    "high": PushLevel("high", 6.5, 7.0),
}
PUSH_LEVEL_NAMES: tuple[str, ...] = tuple(PUSH_LEVELS)
#: Duration of the exact-impulse push mode (a constant force on the trunk over this window).
IMPULSE_WINDOW_S = 0.05
