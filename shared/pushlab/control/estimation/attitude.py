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


class AttitudeFilter:
    """Orientation of the trunk (world <- IMU) and the gyro bias it has learnt.

    Hot path (every IMU sample, five a control tick): plain floats and MuJoCo's quaternion
    routines; ``update_all`` takes a tick's samples in one call."""

    def __init__(self, quat, dt: float):
        self.quat = np.asarray(quat, dtype=float).copy()
        self._bias = [0.0, 0.0, 0.0]
        self.dt = dt
        self.omega_xyz = (0.0, 0.0, 0.0)  # the last bias-corrected angular velocity, IMU frame (floats)
        self._mat = np.empty(9)
        self._vec = np.empty(3)
        self._acc = np.empty(3)

    @property
    def bias(self) -> np.ndarray:
        return np.array(self._bias)

    @property
    def omega(self) -> np.ndarray:
        """The last bias-corrected angular velocity, IMU frame."""
        return np.array(self.omega_xyz)

    @property
    def rotation(self) -> np.ndarray:
        mujoco.mju_quat2Mat(self._mat, self.quat)
        return self._mat.reshape(3, 3).copy()

    def update(self, gyro, accel) -> np.ndarray:
        """One IMU sample: gyro (rad/s) and accelerometer (m/s^2), both in the IMU frame.

        Returns the specific force in the world frame at the updated orientation."""
        b = self._bias
        wx, wy, wz = gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2]
        self.omega_xyz = (wx, wy, wz)  # before the tilt correction
        fx, fy, fz = accel[0], accel[1], accel[2]
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if abs(norm - GRAVITY) < ACCEL_GATE:
            qw, qx, qy, qz = self.quat.tolist()
            ux, uy, uz = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
            fx, fy, fz = fx / norm, fy / norm, fz / norm
            ex, ey, ez = fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux  # measured up x estimated up
            wx, wy, wz = wx + TILT_GAIN * ex, wy + TILT_GAIN * ey, wz + TILT_GAIN * ez
            k = BIAS_GAIN * self.dt
            b[0] -= k * ex
            b[1] -= k * ey
            b[2] -= k * ez
        v = self._vec
        v[0], v[1], v[2] = wx, wy, wz
        mujoco.mju_quatIntegrate(self.quat, v, self.dt)
        mujoco.mju_normalize4(self.quat)
        v[0], v[1], v[2] = accel[0], accel[1], accel[2]
        mujoco.mju_rotVecQuat(self._acc, v, self.quat)
        return self._acc

    def update_all(self, gyro, accel) -> list[float]:
        """``update`` for each sample in turn; the sum of the world specific forces they return,
        added in sample order from zero (floats)."""
        sx = sy = sz = 0.0
        for g, f in zip(gyro, accel, strict=True):
            ax, ay, az = self.update(g, f).tolist()
            sx, sy, sz = sx + ax, sy + ay, sz + az
        return [sx, sy, sz]
