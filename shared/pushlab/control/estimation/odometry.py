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

Hot path (every control tick): the filters in plain Python floats, x and y on one covariance
(``LegOdometry``). With a diagonal measurement noise the batch update equals the measurements
fused one at a time (each a scalar update, no matrix inverse), which is how ``correct`` runs
them; the tests hold this to the 12-state batch form (``reference_update``).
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
    """Position and velocity of the trunk from the IMU and the legs.

    The x and y filters have the same model, the same initial covariance and the same
    measurement rows and noises every tick (they depend on the trust and the loaded legs, not on
    the measured values), so their covariances are equal, bit for bit: they share one
    (``cov_xy``), and each gain computed from it updates both states. The z filter has the soles'
    heights besides (``cov_z``)."""

    def __init__(self, base_pos: Sequence[float], foot_pos: Sequence[Sequence[float]]):
        left, right = foot_pos
        self.axes: list[AxisState] = [(float(base_pos[a]), 0.0, float(left[a]), float(right[a])) for a in range(3)]
        self.cov_xy: AxisCov = (1e-6, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 1e-6, 0.0, 1e-6)
        self.cov_z: AxisCov = self.cov_xy

    @property
    def covs(self) -> list[AxisCov]:
        """Each axis's covariance (x, y, z)."""
        return [self.cov_xy, self.cov_xy, self.cov_z]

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
        for a, acc in enumerate(accel_world):
            p, v, left, right = self.axes[a]
            self.axes[a] = (p + (v * dt + 0.5 * acc * dt * dt), v + acc * dt, left, right)
        feet = [(FOOT_PROCESS**2 * (1.0 + DISTRUST * (1.0 - k)) if k > 0.0 else FOOT_AIR_PROCESS**2) * dt
                for k in trust]
        q = (POS_PROCESS**2 * dt, ACCEL_NOISE**2 * dt, *feet)
        self.cov_xy = _predict_cov(self.cov_xy, dt, q)
        self.cov_z = _predict_cov(self.cov_z, dt, q)

    def correct(self, rel_pos: list[Sequence[float]], rel_vel: list[Sequence[float]], trust: list[float]) -> None:
        """Fuse the legs: ``rel_pos[i] = R r_i`` and ``rel_vel[i] = R (omega x r_i + r_i')`` (world).

        A foot in the air (trust 0) gives only its position relative to the trunk. Per axis, the
        measurements go in one at a time: each foot's position from the trunk (``h = e_p - e_foot``),
        the trunk velocity from each loaded leg (``h = e_v``) and, on z, each loaded sole's height
        (``h = e_foot``)."""
        vx, vy, vz = (s[1] for s in self.axes)
        loaded = [k > 0.0 and _agrees(rel_vel[i], vx, vy, vz) for i, k in enumerate(trust)]
        scale = [1.0 + DISTRUST * (1.0 - k) for k in trust]
        x, y, z = self.axes
        self.cov_xy, x, y = _correct_xy(self.cov_xy, x, y, rel_pos, rel_vel, loaded, scale)
        self.cov_z, z = _correct_z(self.cov_z, z, rel_pos, rel_vel, loaded, scale)
        self.axes = [x, y, z]


def _predict_cov(c: AxisCov, dt: float, q: Sequence[float]) -> AxisCov:
    """``A P A^T + Q`` with ``A = I + dt e_p e_v^T`` (row and column p change) and the diagonal ``q``."""
    c00, c01, c02, c03, c11, c12, c13, c22, c23, c33 = c
    r1 = c01 + dt * c11
    return (c00 + dt * c01 + dt * r1 + q[0], r1, c02 + dt * c12, c03 + dt * c13,
            c11 + q[1], c12, c13, c22 + q[2], c23, c33 + q[3])


def _correct_xy(c: AxisCov, sx: AxisState, sy: AxisState, rel_pos, rel_vel, loaded: list[bool],
                scale: list[float]) -> tuple[AxisCov, AxisState, AxisState]:
    """The measurements of ``correct`` into x and y (their shared covariance ``c``), one at a time."""
    col_p, col_v = _COLUMN[0], _COLUMN[1]
    for i in (0, 1):
        foot = 2 + i
        u0, u1, u2, u3 = col_p(c)
        w0, w1, w2, w3 = _COLUMN[foot](c)
        b = (u0 - w0, u1 - w1, u2 - w2, u3 - w3)
        k, c = _gain(c, b, b[0] - b[foot] + _POS_R)
        px, py, _ = rel_pos[i]
        sx = _step(sx, k, -px - (sx[0] - sx[foot]))
        sy = _step(sy, k, -py - (sy[0] - sy[foot]))
        if loaded[i]:
            k, c = _gain(c, col_v(c), c[4] + _VEL_R * scale[i])
            vx, vy, _ = rel_vel[i]
            sx = _step(sx, k, -vx - sx[1])
            sy = _step(sy, k, -vy - sy[1])
    return c, sx, sy


def _correct_z(c: AxisCov, s: AxisState, rel_pos, rel_vel, loaded: list[bool],
               scale: list[float]) -> tuple[AxisCov, AxisState]:
    """The measurements of ``correct`` into z, one at a time: as x and y, and each loaded sole's height."""
    col_p, col_v = _COLUMN[0], _COLUMN[1]
    for i in (0, 1):
        foot = 2 + i
        u0, u1, u2, u3 = col_p(c)
        w0, w1, w2, w3 = _COLUMN[foot](c)
        b = (u0 - w0, u1 - w1, u2 - w2, u3 - w3)
        k, c = _gain(c, b, b[0] - b[foot] + _POS_R)
        s = _step(s, k, -rel_pos[i][2] - (s[0] - s[foot]))
        if loaded[i]:
            k, c = _gain(c, col_v(c), c[4] + _VEL_R * scale[i])
            s = _step(s, k, -rel_vel[i][2] - s[1])
            b = _COLUMN[foot](c)  # the sole on the ground: p_i,z = 0
            k, c = _gain(c, b, b[foot] + _HEIGHT_R * scale[i])
            s = _step(s, k, -s[foot])
    return c, s


def _gain(c: AxisCov, b: Sequence[float], var: float) -> tuple[tuple[float, float, float, float], AxisCov]:
    """One scalar measurement's gain and the covariance after it: ``b = P h^T``, ``var = h P h^T + r``
    (the innovation's variance); ``k = b / var`` and ``P - k b^T``."""
    b0, b1, b2, b3 = b
    k0, k1, k2, k3 = b0 / var, b1 / var, b2 / var, b3 / var
    c00, c01, c02, c03, c11, c12, c13, c22, c23, c33 = c
    return (k0, k1, k2, k3), (c00 - k0 * b0, c01 - k0 * b1, c02 - k0 * b2, c03 - k0 * b3, c11 - k1 * b1,
                              c12 - k1 * b2, c13 - k1 * b3, c22 - k2 * b2, c23 - k2 * b3, c33 - k3 * b3)


def _step(s: AxisState, k: Sequence[float], innovation: float) -> AxisState:
    """The state after a measurement: ``x + k innovation``."""
    return (s[0] + k[0] * innovation, s[1] + k[1] * innovation, s[2] + k[2] * innovation, s[3] + k[3] * innovation)


def _agrees(rel_vel: Sequence[float], vx: float, vy: float, vz: float) -> bool:
    """The innovation gate: a leg whose velocity ``-rel_vel`` disagrees with the predicted
    ``(vx, vy, vz)`` by more than ``SLIP_GATE_MPS`` is slipping, bouncing or landing, and is not
    a stance leg this tick."""
    mx, my, mz = rel_vel
    dx, dy, dz = -mx - vx, -my - vy, -mz - vz
    return dx * dx + dy * dy + dz * dz <= SLIP_GATE_MPS * SLIP_GATE_MPS
