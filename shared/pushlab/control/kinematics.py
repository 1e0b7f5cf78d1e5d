"""Closed-form kinematics of one leg (hip yaw-roll-pitch, knee, ankle pitch-roll).

The leg is the paper's two-link manipulator: thigh A and shank B in the sagittal plane of the
hip-pitch frame, with the three hip axes meeting at the hip point and the two ankle axes at the
ankle point. The inverse follows Kajita et al., "Introduction to Humanoid Robotics" (leg IK
by geometry): knee from the law of cosines, ankle from the hip seen in the foot frame, hip from
the remaining rotation. Joint order is LEG_JOINTS: (yaw, roll, pitch, knee, ankle_pitch,
ankle_roll); zero is a straight leg, positive knee flexes it.
"""

from __future__ import annotations

import math

import numpy as np


class UnreachableError(ValueError):
    """The ankle target is farther from the hip than the stretched leg."""


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_fk(hip: np.ndarray, trunk_rot: np.ndarray, q: np.ndarray, thigh: float, shank: float):
    """Ankle position and foot orientation (world) of a leg whose hip point is ``hip``."""
    r_hip = trunk_rot @ rot_z(q[0]) @ rot_x(q[1]) @ rot_y(q[2])
    r_shank = r_hip @ rot_y(q[3])
    ankle = hip + r_hip @ np.array([0.0, 0.0, -thigh]) + r_shank @ np.array([0.0, 0.0, -shank])
    foot = r_shank @ rot_y(q[4]) @ rot_x(q[5])
    return ankle, foot


def leg_ik(
    hip: np.ndarray,
    trunk_rot: np.ndarray,
    ankle: np.ndarray,
    foot_rot: np.ndarray,
    thigh: float,
    shank: float,
    clamp: bool = False,
) -> np.ndarray:
    """Joint angles (6,) that put the ankle at ``ankle`` with foot orientation ``foot_rot``.

    An ankle beyond reach raises :class:`UnreachableError`, or with ``clamp`` gives the straight
    leg pointing at the target (the knee clamped to zero).
    """
    r = foot_rot.T @ (hip - ankle)  # hip seen from the ankle, in the foot frame
    knee, ankle_pitch, ankle_roll = _knee_and_ankle(r[0], r[1], r[2], thigh, shank, clamp)
    rem = trunk_rot.T @ foot_rot @ rot_x(-ankle_roll) @ rot_y(-ankle_pitch - knee)
    yaw = math.atan2(-rem[0, 1], rem[1, 1])
    roll = math.atan2(rem[2, 1], -rem[0, 1] * math.sin(yaw) + rem[1, 1] * math.cos(yaw))
    pitch = math.atan2(-rem[2, 0], rem[2, 2])
    return np.array([yaw, roll, pitch, knee, ankle_pitch, ankle_roll])


def _knee_and_ankle(r0: float, r1: float, r2: float, thigh: float, shank: float,
                    clamp: bool) -> tuple[float, float, float]:
    """(knee, ankle pitch, ankle roll) for the hip at ``r`` from the ankle, in the foot frame."""
    c = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    cos_knee = (c * c - thigh * thigh - shank * shank) / (2.0 * thigh * shank)
    if cos_knee > 1.0:
        if not clamp and cos_knee > 1.0 + 1e-12:
            raise UnreachableError(f"ankle is {c:.4f} m from the hip; the leg reaches {thigh + shank:.4f} m")
        cos_knee = 1.0
    knee = math.acos(max(-1.0, cos_knee))
    alpha = math.asin(min(1.0, thigh * math.sin(math.pi - knee) / c))
    ankle_roll = math.atan2(r1, r2)
    ankle_pitch = -math.atan2(r0, math.copysign(math.hypot(r1, r2), r2)) - alpha
    return knee, ankle_pitch, ankle_roll


def leg_ik_level(hip, ankle, thigh: float, shank: float, clamp: bool = False) -> np.ndarray:
    """``leg_ik`` for an upright trunk and a level foot (both rotations the identity), in floats.

    Hot path (two legs a control tick). The same numbers as ``leg_ik(hip, I, ankle, I, ...)``
    bit for bit: with identity rotations every element of its matrix products has at most one
    nonzero term, and numpy's products add their terms to +0.0, so each element here is that
    one term ``+ 0.0`` (which turns a -0.0 into +0.0 as numpy does).
    """
    hx, hy, hz = _floats3(hip)
    ax, ay, az = _floats3(ankle)
    r0, r1, r2 = (hx - ax) + 0.0, (hy - ay) + 0.0, (hz - az) + 0.0  # I.T @ (hip - ankle)
    knee, ankle_pitch, ankle_roll = _knee_and_ankle(r0, r1, r2, thigh, shank, clamp)
    # rem = I.T @ I @ rot_x(-ankle_roll) @ rot_y(-ankle_pitch - knee), element by element
    a, b = -ankle_roll, -ankle_pitch - knee
    cx, sx, cy, sy = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    rem01, rem11 = 0.0, cx + 0.0
    rem20, rem21, rem22 = cx * -sy + 0.0, (sx + 0.0) + 0.0, cx * cy + 0.0
    yaw = math.atan2(-rem01, rem11)
    roll = math.atan2(rem21, -rem01 * math.sin(yaw) + rem11 * math.cos(yaw))
    pitch = math.atan2(-rem20, rem22)
    return np.array([yaw, roll, pitch, knee, ankle_pitch, ankle_roll])


def _floats3(v) -> tuple[float, float, float]:
    x, y, z = v.tolist() if isinstance(v, np.ndarray) else v
    return x, y, z
