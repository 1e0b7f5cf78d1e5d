"""The hip strategy: the paper's bang-bang trunk torque, then its Algorithm 1 hip stiffness recovery.

Z_hip(w) = tau a(w) - 2 tau a(w - T1) + tau a(w - T2), T2 = 2 T1, about the pitch axis against the
push's forward component, through the hips of the loaded legs. Algorithm 1, as we read its
intent: on a detected push with ground contact the hip takes its current angle as target with
minimum stiffness; each tick the stiffness rises by a step while the hip angle stays inside
[min, max] and the stiffness is at most its maximum; otherwise the target and the stiffness
return to their initial values (the gait's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pushlab import robot
from pushlab.control.posture import HIP_PITCH, HIP_ROLL, LEG_SLICE
from pushlab.control.recovery.capturability import TORSO_RANGE_RAD, hip_capacity, hip_t1_for
from pushlab.vocabulary import Support


@dataclass(frozen=True)
class HipPlan:
    """A hip action: the bang-bang's torque magnitude (N m) and half-period T1 (s) along a push."""

    direction: tuple[float, float]  # unit capture-point error direction at the decision
    torque: float
    t1: float


def hip_plan(omega: float, need: float, torque_limit: float, inertia: float, mass: float,
             direction: np.ndarray) -> HipPlan:
    """The hip action that adds ``need`` metres of capture point (as much as it can)."""
    _, t1_max = hip_capacity(omega, torque_limit, inertia, mass)
    t1 = hip_t1_for(need, omega, torque_limit, mass, t1_max)
    return HipPlan((float(direction[0]), float(direction[1])), torque_limit, t1)


def full_hip_plan(omega: float, torque_limit: float, inertia: float, mass: float, direction: np.ndarray) -> HipPlan:
    """The largest hip action the torso range allows (the level policy's hip)."""
    _, t1 = hip_capacity(omega, torque_limit, inertia, mass)
    return HipPlan((float(direction[0]), float(direction[1])), torque_limit, t1)


@dataclass
class HipStrategy:
    """The running hip action: its torque profile and the Algorithm 1 stiffness ramp."""

    kp_min: float = 150.0  # N m / rad
    kp_step: float = 8.0  # additive and multiplicative stiffness steps per tick (about 0.08 s to the top)
    kp_growth: float = 1.25
    kp_max: float = 5000.0
    t_start: float = math.nan
    t1: float = 0.0
    torque: np.ndarray = field(default_factory=lambda: np.zeros(2))  # trunk torque about (x, y)
    kp: float = math.nan
    active: bool = False
    capture: np.ndarray | None = None  # every joint's deviation from the gait's targets at the start

    def start(self, t: float, plan: HipPlan) -> None:
        self.t_start, self.t1, self.active = t, plan.t1, True
        # The trunk is thrown back against the push's forward component (about -y for a forward
        # push), about the pitch axis only: with stiff ankles the hip torque reaches the floor
        # through the stance sole and the trunk's mass moves back over the feet.
        self.torque = np.array([0.0, -plan.torque * plan.direction[0]])
        self.kp = self.kp_min
        self.capture = None  # taken on the next tick, against that tick's gait targets

    def trunk_torque(self, t: float) -> np.ndarray:
        """Z_hip(w) = tau a(w) - 2 tau a(w - T1) + tau a(w - T2) with T2 = 2 T1."""
        w = t - self.t_start
        if not self.active or w < 0.0 or w >= 2.0 * self.t1:
            return np.zeros(2)
        return self.torque if w < self.t1 else -self.torque

    def stiffness(self, t: float, hip_angle_dev: np.ndarray, limit: float = TORSO_RANGE_RAD * 1.5) -> float | None:
        """Algorithm 1: this tick's hip stiffness, or None once the gait's is back (the action ends)."""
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

    def apply(self, t: float, q, support: Support, q_des: np.ndarray, kp: np.ndarray, tau_ff: np.ndarray) -> None:
        """This tick's torque through the loaded hips, their stiffness and Algorithm 1's target."""
        legs = [leg for leg in robot.LEGS if support in (Support.DOUBLE, leg)]
        torque = self.trunk_torque(t)
        q = np.asarray(q)
        devs = np.array([q[LEG_SLICE[leg].start + HIP_PITCH] - q_des[LEG_SLICE[leg].start + HIP_PITCH] for leg in legs])
        k_hip = self.stiffness(t, devs)
        if k_hip is None:
            return
        if self.capture is None:
            self.capture = q - q_des
        progress = (k_hip - self.kp_min) / (self.kp_max - self.kp_min)
        for leg in legs:
            s0 = LEG_SLICE[leg].start
            for j, axis in ((HIP_ROLL, 0), (HIP_PITCH, 1)):
                tau_ff[s0 + j] -= torque[axis] / len(legs)
                kp[s0 + j] = min(kp[s0 + j], k_hip)
                # Algorithm 1's target, "the current hip angle": the gait's target plus the hip's
                # deviation at the push, fading out as the stiffness rises back
                q_des[s0 + j] += (1.0 - progress) * self.capture[s0 + j]
