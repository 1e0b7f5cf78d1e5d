"""Moving a resumed segment's plan to where, and how, the robot stands.

A controller core plans its walk in its estimator's own frame, which starts with the feet's
midpoint at the origin and zero yaw (``pushlab.control.estimation.estimator``). When control is
handed back after a lost controller, the sim starts a new segment whose ``origin`` is
``[x, y, yaw]``: the midpoint of the feet and their mean heading, so a fresh core's frame is the
segment frame. The core's input needs no shifting: the sensor readings are all body-frame
(joint encoders, the pelvis IMU, the ankle force/torque sensors in the foot frames). Its output
is mapped back to the world: the Cartesian references and the estimate telemetry (positions
rotated by ``yaw`` about z and moved by ``[x, y]``, velocities rotated, the base orientation
pre-multiplied by the rotation of ``yaw``). Segment 0 has ``origin == [0, 0, 0]`` and is passed
through untouched.
"""

from __future__ import annotations

import math
from dataclasses import replace

from pushlab.state import JointCommand


def is_zero(origin: list[float]) -> bool:
    return all(v == 0.0 for v in origin)


class Frame:
    """The planar transform segment frame -> world given by ``origin = [x, y, yaw]``."""

    def __init__(self, origin: list[float]):
        self.ox, self.oy = float(origin[0]), float(origin[1])
        self.yaw = float(origin[2]) if len(origin) > 2 else 0.0
        self.c, self.s = math.cos(self.yaw), math.sin(self.yaw)

    def vec_out(self, v: list[float]) -> list[float]:
        """A segment-frame vector (x, y[, z...]) in the world (rotation only)."""
        x, y = v[0], v[1]
        return [self.c * x - self.s * y, self.s * x + self.c * y, *v[2:]]

    def pos_out(self, p: list[float]) -> list[float]:
        x, y = self.vec_out(p)[:2]
        return [x + self.ox, y + self.oy, *p[2:]]

    def quat_out(self, q: list[float]) -> list[float]:
        """``q`` (w, x, y, z) pre-multiplied by the rotation of ``yaw`` about z."""
        hw, hz = math.cos(self.yaw / 2.0), math.sin(self.yaw / 2.0)
        w, x, y, z = q
        return [hw * w - hz * z, hw * x - hz * y, hw * y + hz * x, hw * z + hz * w]


def unshift_command(c: JointCommand, origin: list[float]) -> JointCommand:
    """``c``'s Cartesian references and estimate telemetry back in the world frame."""
    f = Frame(origin)
    return replace(
        c,
        zmp_ref=f.pos_out(c.zmp_ref),
        com_ref=f.pos_out(c.com_ref),
        est_base_pos=f.pos_out(c.est_base_pos),
        est_base_quat=f.quat_out(c.est_base_quat),
        est_base_linvel=f.vec_out(c.est_base_linvel),
        est_com=f.pos_out(c.est_com),
        est_com_vel=f.vec_out(c.est_com_vel),
        est_zmp=None if c.est_zmp is None else f.pos_out(c.est_zmp),
    )
