"""The ground's push on a foot, from the ankle force/torque sensor.

The sensor reads the wrench the ankle exerts on the foot at the ankle point, in the foot frame.
The foot's own weight hangs below it (its acceleration is neglected), so the ground reaction is
``F = -f - m_foot g`` and its moment about the ankle ``M = -tau - c_foot x m_foot g``. With the
sole ``depth`` below the ankle, the centre of pressure on the sole plane is
``p_x = -(M_y + depth F_x) / F_z`` and ``p_y = (M_x - depth F_y) / F_z`` (foot frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pushlab import robot
from pushlab.config import GRAVITY

#: Below this normal force (N) a sole's centre of pressure is not defined.
MIN_COP_FORCE_N = 20.0


@dataclass(frozen=True)
class FootModel:
    """What the estimator knows of a foot below its sensor."""

    mass: float  # kg
    com: np.ndarray  # foot COM in the foot frame, m
    depth: float  # sole plane below the ankle point, m


def foot_model() -> FootModel:
    m = robot.load_model()
    body = m.body(robot.FOOT_BODIES[robot.LEGS[0]])
    return FootModel(float(body.mass[0]), np.array(body.ipos, dtype=float), robot.geometry().ankle_height)


def ground_reaction(foot: FootModel, force, torque, foot_to_world: np.ndarray):
    """(world force (3,), CoP in the foot frame on the sole plane (3,) or None)."""
    g_foot = foot_to_world.T @ np.array([0.0, 0.0, -GRAVITY * foot.mass])
    f = -np.asarray(force, dtype=float) - g_foot
    c = foot.com
    moment = -np.asarray(torque, dtype=float) - np.array(
        (c[1] * g_foot[2] - c[2] * g_foot[1], c[2] * g_foot[0] - c[0] * g_foot[2], c[0] * g_foot[1] - c[1] * g_foot[0]))
    world = foot_to_world @ f
    if world[2] < MIN_COP_FORCE_N or f[2] <= 0.0:
        return world, None
    cop = np.array([-(moment[1] + foot.depth * f[0]) / f[2], (moment[0] - foot.depth * f[1]) / f[2], -foot.depth])
    return world, cop
