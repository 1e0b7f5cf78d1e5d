"""Base position and velocity: a linear Kalman filter fusing the IMU's acceleration with the
kinematics of the legs on the ground (the biped form of Bloesch et al., "State Estimation for
Legged Robots", RSS 2012, as MIT's Cheetah 3 runs it: attitude first, then this linear filter).

State ``x = [p, v, p_left, p_right]`` in the estimator's world frame (12). Prediction with the
world acceleration ``R f + g``; each tick, for each foot ``i`` with the sole at ``r_i`` from the
trunk (kinematics): ``p - p_i = -R r_i``, ``v = -R (omega x r_i + r_i')`` and ``p_i,z = 0`` (flat
ground). A foot's measurements and its stay-put prior are trusted by ``trust`` in [0, 1] (0 in
the air): the velocity and height terms then fade out and the foot follows the leg.

Every term of the model acts on one world axis: the transition, the process noise (diagonal),
the measurement rows and their noise (diagonal), and the initial covariance (diagonal). The
12-state filter is therefore exactly three independent 4-state filters, one per axis, with state
``[p_a, v_a, p_left_a, p_right_a]`` (the cross-axis covariance stays 0). Only the slip gate,
which decides which legs are loaded, looks at all three axes.

Hot path (every control tick): the three filters in plain Python floats. With a diagonal
measurement noise the batch update equals the measurements fused one at a time (each a scalar
update, no matrix inverse), which is how ``correct`` runs them; ``reference_update`` in the tests
holds this to the 12-state batch form.
"""

from __future__ import annotations

from collections.abc import Sequence
from operator import itemgetter

import numpy as np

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

_POS_R = KIN_POS_NOISE**2
_VEL_R = KIN_VEL_NOISE**2
_HEIGHT_R = HEIGHT_NOISE**2

AxisState = tuple[float, float, float, float]  # [p, v, p_left, p_right] along one axis
#: Its 4x4 covariance, symmetric, packed as the upper triangle by rows:
#: (P00, P01, P02, P03, P11, P12, P13, P22, P23, P33).
AxisCov = tuple[float, float, float, float, float, float, float, float, float, float]
#: The packed indices of each column of the covariance (the column of state p, v, p_left, p_right).
_COLUMN = tuple(itemgetter(*col) for col in ((0, 1, 2, 3), (1, 4, 5, 6), (2, 5, 7, 8), (3, 6, 8, 9)))
_UNPACK = ((0, 1, 2, 3), (1, 4, 5, 6), (2, 5, 7, 8), (3, 6, 8, 9))  # P[i][j] = packed[_UNPACK[i][j]]


class LegOdometry:
    """Position and velocity of the trunk from the IMU and the legs."""

    def __init__(self, base_pos: Sequence[float], foot_pos: Sequence[Sequence[float]]):
        left, right = foot_pos
        self.axes: list[AxisState] = [(float(base_pos[a]), 0.0, float(left[a]), float(right[a])) for a in range(3)]
        self.covs: list[AxisCov] = [(1e-6, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 1e-6, 0.0, 1e-6)] * 3

    @property
    def pos(self) -> np.ndarray:
        return np.array([s[0] for s in self.axes])

    @property
    def vel(self) -> np.ndarray:
        return np.array([s[1] for s in self.axes])

    @property
    def x(self) -> np.ndarray:
        """The 12-state ``[p, v, p_left, p_right]`` (a copy, for inspection)."""
        return np.array([self.axes[a][k] for k in range(4) for a in range(3)])

    @property
    def P(self) -> np.ndarray:
        """The 12x12 covariance in the order of ``x`` (a copy, for inspection)."""
        out = np.zeros((12, 12))
        for a, cov in enumerate(self.covs):
            idx = [3 * k + a for k in range(4)]
            out[np.ix_(idx, idx)] = np.asarray(cov)[np.array(_UNPACK)]
        return out

    def pos_vel(self) -> tuple[list[float], list[float]]:
        """Position and velocity as floats (the hot path's read)."""
        return [s[0] for s in self.axes], [s[1] for s in self.axes]

    def predict(self, accel_world: Sequence[float], dt: float, trust: list[float]) -> None:
        """Advance ``dt`` under the world acceleration ``accel_world`` (gravity included)."""
        q_pos, q_vel = POS_PROCESS**2 * dt, ACCEL_NOISE**2 * dt
        q_left, q_right = ((FOOT_PROCESS**2 * (1.0 + DISTRUST * (1.0 - k)) if k > 0.0 else FOOT_AIR_PROCESS**2) * dt
                           for k in trust)
        for a, acc in enumerate(accel_world):
            p, v, left, right = self.axes[a]
            self.axes[a] = (p + (v * dt + 0.5 * acc * dt * dt), v + acc * dt, left, right)
            # P <- A P A^T + Q with A = I + dt e_p e_v^T: row and column p change, then the diagonal
            c00, c01, c02, c03, c11, c12, c13, c22, c23, c33 = self.covs[a]
            r1 = c01 + dt * c11
            self.covs[a] = (c00 + dt * c01 + dt * r1 + q_pos, r1, c02 + dt * c12, c03 + dt * c13,
                            c11 + q_vel, c12, c13, c22 + q_left, c23, c33 + q_right)

    def correct(self, rel_pos: list[Sequence[float]], rel_vel: list[Sequence[float]], trust: list[float]) -> None:
        """Fuse the legs: ``rel_pos[i] = R r_i`` and ``rel_vel[i] = R (omega x r_i + r_i')`` (world).

        A foot in the air (trust 0) gives only its position relative to the trunk. Per axis, the
        measurements go in one at a time: each foot's position from the trunk (``h = e_p - e_foot``),
        the trunk velocity from each loaded leg (``h = e_v``) and, on z, each loaded sole's height
        (``h = e_foot``)."""
        vx, vy, vz = (s[1] for s in self.axes)
        loaded = [k > 0.0 and _agrees(rel_vel[i], vx, vy, vz) for i, k in enumerate(trust)]
        scale = [1.0 + DISTRUST * (1.0 - k) for k in trust]
        col_p, col_v = _COLUMN[0], _COLUMN[1]
        for a in range(3):
            s, c = self.axes[a], self.covs[a]
            for i in (0, 1):
                foot = 2 + i
                u0, u1, u2, u3 = col_p(c)
                w0, w1, w2, w3 = _COLUMN[foot](c)
                b = (u0 - w0, u1 - w1, u2 - w2, u3 - w3)
                s, c = _fuse(s, c, b, b[0] - b[foot] + _POS_R, -rel_pos[i][a] - (s[0] - s[foot]))
                if loaded[i]:
                    s, c = _fuse(s, c, col_v(c), c[4] + _VEL_R * scale[i], -rel_vel[i][a] - s[1])
                    if a == 2:  # the sole on the ground: p_i,z = 0
                        b = _COLUMN[foot](c)
                        s, c = _fuse(s, c, b, b[foot] + _HEIGHT_R * scale[i], -s[foot])
            self.axes[a], self.covs[a] = s, c


def _fuse(s: AxisState, c: AxisCov, b: Sequence[float], var: float, innovation: float) -> tuple[AxisState, AxisCov]:
    """One scalar measurement into one axis's filter: ``b = P h^T``, ``var = h P h^T + r`` (the
    innovation's variance); the new state ``x + b innovation / var`` and covariance ``P - b b^T / var``."""
    b0, b1, b2, b3 = b
    k0, k1, k2, k3 = b0 / var, b1 / var, b2 / var, b3 / var
    c00, c01, c02, c03, c11, c12, c13, c22, c23, c33 = c
    return ((s[0] + k0 * innovation, s[1] + k1 * innovation, s[2] + k2 * innovation, s[3] + k3 * innovation),
            (c00 - k0 * b0, c01 - k0 * b1, c02 - k0 * b2, c03 - k0 * b3, c11 - k1 * b1, c12 - k1 * b2,
             c13 - k1 * b3, c22 - k2 * b2, c23 - k2 * b3, c33 - k3 * b3))


def _agrees(rel_vel: Sequence[float], vx: float, vy: float, vz: float) -> bool:
    """The innovation gate: a leg whose velocity ``-rel_vel`` disagrees with the predicted
    ``(vx, vy, vz)`` by more than ``SLIP_GATE_MPS`` is slipping, bouncing or landing, and is not
    a stance leg this tick."""
    mx, my, mz = rel_vel
    dx, dy, dz = -mx - vx, -my - vy, -mz - vz
    return dx * dx + dy * dy + dz * dz <= SLIP_GATE_MPS * SLIP_GATE_MPS
