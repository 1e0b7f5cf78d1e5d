"""A real world reset to the standing pose, and a stiff-servo command that holds it."""

from __future__ import annotations

import pytest

from pushlab import robot
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.runner import make_controller
from pushlab.state import JointCommand
from pushlab.world.physics import World

KP, KD = 400.0, 8.0


def _standing_world(control_hz: int = 200, seed: int = 0):
    pose = make_controller(EpisodeConfig(steps=0, control_hz=control_hz)).initial_pose()
    world = World(control_hz=control_hz)
    state = world.reset(pose, seed=seed)
    n = robot.NUM_JOINTS
    hold = JointCommand(0, q_des=list(pose.q), qd_des=[0.0] * n, kp=[KP] * n, kd=[KD] * n, tau_ff=[0.0] * n)
    return world, state, hold


@pytest.fixture
def standing_world():
    """``standing_world(control_hz=200, seed=0) -> (world, first state, hold command)``."""
    return _standing_world
