"""The world: what the robot senses, and the physics rate (a real MuJoCo model, held by stiff servos)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab import robot
from pushlab.config import GRAVITY, PHYSICS_HZ
from pushlab.world.physics import World


def test_the_first_state_is_the_pose_at_rest(standing_world):
    world, state, hold = standing_world()
    assert (state.seq, state.t) == (0, 0.0)
    assert len(state.q) == len(state.qd) == robot.NUM_JOINTS
    assert np.allclose(state.q, hold.q_des)
    assert np.allclose(state.qd, 0.0) and np.allclose(state.base_linvel, 0.0)
    assert math.isclose(float(np.linalg.norm(state.base_quat)), 1.0, rel_tol=1e-9)
    assert not world.fallen


def test_each_step_is_one_control_period_and_the_feet_carry_the_weight(standing_world):
    world, state, hold = standing_world(control_hz=100)
    assert world.nstep == PHYSICS_HZ // 100
    for k in range(1, 51):
        state = world.step(hold)
        assert state.seq == k
        assert state.t == pytest.approx(k / 100, abs=1e-9)
    assert not world.fallen
    assert sum(state.foot_force) == pytest.approx(world.geo.mass * GRAVITY, rel=0.03)
    left, right = state.foot_pos
    assert left[1] > right[1]  # robot.LEGS order: left first
    assert min(left[1], right[1]) < state.zmp[1] < max(left[1], right[1])
    assert all(cop is not None for cop in state.foot_cop)
    assert np.linalg.norm(state.com_vel) < 0.05
    assert state.accel[2] == pytest.approx(GRAVITY, rel=0.05)  # at rest the accelerometer reads gravity


def test_a_control_rate_that_does_not_divide_the_physics_rate_is_refused():
    with pytest.raises(ValueError, match="must divide"):
        World(control_hz=300)


def test_body_poses_name_every_body_but_the_world(standing_world):
    world, _, _ = standing_world()
    poses = world.body_poses()
    assert robot.ROOT_BODY in poses and robot.BALL_BODY in poses
    assert len(poses) == world.model.nbody - 1
    pos, quat = poses[robot.ROOT_BODY]
    assert len(pos) == 3 and len(quat) == 4
