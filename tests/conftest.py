"""Fixtures shared by the core's tests (tests/unit/world, tests/unit/control)."""

from __future__ import annotations

import os
import sys

from pushlab.numerics import pin_numeric_paths

# Nothing here renders with MuJoCo (Rerun draws): like the deploy image (deploy/Dockerfile), no GL
# back end, so importing mujoco (this process and every one the tests start) does not load glfw,
# which probes its library in a subprocess of its own (about 0.1 CPU-s a process).
os.environ.setdefault("MUJOCO_GL", "disable")

# First of all: the pinned trajectory hashes hold on any AVX2 x86-64 CPU (pushlab/numerics.py).
if not pin_numeric_paths() and "numpy" in sys.modules:
    raise RuntimeError("numpy was loaded before tests/conftest.py could pin its code paths")

import pytest  # noqa: E402

from pushlab.vocabulary import SensorProfile  # noqa: E402

#: The run fails when a test leaves a child process running (tests/helpers/child_guard.py).
pytest_plugins = ["tests.helpers.child_guard"]

#: The stiff servo gains that hold the standing pose.
KP, KD = 400.0, 8.0


def _standing_world(control_hz: int = 200, seed: int = 0, sensors: SensorProfile = SensorProfile.REALISTIC):
    """A real world reset to the controller's standing pose, and a stiff-servo command that holds it."""
    from pushlab import robot
    from pushlab.episode.config import EpisodeConfig
    from pushlab.episode.runner import make_controller
    from pushlab.state import JointCommand
    from pushlab.world.physics import World

    pose = make_controller(EpisodeConfig(steps=0, control_hz=control_hz)).initial_pose()
    world = World(control_hz=control_hz, sensors=sensors)
    readings = world.reset(pose, seed=seed)
    n = robot.NUM_JOINTS
    hold = JointCommand(0, q_des=list(pose.q), qd_des=[0.0] * n, kp=[KP] * n, kd=[KD] * n, tau_ff=[0.0] * n)
    return world, readings, hold


@pytest.fixture(scope="session")
def standing_world():
    """``standing_world(control_hz=200, seed=0, sensors="realistic") -> (world, first readings, hold command)``.

    The world's ground truth is ``world.truth()``. A plain function, so any scope may use it."""
    return _standing_world
