"""3-vectors, 3x3 matrices and unit quaternions in plain Python floats.

Hot path (the estimator and the controller, every control tick): on arrays this small a numpy
call costs 0.3-2 us, mostly its own overhead, and a float operation 0.05 us. A vector is a tuple
``(x, y, z)``, a matrix a row-major 9-tuple (MuJoCo's ``xmat`` layout), a quaternion
``(w, x, y, z)``. The sums are written out term by term, so their last bits can differ from
numpy's (BLAS) and MuJoCo's products of the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Vec3 = tuple[float, float, float]
Mat3 = tuple[float, float, float, float, float, float, float, float, float]
Quat = tuple[float, float, float, float]


def add(a: Sequence[float], b: Sequence[float]) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Sequence[float], b: Sequence[float]) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a: Sequence[float], b: Sequence[float]) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def mat_vec(m: Sequence[float], v: Sequence[float]) -> Vec3:
    """``M @ v``."""
    x, y, z = v[0], v[1], v[2]
    return (m[0] * x + m[1] * y + m[2] * z, m[3] * x + m[4] * y + m[5] * z, m[6] * x + m[7] * y + m[8] * z)


def mat_t_vec(m: Sequence[float], v: Sequence[float]) -> Vec3:
    """``M.T @ v``."""
    x, y, z = v[0], v[1], v[2]
    return (m[0] * x + m[3] * y + m[6] * z, m[1] * x + m[4] * y + m[7] * z, m[2] * x + m[5] * y + m[8] * z)


def mat_mul(a: Sequence[float], b: Sequence[float]) -> Mat3:
    """``A @ B``."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )


def quat_to_mat(q: Sequence[float]) -> Mat3:
    """The rotation matrix of a unit quaternion (``mju_quat2Mat``'s terms)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    ww, wx, wy, wz = w * w, w * x, w * y, w * z
    xx, xy, xz, yy, yz, zz = x * x, x * y, x * z, y * y, y * z, z * z
    return (
        ww + xx - yy - zz, 2.0 * (xy - wz), 2.0 * (xz + wy),
        2.0 * (xy + wz), ww - xx + yy - zz, 2.0 * (yz - wx),
        2.0 * (xz - wy), 2.0 * (yz + wx), ww - xx - yy + zz,
    )


def quat_rotate(q: Sequence[float], v: Sequence[float]) -> Vec3:
    """``v`` rotated by the unit quaternion ``q``: ``v + w t + u x t`` with ``t = 2 u x v``."""
    w, ux, uy, uz = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return (vx + w * tx + (uy * tz - uz * ty), vy + w * ty + (uz * tx - ux * tz), vz + w * tz + (ux * ty - uy * tx))


def quat_integrate(q: Sequence[float], omega: Sequence[float], dt: float) -> Quat:
    """``q`` turned by the body-frame angular velocity ``omega`` for ``dt`` and normalised
    (``mju_quatIntegrate`` then ``mju_normalize4``): ``q * exp(omega dt / 2)``."""
    wx, wy, wz = omega[0], omega[1], omega[2]
    rate = math.sqrt(wx * wx + wy * wy + wz * wz)
    w, x, y, z = q[0], q[1], q[2], q[3]
    if rate > 1e-15:
        half = 0.5 * rate * dt
        c, s = math.cos(half), math.sin(half) / rate
        rw, rx, ry, rz = c, wx * s, wy * s, wz * s
        w, x, y, z = (w * rw - x * rx - y * ry - z * rz, w * rx + x * rw + y * rz - z * ry,
                      w * ry - x * rz + y * rw + z * rx, w * rz + x * ry - y * rx + z * rw)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / norm, x / norm, y / norm, z / norm)
