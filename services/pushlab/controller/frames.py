"""Moving a resumed segment's plan to where, and how, the robot stands.

A controller core plans its walk from the world origin, heading +x. When control is handed back
after a lost controller, the sim starts a new segment whose ``origin`` is ``[x, y, yaw]``: the
midpoint of the feet and their mean heading. The core then sees every state in that frame
(positions, velocities and orientation rotated by ``-yaw`` about z after subtracting the
midpoint; body-frame IMU readings and joint angles unchanged), and its Cartesian references are
mapped back to the world. Segment 0 has ``origin == [0, 0, 0]`` and is passed through untouched.
"""

from __future__ import annotations

import math
from dataclasses import replace

from pushlab.state import JointCommand, RobotState


def is_zero(origin: list[float]) -> bool:
    return all(v == 0.0 for v in origin)


class Frame:
    """The planar transform world -> segment frame given by ``origin = [x, y, yaw]``."""

    def __init__(self, origin: list[float]):
        self.ox, self.oy = float(origin[0]), float(origin[1])
        self.yaw = float(origin[2]) if len(origin) > 2 else 0.0
        self.c, self.s = math.cos(self.yaw), math.sin(self.yaw)

    def vec_in(self, v: list[float]) -> list[float]:
        """A world vector (x, y[, z...]) in the segment frame (rotation only)."""
        x, y = v[0], v[1]
        return [self.c * x + self.s * y, -self.s * x + self.c * y, *v[2:]]

    def pos_in(self, p: list[float]) -> list[float]:
        return self.vec_in([p[0] - self.ox, p[1] - self.oy, *p[2:]])

    def pos_out(self, p: list[float]) -> list[float]:
        x, y = p[0], p[1]
        return [self.c * x - self.s * y + self.ox, self.s * x + self.c * y + self.oy, *p[2:]]

    def quat_in(self, q: list[float]) -> list[float]:
        """``q`` (w, x, y, z) pre-multiplied by the rotation of ``-yaw`` about z."""
        hw, hz = math.cos(-self.yaw / 2.0), math.sin(-self.yaw / 2.0)
        w, x, y, z = q
        return [hw * w - hz * z, hw * x - hz * y, hw * y + hz * x, hw * z + hz * w]


def shift_state(s: RobotState, origin: list[float]) -> RobotState:
    """``s`` seen in the segment frame ``origin``."""
    f = Frame(origin)
    return replace(
        s,
        base_pos=f.pos_in(s.base_pos),
        base_quat=f.quat_in(s.base_quat),
        base_linvel=f.vec_in(s.base_linvel),
        base_angvel=f.vec_in(s.base_angvel),
        com=f.pos_in(s.com),
        com_vel=f.vec_in(s.com_vel),
        foot_pos=[f.pos_in(p) for p in s.foot_pos],
        foot_yaw=[y - f.yaw for y in s.foot_yaw],
        zmp=None if s.zmp is None else f.pos_in(s.zmp),
        foot_cop=[None if c is None else f.pos_in(c) for c in s.foot_cop],
    )


def unshift_command(c: JointCommand, origin: list[float]) -> JointCommand:
    """``c``'s Cartesian references back in the world frame."""
    f = Frame(origin)
    return replace(c, zmp_ref=f.pos_out(c.zmp_ref), com_ref=f.pos_out(c.com_ref))

