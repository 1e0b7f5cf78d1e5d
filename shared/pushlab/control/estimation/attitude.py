"""Trunk orientation from the pelvis IMU: a Mahony complementary filter on SO(3).

The gyro is integrated at its 1 kHz rate; the accelerometer's direction of specific force pulls
the estimated "up" towards the measured one with a proportional gain and learns the gyro bias
with an integral gain (Mahony, Hamel and Pflimlin, "Nonlinear complementary filters on the special
orthogonal group", IEEE TAC 2008). The correction is skipped while the specific force is far from
g (an impact or a push). Yaw is not observable from these sensors: it is the gyro's integral,
after a standing-still calibration of the gyro bias at the start of the walk.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from pushlab.config import GRAVITY

#: rad/s per unit of tilt error: a slow pull (the walk's own accelerations average out).
TILT_GAIN = 0.05
#: 1/s^2: how fast the gyro bias follows a persistent tilt error.
BIAS_GAIN = 0.002
#: m/s^2: no tilt correction while | |f| - g | exceeds this.
ACCEL_GATE = 1.0
E_Z = np.array([0.0, 0.0, 1.0])


def tilt_quat(specific_force) -> np.ndarray:
    """The orientation (w, x, y, z) of zero yaw whose "up" matches the specific force."""
    f = np.asarray(specific_force, dtype=float)
    f = f / np.linalg.norm(f)
    roll = math.atan2(f[1], f[2])
    pitch = math.atan2(-f[0], math.hypot(f[1], f[2]))
    q = np.empty(4)
    mujoco.mju_euler2Quat(q, np.array([roll, pitch, 0.0]), "XYZ")
    return q


class AttitudeFilter:
    """Orientation of the trunk (world <- IMU) and the gyro bias it has learnt."""

    def __init__(self, quat, dt: float):
        self.quat = np.asarray(quat, dtype=float).copy()
        self.bias = np.zeros(3)
        self.dt = dt
        self.omega = np.zeros(3)  # the last bias-corrected angular velocity, IMU frame
        self._mat = np.empty(9)

    @property
    def rotation(self) -> np.ndarray:
        mujoco.mju_quat2Mat(self._mat, self.quat)
        return self._mat.reshape(3, 3).copy()

    def update(self, gyro, accel) -> None:
        """One IMU sample: gyro (rad/s) and accelerometer (m/s^2), both in the IMU frame."""
        omega = np.asarray(gyro, dtype=float) - self.bias
        self.omega = omega
        f = np.asarray(accel, dtype=float)
        norm = float(np.linalg.norm(f))
        if abs(norm - GRAVITY) < ACCEL_GATE:
            mujoco.mju_quat2Mat(self._mat, self.quat)
            up_est = self._mat.reshape(3, 3).T @ E_Z
            err = np.cross(f / norm, up_est)
            omega = omega + TILT_GAIN * err
            self.bias -= BIAS_GAIN * err * self.dt
        mujoco.mju_quatIntegrate(self.quat, omega, self.dt)
        mujoco.mju_normalize4(self.quat)
