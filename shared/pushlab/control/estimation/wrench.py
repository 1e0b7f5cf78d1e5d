"""The ground's push on a foot, from the ankle force/torque sensor.

The sensor reads the wrench the ankle exerts on the foot at the ankle point, in the foot frame.
The foot's own weight hangs below it (its acceleration is neglected), so the ground reaction is
``F = -f - m_foot g`` and its moment about the ankle ``M = -tau - c_foot x m_foot g``. With the
sole ``depth`` below the ankle, the centre of pressure on the sole plane is
``p_x = -(M_y + depth F_x) / F_z`` and ``p_y = (M_x - depth F_y) / F_z`` (foot frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pushlab import robot
from pushlab.config import GRAVITY
from pushlab.control.vec3 import Mat3, Vec3, mat_vec

#: Below this normal force (N) a sole's centre of pressure is not defined.
MIN_COP_FORCE_N = 20.0


@dataclass(frozen=True)
class FootModel:
    """What the estimator knows of a foot below its sensor."""

    mass: float  # kg
    com: np.ndarray  # foot COM in the foot frame, m
    depth: float  # sole plane below the ankle point, m

    @cached_property
    def com_xyz(self) -> Vec3:
        return (float(self.com[0]), float(self.com[1]), float(self.com[2]))


def foot_model() -> FootModel:
    m = robot.load_model()
    body = m.body(robot.FOOT_BODIES[robot.LEGS[0]])
    return FootModel(float(body.mass[0]), np.array(body.ipos, dtype=float), robot.geometry().ankle_height)


def ground_reaction(foot: FootModel, force, torque, foot_to_world: Mat3) -> tuple[Vec3, Vec3 | None]:
    """(world force, CoP in the foot frame on the sole plane or None), ``foot_to_world`` a
    row-major 9-tuple.

    Hot path (two feet a control tick): plain floats (``control.vec3``)."""
    weight = -GRAVITY * foot.mass
    r = foot_to_world
    gx, gy, gz = r[6] * weight, r[7] * weight, r[8] * weight  # R.T @ (0, 0, -m g)
    fx, fy, fz = -force[0] - gx, -force[1] - gy, -force[2] - gz
    cx, cy, cz = foot.com_xyz
    mx, my = -torque[0] - (cy * gz - cz * gy), -torque[1] - (cz * gx - cx * gz)
    world = mat_vec(r, (fx, fy, fz))
    if world[2] < MIN_COP_FORCE_N or fz <= 0.0:
        return world, None
    return world, (-(my + foot.depth * fx) / fz, (mx - foot.depth * fy) / fz, -foot.depth)
