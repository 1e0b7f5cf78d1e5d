"""Base position and velocity: a linear Kalman filter fusing the IMU's acceleration with the
kinematics of the legs on the ground (the biped form of Bloesch et al., "State Estimation for
Legged Robots", RSS 2012, as MIT's Cheetah 3 runs it: attitude first, then this linear filter).

State ``x = [p, v, p_left, p_right]`` in the estimator's world frame (12). Prediction with the
world acceleration ``R f + g``; each tick, for each foot ``i`` with the sole at ``r_i`` from the
trunk (kinematics): ``p - p_i = -R r_i``, ``v = -R (omega x r_i + r_i')`` and ``p_i,z = 0`` (flat
ground). A foot's measurements and its stay-put prior are trusted by ``trust`` in [0, 1] (0 in
the air): the velocity and height terms then fade out and the foot follows the leg.

Hot path (every control tick): the measurements arrive as float 3-tuples; the filter's products
are numpy's (BLAS) as written; the linear solve calls numpy's LAPACK ``gesv`` gufunc directly
(``np.linalg.solve``'s own, without its argument checks), the measurement matrix and its noise
are cached per set of loaded feet.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import numpy as np

try:  # the gufunc ``np.linalg.solve`` calls: the same LAPACK call without the wrapper's checks
    from numpy.linalg import _umath_linalg

    def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _umath_linalg.solve(a, b, signature="dd->d")
except ImportError:  # pragma: no cover - another numpy's layout
    _solve = np.linalg.solve

#: Noise figures (SI, per second where a rate): the filter's tuning.
ACCEL_NOISE = 0.2  # m/s^2 / sqrt(Hz): the IMU's noise plus what the model leaves out (lever arm)
POS_PROCESS = 1e-4  # m / sqrt(s)
FOOT_PROCESS = 1e-4  # m / sqrt(s) of a loaded foot (slow slip)
FOOT_AIR_PROCESS = 1.0  # m / sqrt(s) of a foot in the air (free)
KIN_POS_NOISE = 0.002  # m: encoder noise and model error through the leg
KIN_VEL_NOISE = 0.3  # m/s
HEIGHT_NOISE = 0.002  # m
#: m/s: a loaded leg's velocity measurement this far from the prediction is an outlier (slip, impact).
SLIP_GATE_MPS = 0.15
#: How much less a foot's terms count with no trust (Cheetah's factor 1 + 100 (1 - trust)).
DISTRUST = 100.0

_I3 = np.eye(3)


@cache
def _transition(dt: float) -> np.ndarray:
    A = np.eye(12)
    A[0:3, 3:6] = _I3 * dt
    return A


class LegOdometry:
    """Position and velocity of the trunk from the IMU and the legs."""

    def __init__(self, base_pos, foot_pos: list[np.ndarray]):
        self.x = np.concatenate([np.asarray(base_pos, dtype=float), np.zeros(3), *foot_pos])
        self.P = np.diag([1e-6] * 3 + [1e-4] * 3 + [1e-6] * 6)

    @property
    def pos(self) -> np.ndarray:
        return self.x[0:3]

    @property
    def vel(self) -> np.ndarray:
        return self.x[3:6]

    def predict(self, accel_world: Sequence[float], dt: float, trust: list[float]) -> None:
        """Advance ``dt`` under the world acceleration ``accel_world`` (gravity included)."""
        x, P = self.x, self.P
        px, py, pz, vx, vy, vz = x[0:6].tolist()
        ax, ay, az = accel_world
        # p += v dt + a dt^2 / 2 and v += a dt, numpy's element-wise operations in floats
        x[0:6] = (px + (vx * dt + 0.5 * ax * dt * dt), py + (vy * dt + 0.5 * ay * dt * dt),
                  pz + (vz * dt + 0.5 * az * dt * dt), vx + ax * dt, vy + ay * dt, vz + az * dt)
        A = _transition(dt)
        P = A @ P @ A.T
        q = [POS_PROCESS**2 * dt] * 3 + [ACCEL_NOISE**2 * dt] * 3
        for k in trust:
            foot = FOOT_PROCESS**2 * (1.0 + DISTRUST * (1.0 - k)) if k > 0.0 else FOOT_AIR_PROCESS**2
            q += [foot * dt] * 3
        P.reshape(-1)[:: len(x) + 1] += q  # the diagonal
        self.P = P

    def correct(self, rel_pos: list[Sequence[float]], rel_vel: list[Sequence[float]], trust: list[float]) -> None:
        """Fuse the legs: ``rel_pos[i] = R r_i`` and ``rel_vel[i] = R (omega x r_i + r_i')`` (world).

        A foot in the air (trust 0) gives only its position relative to the trunk."""
        vx, vy, vz = self.x[3:6].tolist()
        loaded = tuple(k > 0.0 and _agrees(rel_vel[i], vx, vy, vz) for i, k in enumerate(trust))
        H = _measurement_matrix(loaded)
        z, r = [], []
        for i in range(len(trust)):
            px, py, pz = rel_pos[i]
            z += (-px, -py, -pz)
            r += _POS_R
            if loaded[i]:
                scale = 1.0 + DISTRUST * (1.0 - trust[i])
                mx, my, mz = rel_vel[i]
                z += (-mx, -my, -mz, 0.0)
                r += [n * scale for n in _VEL_HEIGHT_R]
        z = np.array(z)
        P = self.P
        HP = H @ P
        S = HP @ H.T
        S.reshape(-1)[:: len(r) + 1] += r  # the diagonal
        K = _solve(S, HP).T
        self.x = self.x + K @ (z - H @ self.x)
        ikh = _I12 - K @ H
        self.P = ikh @ P @ ikh.T + (K * r) @ K.T


def _agrees(rel_vel: Sequence[float], vx: float, vy: float, vz: float) -> bool:
    """The innovation gate: a leg whose velocity ``-rel_vel`` disagrees with the predicted
    ``(vx, vy, vz)`` by more than ``SLIP_GATE_MPS`` is slipping, bouncing or landing, and is not
    a stance leg this tick."""
    mx, my, mz = rel_vel
    dx, dy, dz = -mx - vx, -my - vy, -mz - vz
    return dx * dx + dy * dy + dz * dz <= SLIP_GATE_MPS * SLIP_GATE_MPS


_I12 = np.eye(12)
_POS_R = [KIN_POS_NOISE**2] * 3
_VEL_HEIGHT_R = [KIN_VEL_NOISE**2] * 3 + [HEIGHT_NOISE**2]


@cache
def _measurement_matrix(loaded: tuple[bool, ...]) -> np.ndarray:
    """Rows per foot: its position from the trunk (3); if loaded, the trunk velocity (3) and its height."""
    rows = []
    for i, on in enumerate(loaded):
        foot = 6 + 3 * i
        pos = np.zeros((3, 12))
        pos[:, 0:3], pos[:, foot : foot + 3] = _I3, -_I3
        rows.append(pos)
        if on:
            vel = np.zeros((4, 12))
            vel[0:3, 3:6] = _I3
            vel[3, foot + 2] = 1.0
            rows.append(vel)
    return np.vstack(rows)
