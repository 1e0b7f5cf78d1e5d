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

import numpy as np

from pushlab.config import GRAVITY
from pushlab.control.vec3 import Mat3, Quat, Vec3, quat_integrate, quat_rotate, quat_to_mat

#: rad/s per unit of tilt error: a slow pull (the walk's own accelerations average out).
TILT_GAIN = 0.05
#: 1/s^2: how fast the gyro bias follows a persistent tilt error.
BIAS_GAIN = 0.002
#: m/s^2: no tilt correction while | |f| - g | exceeds this.
ACCEL_GATE = 1.0


class AttitudeFilter:
    """Orientation of the trunk (world <- IMU) and the gyro bias it has learnt.

    Hot path (every IMU sample, five a control tick): plain floats (``control.vec3``);
    ``update_all`` takes a tick's samples in one call."""

    def __init__(self, quat, dt: float):
        self.quat_wxyz: Quat = tuple(float(c) for c in quat)  # floats, (w, x, y, z)
        self._bias = [0.0, 0.0, 0.0]
        self.dt = dt
        self.omega_xyz = (0.0, 0.0, 0.0)  # the last bias-corrected angular velocity, IMU frame (floats)

    @property
    def quat(self) -> np.ndarray:
        return np.array(self.quat_wxyz)

    @property
    def bias(self) -> np.ndarray:
        return np.array(self._bias)

    @property
    def omega(self) -> np.ndarray:
        """The last bias-corrected angular velocity, IMU frame."""
        return np.array(self.omega_xyz)

    @property
    def rotation(self) -> np.ndarray:
        return np.array(self.rotation9).reshape(3, 3)

    @property
    def rotation9(self) -> Mat3:
        """World <- IMU, a row-major 9-tuple."""
        return quat_to_mat(self.quat_wxyz)

    def update(self, gyro, accel) -> Vec3:
        """One IMU sample: gyro (rad/s) and accelerometer (m/s^2), both in the IMU frame.

        Returns the specific force in the world frame at the updated orientation."""
        b = self._bias
        wx, wy, wz = gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2]
        self.omega_xyz = (wx, wy, wz)  # before the tilt correction
        fx, fy, fz = accel[0], accel[1], accel[2]
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        q = self.quat_wxyz
        if abs(norm - GRAVITY) < ACCEL_GATE:
            qw, qx, qy, qz = q
            ux, uy, uz = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
            fx, fy, fz = fx / norm, fy / norm, fz / norm
            ex, ey, ez = fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux  # measured up x estimated up
            wx, wy, wz = wx + TILT_GAIN * ex, wy + TILT_GAIN * ey, wz + TILT_GAIN * ez
            k = BIAS_GAIN * self.dt
            b[0] -= k * ex
            b[1] -= k * ey
            b[2] -= k * ez
        self.quat_wxyz = q = quat_integrate(q, (wx, wy, wz), self.dt)
        return quat_rotate(q, accel)

    def update_all(self, gyro, accel) -> list[float]:
        """``update`` for each sample in turn; the sum of the world specific forces they return,
        added in sample order from zero (floats)."""
        sx = sy = sz = 0.0
        for g, f in zip(gyro, accel, strict=True):
            ax, ay, az = self.update(g, f)
            sx, sy, sz = sx + ax, sy + ay, sz + az
        return [sx, sy, sz]
