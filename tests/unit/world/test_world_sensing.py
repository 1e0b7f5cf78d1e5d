"""The world: what the robot's sensors read, its ground truth, and the physics rate (a real MuJoCo model,
held by stiff servos)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab import robot
from pushlab.config import GRAVITY, PHYSICS_HZ
from pushlab.world.physics import World

ENCODER_QUANTUM = 2.0 * math.pi / 2**17


def test_the_first_readings_are_the_pose_at_rest(standing_world):
    world, readings, hold = standing_world()
    assert (readings.seq, readings.t) == (0, 0.0)
    assert len(readings.q) == len(readings.qd) == robot.NUM_JOINTS
    assert np.allclose(readings.q, hold.q_des, rtol=0.0, atol=ENCODER_QUANTUM)  # the encoders' resolution
    assert np.allclose(readings.qd, 0.0)
    truth = world.truth()
    assert (truth.seq, truth.t) == (0, 0.0)
    assert np.allclose(truth.q, hold.q_des) and np.allclose(truth.qd, 0.0) and np.allclose(truth.base_linvel, 0.0)
    assert math.isclose(float(np.linalg.norm(truth.base_quat)), 1.0, rel_tol=1e-9)
    assert not world.fallen


def _ground_reaction_z(world, readings) -> list[float]:
    """Each sole's vertical ground force from its ankle F/T sensor (foot level: foot frame z is up).

    The sensor reads the ankle's force on the foot; the ground carries that and the foot's weight."""
    m = world.model
    foot_weight = [float(m.body(robot.FOOT_BODIES[leg]).mass[0]) * GRAVITY for leg in robot.LEGS]
    return [-f[2] + w for f, w in zip(readings.ankle_force, foot_weight, strict=True)]


def test_each_step_is_one_control_period_and_the_feet_carry_the_weight(standing_world):
    world, readings, hold = standing_world(control_hz=100)
    assert world.nstep == PHYSICS_HZ // 100
    for k in range(1, 51):
        readings = world.step(hold)
        assert readings.seq == world.truth().seq == k
        assert readings.t == world.truth().t == pytest.approx(k / 100, abs=1e-9)
    assert not world.fallen
    weight = world.geo.mass * GRAVITY
    truth = world.truth()
    assert sum(truth.foot_force) == pytest.approx(weight, rel=0.03)
    left, right = truth.foot_pos
    assert left[1] > right[1]  # robot.LEGS order: left first
    assert min(left[1], right[1]) < truth.zmp[1] < max(left[1], right[1])
    assert all(cop is not None for cop in truth.foot_cop)
    assert np.linalg.norm(truth.com_vel) < 0.05
    # what the sensors say of it: the accelerometer reads gravity, the ankles carry the weight
    assert len(readings.accel) == world.nstep
    assert np.mean(readings.accel, axis=0)[2] == pytest.approx(GRAVITY, rel=0.05)
    assert all(fz > 0.2 * weight for fz in _ground_reaction_z(world, readings))
    assert sum(_ground_reaction_z(world, readings)) == pytest.approx(weight, rel=0.03)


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
