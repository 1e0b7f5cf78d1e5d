"""The leg odometry's three per-axis scalar-update filters against the 12-state batch Kalman filter
they replace (``reference_*`` below: the textbook form in numpy, Joseph update)."""

from __future__ import annotations

import numpy as np

from pushlab.control.estimation import odometry as odo
from pushlab.control.estimation.odometry import LegOdometry

DT = 0.005


def reference_predict(x, P, accel, dt, trust):
    A = np.eye(12)
    A[0:3, 3:6] = np.eye(3) * dt
    a = np.asarray(accel)
    x = x.copy()
    x[0:3] += x[3:6] * dt + 0.5 * a * dt * dt
    x[3:6] += a * dt
    q = [odo.POS_PROCESS**2 * dt] * 3 + [odo.ACCEL_NOISE**2 * dt] * 3
    for k in trust:
        foot = odo.FOOT_PROCESS**2 * (1.0 + odo.DISTRUST * (1.0 - k)) if k > 0.0 else odo.FOOT_AIR_PROCESS**2
        q += [foot * dt] * 3
    return x, A @ P @ A.T + np.diag(q)


def reference_update(x, P, rel_pos, rel_vel, trust):
    """The batch update over every measurement row at once (the 12-state form)."""
    loaded = [k > 0.0 and odo._agrees(rel_vel[i], *x[3:6]) for i, k in enumerate(trust)]
    H, z, r = [], [], []
    for i in range(2):
        foot = 6 + 3 * i
        rows = np.zeros((3, 12))
        rows[:, 0:3], rows[:, foot:foot + 3] = np.eye(3), -np.eye(3)
        H.append(rows)
        z += list(-np.asarray(rel_pos[i]))
        r += [odo.KIN_POS_NOISE**2] * 3
        if loaded[i]:
            scale = 1.0 + odo.DISTRUST * (1.0 - trust[i])
            rows = np.zeros((4, 12))
            rows[0:3, 3:6] = np.eye(3)
            rows[3, foot + 2] = 1.0
            H.append(rows)
            z += [*(-np.asarray(rel_vel[i])), 0.0]
            r += [odo.KIN_VEL_NOISE**2 * scale] * 3 + [odo.HEIGHT_NOISE**2 * scale]
    H, z, R = np.vstack(H), np.array(z), np.diag(r)
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    ikh = np.eye(12) - K @ H
    return x + K @ (z - H @ x), ikh @ P @ ikh.T + K @ R @ K.T


def test_the_per_axis_filters_equal_the_12_state_filter_over_a_gait_like_sequence():
    rng = np.random.default_rng(3)
    base, feet = np.array([0.0, 0.0, 0.8]), [np.array([0.0, 0.1, 0.0]), np.array([0.0, -0.1, 0.0])]
    filt = LegOdometry(base, feet)
    x, P = filt.x, filt.P
    for tick in range(400):
        phase = (tick // 60) % 4  # double support, left stance, double support, right stance
        trust = [[1.0, 1.0], [0.7, 0.0], [0.4, 0.9], [0.0, 1.0]][phase]
        accel = rng.normal(0.0, 0.5, 3)
        rel_pos = [tuple(f - base + rng.normal(0.0, 0.003, 3)) for f in feet]
        rel_vel = [tuple(rng.normal(0.0, 0.05, 3)) for _ in feet]
        if tick % 97 == 5:  # a slipping leg, gated out
            rel_vel[0] = (0.5, 0.0, 0.0)
        if tick:
            filt.predict(accel, DT, trust)
            x, P = reference_predict(x, P, accel, DT, trust)
        filt.correct(rel_pos, rel_vel, trust)
        x, P = reference_update(x, P, rel_pos, rel_vel, trust)
        np.testing.assert_allclose(filt.x, x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(filt.P, P, rtol=1e-7, atol=1e-15)
    assert np.array_equal(filt.P, filt.P.T)  # kept exactly symmetric
    pos, vel = filt.pos_vel()
    assert pos == filt.pos.tolist() and vel == filt.vel.tolist()
