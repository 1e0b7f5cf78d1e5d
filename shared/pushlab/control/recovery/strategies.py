"""Push recovery: detection, and the paper's ankle, hip and step strategies.

- Detection: the pelvis accelerometer (the paper's sensor) jumps away from the acceleration the
  pattern expects, or the capture point runs away from the pattern's.
- Ankle strategy: the pattern generator restarts from the measured COM state, so the preview
  servo plans the ZMP shift inside the sole that brings the capture point back (the ankle torque
  that realises it is the paper's delta_theta_ankle bias, through the joint servos).
- Hip strategy: the paper's bang-bang hip torque Z_hip = tau a(w) - 2 tau a(w - T1) + tau a(w - T2),
  T2 = 2 T1, about the pitch axis against the push's forward component, then the paper's
  Algorithm 1 hip stiffness controller brings the trunk back upright.
- Step strategy: a step inserted at the predicted capture point (any phase, no leg crossing),
  repeated while one step is not enough.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pushlab.control.recovery.capturability import (
    MAX_STEP_LATERAL_M,
    MAX_STEP_LENGTH_M,
    TORSO_RANGE_RAD,
    hip_capacity,
    hip_t1_for,
)

STRATEGY_RANK = {"walk": 0, "ankle": 1, "hip": 2, "step": 3}
#: The strategy a predicted push level asks for (the level policy, instead of the analytic bounds).
LEVEL_STRATEGY = {"low": "ankle", "medium": "hip", "medium-high": "step", "high": "step"}
#: Detection thresholds (documented in the README; false detections are tested over 60 s walks).
ACCEL_THRESHOLD = 6.0  # m/s^2 of horizontal pelvis acceleration beyond the pattern's
CP_THRESHOLD_M = 0.04  # capture-point error against the pattern
CP_GROWTH_MPS = 0.15  # ... and growing at least this fast
DETECT_REFRACTORY_S = 0.6
MIN_LATERAL_GAP_M = 0.13  # the swing sole centre stays this far to its own side of the stance sole


def strategies_allowed(strategy_set: str) -> set[str]:
    return {"none": set(), "ankle": {"ankle"}, "ankle+hip": {"ankle", "hip"}}.get(
        strategy_set, {"ankle", "hip", "step"}
    )


@dataclass
class PushDetector:
    dt: float
    accel_threshold: float = ACCEL_THRESHOLD
    cp_threshold: float = CP_THRESHOLD_M
    last_detection_t: float = -math.inf
    _last_err: float = 0.0
    detections: list[float] = field(default_factory=list)

    def update(
        self, t: float, accel_h: np.ndarray, accel_ref_h: np.ndarray, cp_err: np.ndarray, recovering: bool = False
    ) -> bool:
        """True on the tick a push is detected (while recovering, only a new acceleration jump counts)."""
        err = float(np.hypot(*cp_err))
        growth = (err - self._last_err) / self.dt
        self._last_err = err
        if t - self.last_detection_t < DETECT_REFRACTORY_S:
            return False
        jump = float(np.hypot(*(accel_h - accel_ref_h)))
        # the capture point running away: far from the pattern's and moving further
        runaway = not recovering and err > self.cp_threshold and growth > CP_GROWTH_MPS
        if jump > self.accel_threshold or runaway:
            self.last_detection_t = t
            self.detections.append(t)
            return True
        return False


@dataclass
class HipStrategy:
    """Bang-bang trunk torque followed by the paper's Algorithm 1 stiffness recovery.

    Algorithm 1, as we read its intent: on a detected push with ground contact the hip takes its
    current angle as target with minimum stiffness; each tick the stiffness rises by a step while
    the hip angle stays inside [min, max] and the stiffness is at most its maximum; otherwise the
    target and the stiffness return to their initial values (the gait's).
    """

    kp_min: float = 150.0
    kp_step: float = 8.0  # additive and multiplicative stiffness steps per tick (about 0.08 s to the top)
    kp_growth: float = 1.25
    kp_max: float = 5000.0
    t_start: float = math.nan
    t1: float = 0.0
    torque: np.ndarray = field(default_factory=lambda: np.zeros(2))  # trunk torque about (x, y)
    kp: float = math.nan
    target_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))  # hip (roll, pitch) offsets
    active: bool = False

    def start(self, t: float, direction: np.ndarray, torque: float, t1: float) -> None:
        self.t_start, self.t1, self.active = t, t1, True
        # Throw the trunk back against the push's forward component (about -y for a forward
        # push): with stiff ankles the hip torque reaches the floor through the stance sole, and
        # the trunk's mass moves back over the feet. Measured on this robot: the opposite sign
        # (leaning into the push) lets the capture point run further, and rolling the trunk
        # against a sideways component too lowered the lateral boundary (0.20 against 0.22 m/s).
        self.torque = np.array([0.0, -torque * direction[0]])
        self.kp = self.kp_min
        self.target_offset = np.zeros(2)

    def trunk_torque(self, t: float) -> np.ndarray:
        """Z_hip(w) = tau a(w) - 2 tau a(w - T1) + tau a(w - T2) with T2 = 2 T1."""
        w = t - self.t_start
        if not self.active or w < 0.0 or w >= 2.0 * self.t1:
            return np.zeros(2)
        return self.torque if w < self.t1 else -self.torque

    def stiffness(self, t: float, hip_angle_dev: np.ndarray, limit: float = TORSO_RANGE_RAD * 1.5):
        """Algorithm 1: (kp, in_progress). The stiffness ramps up once the bang-bang has ended."""
        if not self.active:
            return None
        if t - self.t_start < 2.0 * self.t1:
            return self.kp_min
        inside = bool(np.all(np.abs(hip_angle_dev) <= limit))
        if inside and self.kp <= self.kp_max:
            self.kp = self.kp * self.kp_growth + self.kp_step
            return min(self.kp, self.kp_max)
        self.active = False  # reset target and stiffness to the gait's
        return None


def hip_plan(omega: float, need: float, torque_limit: float, inertia: float, mass: float) -> tuple[float, float]:
    """(torque, T1) of a hip action that adds ``need`` metres of capture point (as much as it can)."""
    _, t1_max = hip_capacity(omega, torque_limit, inertia, mass)
    return torque_limit, hip_t1_for(need, omega, torque_limit, mass, t1_max)


def capture_step_target(desired: np.ndarray, stance: np.ndarray, swing_leg: str) -> np.ndarray:
    """The desired foothold limited to the leg's reach, never crossing over the stance sole."""
    side = 1.0 if swing_leg == "left" else -1.0
    dx = min(MAX_STEP_LENGTH_M, max(-0.7 * MAX_STEP_LENGTH_M, float(desired[0] - stance[0])))
    lateral = min(MAX_STEP_LATERAL_M, max(MIN_LATERAL_GAP_M, side * float(desired[1] - stance[1])))
    return np.array([stance[0] + dx, stance[1] + side * lateral])
