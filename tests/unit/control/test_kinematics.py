"""Closed-form leg IK against forward kinematics and against MuJoCo's own kinematics."""

import mujoco
import numpy as np
import pytest

from pushlab import robot
from pushlab.control.kinematics import UnreachableError, leg_fk, leg_ik, rot_x, rot_y, rot_z

GEO = robot.geometry()


def _random_reachable(rng):
    q = np.array(
        [
            rng.uniform(-0.4, 0.4),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-1.2, 0.4),
            rng.uniform(0.05, 2.0),
            rng.uniform(-0.7, 0.6),
            rng.uniform(-0.4, 0.4),
        ]
    )
    trunk = rot_z(rng.uniform(-0.5, 0.5)) @ rot_x(rng.uniform(-0.3, 0.3)) @ rot_y(rng.uniform(-0.3, 0.3))
    hip = rng.uniform(-1.0, 1.0, 3)
    return q, trunk, hip


def test_ik_reproduces_random_reachable_foot_poses_to_1e_9():
    rng = np.random.default_rng(7)
    for _ in range(500):
        q, trunk, hip = _random_reachable(rng)
        ankle, foot = leg_fk(hip, trunk, q, GEO.thigh, GEO.shank)
        q_ik = leg_ik(hip, trunk, ankle, foot, GEO.thigh, GEO.shank)
        ankle2, foot2 = leg_fk(hip, trunk, q_ik, GEO.thigh, GEO.shank)
        assert np.abs(ankle2 - ankle).max() < 1e-9
        assert np.abs(foot2 - foot).max() < 1e-9
        assert q_ik[3] >= 0.0  # the knee bends forward


@pytest.mark.parametrize("leg", robot.LEGS)
def test_forward_kinematics_agrees_with_mujoco(leg):
    m = robot.load_model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, _, _ = _random_reachable(rng)
        d.qpos[:] = 0.0
        d.qpos[3] = 1.0
        for i, j in enumerate(robot.LEG_JOINTS):
            d.qpos[m.joint(f"{leg}_{j}").qposadr[0]] = q[i]
        mujoco.mj_kinematics(m, d)
        hip = d.xpos[m.body(f"{leg}_hip_yaw_link").id]
        ankle, foot = leg_fk(hip, np.eye(3), q, GEO.thigh, GEO.shank)
        site = m.site(robot.ANKLE_SITES[leg]).id
        assert np.abs(ankle - d.site_xpos[site]).max() < 1e-12
        assert np.abs(foot - d.site_xmat[site].reshape(3, 3)).max() < 1e-12


def test_unreachable_target_raises_or_clamps_to_a_straight_leg():
    hip = np.zeros(3)
    far = np.array([0.05, 0.0, -(GEO.thigh + GEO.shank) - 0.05])
    with pytest.raises(UnreachableError, match="reaches"):
        leg_ik(hip, np.eye(3), far, np.eye(3), GEO.thigh, GEO.shank)
    q = leg_ik(hip, np.eye(3), far, np.eye(3), GEO.thigh, GEO.shank, clamp=True)
    assert q[3] == 0.0
    ankle, _ = leg_fk(hip, np.eye(3), q, GEO.thigh, GEO.shank)
    direction = far / np.linalg.norm(far)
    assert np.allclose(ankle / np.linalg.norm(ankle), direction, atol=1e-9)


def test_level_ik_in_floats_is_leg_ik_with_identity_rotations_bit_for_bit():
    """``leg_ik_level`` (the controller's hot path) against ``leg_ik(hip, I, ankle, I)``, signed zeros
    included: ankles straight below the hip, beside it, and anywhere in reach."""
    from pushlab.control.kinematics import leg_ik_level

    rng = np.random.default_rng(11)
    eye = np.eye(3)
    cases = [(np.zeros(3), np.array([0.0, 0.0, -0.6])), (np.zeros(3), np.array([-0.0, 0.0, -0.5])),
             (np.array([0.0, -0.0, 0.0]), np.array([0.0, 0.0, -0.55])), (np.zeros(3), np.array([0.1, 0.0, -0.5]))]
    for _ in range(400):
        hip = rng.uniform(-0.5, 0.5, 3)
        cases.append((hip, hip + np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1), rng.uniform(-0.68, -0.4)])))
    for hip, ankle in cases:
        ref = leg_ik(hip, eye, ankle, eye, GEO.thigh, GEO.shank, clamp=True)
        got = leg_ik_level(hip, ankle, GEO.thigh, GEO.shank, clamp=True)
        assert np.array_equal(got, ref) and np.array_equal(np.signbit(got), np.signbit(ref)), (hip, ankle)
