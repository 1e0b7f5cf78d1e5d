"""Orientation helpers on (w, x, y, z) quaternions and the accelerometer's horizontal reading."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from pushlab.control.vec3 import quat_rotate


def quat_to_mat(quat) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def trunk_yaw(quat) -> float:
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def trunk_roll_pitch(quat) -> tuple[float, float]:
    w, x, y, z = quat
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


def horizontal_accel(quat, specific_force) -> np.ndarray:
    """Horizontal acceleration (world) from the pelvis accelerometer's specific force (hot path:
    every tick, in floats)."""
    fx, fy, _ = quat_rotate(quat.tolist() if isinstance(quat, np.ndarray) else quat,
                            specific_force.tolist() if isinstance(specific_force, np.ndarray) else specific_force)
    return np.array((fx, fy))
