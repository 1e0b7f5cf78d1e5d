"""Base position and velocity: a linear Kalman filter fusing the IMU's acceleration with the
kinematics of the legs on the ground (the biped form of Bloesch et al., "State Estimation for
Legged Robots", RSS 2012, as MIT's Cheetah 3 runs it: attitude first, then this linear filter).

State ``x = [p, v, p_left, p_right]`` in the estimator's world frame (12). Prediction with the
world acceleration ``R f + g``; each tick, for each foot ``i`` with the sole at ``r_i`` from the
trunk (kinematics): ``p - p_i = -R r_i``, ``v = -R (omega x r_i + r_i')`` and ``p_i,z = 0`` (flat
ground). A foot's measurements and its stay-put prior are trusted by ``trust`` in [0, 1] (0 in
the air): the velocity and height terms then fade out and the foot follows the leg.
"""

from __future__ import annotations

import numpy as np

#: Noise figures (SI, per second where a rate): the filter's tuning.
ACCEL_NOISE = 0.2  # m/s^2 / sqrt(Hz): the IMU's noise plus what the model leaves out (lever arm)
POS_PROCESS = 1e-4  # m / sqrt(s)
FOOT_PROCESS = 1e-4  # m / sqrt(s) of a loaded foot (slow slip)
FOOT_AIR_PROCESS = 1.0  # m / sqrt(s) of a foot in the air (free)
KIN_POS_NOISE = 0.002  # m: encoder noise and model error through the leg
KIN_VEL_NOISE = 0.3  # m/s
HEIGHT_NOISE = 0.002  # m
#: How much less a foot's terms count with no trust (Cheetah's factor 1 + 100 (1 - trust)).
DISTRUST = 100.0

_I3 = np.eye(3)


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

    def predict(self, accel_world: np.ndarray, dt: float, trust: list[float]) -> None:
        """Advance ``dt`` under the world acceleration ``accel_world`` (gravity included)."""
        x, P = self.x, self.P
        x[0:3] += x[3:6] * dt + 0.5 * accel_world * dt * dt
        x[3:6] += accel_world * dt
        A = np.eye(12)
        A[0:3, 3:6] = _I3 * dt
        P = A @ P @ A.T
        q = np.empty(12)
        q[0:3] = POS_PROCESS**2 * dt
        q[3:6] = ACCEL_NOISE**2 * dt
        for i, k in enumerate(trust):
            foot = FOOT_PROCESS**2 * (1.0 + DISTRUST * (1.0 - k)) if k > 0.0 else FOOT_AIR_PROCESS**2
            q[6 + 3 * i : 9 + 3 * i] = foot * dt
        P[np.diag_indices(12)] += q
        self.P = P

    def correct(self, rel_pos: list[np.ndarray], rel_vel: list[np.ndarray], trust: list[float]) -> None:
        """Fuse the legs: ``rel_pos[i] = R r_i`` and ``rel_vel[i] = R (omega x r_i + r_i')`` (world).

        A foot in the air (trust 0) gives only its position relative to the trunk."""
        rows, z, r = [], [], []
        for i, k in enumerate(trust):
            foot = 6 + 3 * i
            for axis in range(3):
                h = np.zeros(12)
                h[axis], h[foot + axis] = 1.0, -1.0
                rows.append(h)
            z.extend(-rel_pos[i])
            r.extend([KIN_POS_NOISE**2] * 3)
            if k <= 0.0:
                continue
            scale = 1.0 + DISTRUST * (1.0 - k)
            for axis in range(3):
                h = np.zeros(12)
                h[3 + axis] = 1.0
                rows.append(h)
            z.extend(-rel_vel[i])
            r.extend([KIN_VEL_NOISE**2 * scale] * 3)
            h = np.zeros(12)
            h[foot + 2] = 1.0
            rows.append(h)
            z.append(0.0)
            r.append(HEIGHT_NOISE**2 * scale)
        H, z, r = np.array(rows), np.array(z), np.array(r)
        P = self.P
        S = H @ P @ H.T
        S[np.diag_indices(len(r))] += r
        K = np.linalg.solve(S, H @ P).T
        self.x = self.x + K @ (z - H @ self.x)
        ikh = np.eye(12) - K @ H
        self.P = ikh @ P @ ikh.T + (K * r) @ K.T
