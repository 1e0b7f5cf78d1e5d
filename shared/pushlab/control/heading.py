"""Heading control: the trunk and the footholds stay on the plan's heading (yaw 0) after a slip."""

from __future__ import annotations

import numpy as np

from pushlab import robot
from pushlab.control.footsteps import other
from pushlab.control.frames import trunk_yaw
from pushlab.control.posture import HIP_YAW, LEG_SLICE
from pushlab.control.tuning import HEADING_SMOOTH_S
from pushlab.vocabulary import Support


class HeadingControl:
    """Hip yaw offsets that turn the trunk back and land the swing sole along the path.

    Single support: the stance hip turns the trunk back (proportional to its yaw) and the swinging
    hip moves from where it lifted off to minus the trunk's yaw, so the sole lands pointing along
    the path. Double support holds both (the soles fix the trunk's yaw). The offsets are smoothed
    so no phase change steps a hip.
    """

    def __init__(self, gain: float, dt: float):
        self.gain = gain
        self.blend = min(1.0, dt / HEADING_SMOOTH_S)
        self.yaw_cmd = {leg: 0.0 for leg in robot.LEGS}
        self.yaw_liftoff = {leg: 0.0 for leg in robot.LEGS}  # each hip's offset when its leg lifted off

    def apply(self, base_quat, support: Support, swing_progress: float, q_des: np.ndarray) -> None:
        yaw = trunk_yaw(base_quat)
        for leg in robot.LEGS:
            if support == Support.DOUBLE:
                target = self.yaw_cmd[leg]
            elif support == leg:
                target = self.gain * yaw
            else:
                target = (1.0 - swing_progress) * self.yaw_liftoff[leg] - swing_progress * self.gain * yaw
            if support != other(leg):
                self.yaw_liftoff[leg] = self.yaw_cmd[leg]
            self.yaw_cmd[leg] += self.blend * (target - self.yaw_cmd[leg])
            q_des[LEG_SLICE[leg].start + HIP_YAW] += self.yaw_cmd[leg]
