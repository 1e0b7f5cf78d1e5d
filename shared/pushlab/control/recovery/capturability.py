"""Analytic push-recovery bounds of the linear inverted pendulum (DESIGN.md, "ground truth").

omega = sqrt(g / z_c); capture point xi = x + xdot / omega.
- Ankle: the capture point may move as far as the CoP can, r (sole edge from the nominal CoP):
  dv = omega r.
- Hip: a bang-bang torque +tau for T1 then -tau for T1 moves the effective pivot by tau / (m g)
  and adds (tau / (m g)) (1 - exp(-omega T1))^2 of capture-point distance; the torso range
  limits T1: theta_max = tau T1^2 / I_torso.
- Steps: d_0 = r, d_N = (d_(N-1) + l_max - r) exp(-omega dt_s) + r, d_inf = r + l_max / (exp(omega dt_s) - 1).
While walking the capture point already sits at xi_nominal(phase) ahead of the stance sole, so
the largest recoverable velocity change at that phase is omega (d - (xi_nominal - p_stance)).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from pushlab import robot
from pushlab.config import GRAVITY, SAFE_MARGIN_M

#: Recovery-step limits of the shipped robot (leg reach and swing speed).
MAX_STEP_LENGTH_M = 0.30  # sagittal, from the stance sole centre
MAX_STEP_LATERAL_M = 0.28  # lateral, from the stance sole centre (outward): the far leg still reaches under the trunk
MIN_STEP_TIME_S = 0.30  # lift-off to touch-down of a recovery step
#: Forward trunk pitch the hip strategy may use (the hip pitch range allows much more).
TORSO_RANGE_RAD = 0.25


@dataclass(frozen=True)
class Bounds:
    """Capture-point distances (m) and the velocity changes (m/s) they allow, for one direction."""

    omega: float
    r: float  # CoP reach from the nominal CoP in the push direction
    hip_extra: float  # capture-point distance the hip strategy adds
    hip_t1: float  # the hip strategy's T1 at full torque
    d_step1: float
    d_step_inf: float

    def dv(self, distance: float, offset: float = 0.0) -> float:
        """Velocity change that moves the capture point ``distance`` minus its phase ``offset``."""
        return self.omega * max(0.0, distance - offset)

    def as_dv(self, offset: float = 0.0) -> dict[str, float]:
        return {
            "ankle": self.dv(self.r, offset),
            "hip": self.dv(self.r + self.hip_extra, offset),
            "step1": self.dv(self.d_step1, offset),
            "step_inf": self.dv(self.d_step_inf, offset),
        }

    def to_dict(self) -> dict:
        return asdict(self)


def cop_reach(angle_deg: float, double_support: bool, step_width: float) -> float:
    """How far the CoP can move from the nominal one in a direction, keeping the safe margin."""
    g = robot.geometry()
    a = math.radians(angle_deg)
    half_l = g.sole_half_length - SAFE_MARGIN_M
    half_w = g.sole_half_width - SAFE_MARGIN_M + (step_width / 2.0 if double_support else 0.0)
    c, s = abs(math.cos(a)), abs(math.sin(a))
    return min(half_l / c if c > 1e-9 else math.inf, half_w / s if s > 1e-9 else math.inf)


def hip_capacity(omega: float, torque: float, inertia: float, mass: float, theta_max: float = TORSO_RANGE_RAD):
    """(capture-point distance, T1) of the bang-bang hip strategy at full torque."""
    t1 = math.sqrt(theta_max * inertia / torque)
    return torque / (mass * GRAVITY) * (1.0 - math.exp(-omega * t1)) ** 2, t1


def hip_t1_for(distance: float, omega: float, torque: float, mass: float, t1_max: float) -> float:
    """T1 that makes the hip strategy add ``distance`` of capture point (capped at ``t1_max``)."""
    frac = math.sqrt(max(distance, 0.0) * mass * GRAVITY / torque)
    if frac >= 1.0:
        return t1_max
    return min(t1_max, -math.log(1.0 - frac) / omega)


def step_distance(n: int | float, r: float, omega: float, l_max: float, dt_s: float) -> float:
    """d_N of N-step capturability (n = inf for the limit)."""
    if n == math.inf:
        return r + l_max / (math.exp(omega * dt_s) - 1.0)
    d = r
    for _ in range(int(n)):
        d = (d + l_max - r) * math.exp(-omega * dt_s) + r
    return d


def bounds(z_c: float, angle_deg: float = 0.0, double_support: bool = True, step_width: float = 0.18) -> Bounds:
    """The analytic bounds of the shipped robot for a push acting at ``angle_deg``."""
    g = robot.geometry()
    omega = math.sqrt(GRAVITY / z_c)
    r = cop_reach(angle_deg, double_support, step_width)
    a = math.radians(angle_deg)
    hip_limit = g.torque_limits[robot.joint_index("left_hip_pitch")]
    roll_limit = g.torque_limits[robot.joint_index("left_hip_roll")]
    # torque about the push's horizontal axis, from the hips of the legs in contact
    n_legs = 2 if double_support else 1
    torque = n_legs * math.hypot(hip_limit * math.cos(a), roll_limit * math.sin(a))
    hip_extra, t1 = hip_capacity(omega, torque, g.trunk_inertia_pitch, g.mass)
    l_max = math.hypot(MAX_STEP_LENGTH_M * math.cos(a), MAX_STEP_LATERAL_M * math.sin(a))
    return Bounds(
        omega=omega,
        r=r,
        hip_extra=hip_extra,
        hip_t1=t1,
        d_step1=step_distance(1, r, omega, l_max, MIN_STEP_TIME_S),
        d_step_inf=step_distance(math.inf, r, omega, l_max, MIN_STEP_TIME_S),
    )
