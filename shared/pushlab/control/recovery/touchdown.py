"""A capture step's compliant touchdown: the landing sole meets the floor slowly and its force stays bounded.

A capture step's swing is planned from the trunk's target, but a pushed robot tips: its swing sole
can meet the floor far earlier than planned, descending several times faster than the profile
(measured: 0.54 m/s at a third of the swing left, on the sole's edge, 0.86 kN), and a stiff leg
driven to its target after touchdown lifted the whole robot off the floor (the other sole landed
again at 0.7-0.8 kN). On the landing leg, from the estimate only (the estimated sole height and
the ankle F/T's normal force):

- in the air (sensed force below ``TOUCHDOWN_CONTACT`` times the weight), a landing-speed
  governor: the sole's target rises at ``TOUCHDOWN_GOVERNOR_GAIN`` times the speed by which the
  estimated sole descends faster than ``TOUCHDOWN_SPEED_MPS`` plus its height over
  ``TOUCHDOWN_APPROACH_S`` (the allowed descent slows to the landing speed at the floor);
- compliant gains: from ``TOUCHDOWN_SOFT_FROM`` of the swing until ``TOUCHDOWN_COMPLIANT_S``
  after its end (it landed, or its time ran out; and the sole is estimated down), the knee, hip
  pitch and ankle pitch stiffness and damping at ``TOUCHDOWN_KP_SCALE``, back to full over
  ``TOUCHDOWN_RESTIFFEN_S`` (the damping couples the leg's mass into the impact);
- in that compliant phase, a force-limiting admittance: the target rises at
  ``TOUCHDOWN_ADMITTANCE`` m/s per newton of sensed force above ``TOUCHDOWN_YIELD_FROM`` times the
  weight.

The target offset is one (rising at most ``TOUCHDOWN_MAX_RISE_MPS``, by at most
``TOUCHDOWN_MAX_YIELD_M``); it leaks away (``TOUCHDOWN_LEAK_S``) while neither loop pushes it, so
the leg regains its length.
"""

from __future__ import annotations

import math

import numpy as np

from pushlab import robot
from pushlab.control.footsteps import Phase, other
from pushlab.control.posture import ANKLE_PITCH, HIP_PITCH, KNEE, LEG_SLICE
from pushlab.control.tuning import (
    TOUCHDOWN_ADMITTANCE,
    TOUCHDOWN_AIRBORNE_M,
    TOUCHDOWN_AIRBORNE_S,
    TOUCHDOWN_APPROACH_S,
    TOUCHDOWN_COMPLIANT_S,
    TOUCHDOWN_CONTACT,
    TOUCHDOWN_GOVERNOR_GAIN,
    TOUCHDOWN_KP_SCALE,
    TOUCHDOWN_LEAK_S,
    TOUCHDOWN_MAX_RISE_MPS,
    TOUCHDOWN_MAX_YIELD_M,
    TOUCHDOWN_RESTIFFEN_S,
    TOUCHDOWN_SOFT_FROM,
    TOUCHDOWN_SPEED_MPS,
    TOUCHDOWN_YIELD_FROM,
)


class TouchdownCompliance:
    """The landing leg of the running (or just landed) capture step: its target offset and stiffness."""

    def __init__(self, dt: float, weight_n: float):
        self.dt = dt
        self.limit_n = TOUCHDOWN_YIELD_FROM * weight_n
        self.contact_n = TOUCHDOWN_CONTACT * weight_n  # a sole carrying this is down: no more governing
        self.leg: str | None = None
        self.until = -math.inf  # the compliant phase ends then
        self.ended = -math.inf  # the last tick of the capture swing
        self.dz = 0.0  # the landing sole's target raised by this, m
        self.scale = 1.0  # the landing leg's knee, hip pitch and ankle pitch gains times this
        self._z_prev: float | None = None  # the estimated landing sole height of the last tick

    def update(self, t: float, ph: Phase, foot_force: list[float], foot_pos: list,
               soles: dict[str, np.ndarray]) -> None:
        """``tick`` from the estimate's sole forces and positions, then the landing sole's target in
        ``soles`` (leg -> x y z) raised by the offset."""
        self.tick(t, ph, foot_force, [p[2] for p in foot_pos])
        if self.leg is not None:
            soles[self.leg][2] += self.dz

    def soften(self, kp: np.ndarray, kd: list[float]) -> tuple[np.ndarray, list[float]]:
        """(``kp``, ``kd``: both legs' stiffness and damping) with the landing leg's knee, hip pitch
        and ankle pitch times ``scale`` (``kp`` in place, ``kd`` a copy; ``kd`` itself when stiff)."""
        if self.leg is None or self.scale >= 1.0:
            return kp, kd
        kd = list(kd)
        s0 = LEG_SLICE[self.leg].start
        for j in (HIP_PITCH, KNEE, ANKLE_PITCH):
            kp[s0 + j] *= self.scale
            kd[s0 + j] *= self.scale
        return kp, kd

    def tick(self, t: float, ph: Phase, foot_force: list[float], foot_z: list[float]) -> None:
        """This tick's offset from the phase running at ``t``, the sensed normal forces and the
        estimated sole heights [left, right]."""
        swinging = ph.kind == "single" and ph.recovery
        if swinging:
            leg = other(ph.stance)
            if leg != self.leg:
                self.dz, self._z_prev = 0.0, None
            self.leg = leg
            self.ended = t
        if self.leg is None:
            return
        i = robot.LEGS.index(self.leg)
        z = float(foot_z[i])
        if swinging or (z > TOUCHDOWN_AIRBORNE_M and t - self.ended < TOUCHDOWN_AIRBORNE_S):
            self.until = t + TOUCHDOWN_COMPLIANT_S  # compliant until this long after the sole is down
        active = swinging or t < self.until
        if active:
            soft = not swinging or t - ph.t0 >= TOUCHDOWN_SOFT_FROM * ph.duration
            self.scale = TOUCHDOWN_KP_SCALE if soft else 1.0
        else:  # the stiffness back over TOUCHDOWN_RESTIFFEN_S (a step kicked the sagged leg)
            self.scale = min(1.0, self.scale + (1.0 - TOUCHDOWN_KP_SCALE) * self.dt / TOUCHDOWN_RESTIFFEN_S)
        push = 0.0
        if active and self._z_prev is not None:
            if foot_force[i] < self.contact_n:  # in the air: the landing speed
                descent = (self._z_prev - z) / self.dt
                allowed = TOUCHDOWN_SPEED_MPS + max(z, 0.0) / TOUCHDOWN_APPROACH_S
                push = TOUCHDOWN_GOVERNOR_GAIN * max(0.0, descent - allowed)
            push += TOUCHDOWN_ADMITTANCE * max(0.0, foot_force[i] - self.limit_n)
            push = min(push, TOUCHDOWN_MAX_RISE_MPS)  # an estimate's jump moves the target no further
        self._z_prev = z
        if push > 0.0:
            self.dz = min(TOUCHDOWN_MAX_YIELD_M, self.dz + push * self.dt)
        else:
            self.dz -= self.dz * self.dt / TOUCHDOWN_LEAK_S
        if not active and self.scale >= 1.0 and self.dz < 1e-5:
            self.leg, self.dz, self._z_prev = None, 0.0, None
