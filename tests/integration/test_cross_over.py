"""A push toward the stance side is caught by a step in front of the stance sole, across its line
(issue 16: outward pushes), and the legs never pass through each other (they collide in the
model: ``biped.xml``'s class 4)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pushlab import robot
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.runner import run_episode
from pushlab.vocabulary import PushMode
from pushlab.world.pushes import PushSpec

#: Early in the left stance (the map's +90 deg at 2.6 s cell), pushed to the left: 8.5 N s is
#: above what the robot recovered before the cross-over (7.3 N s, 0.19 m/s).
PUSH = PushSpec(PushMode.IMPULSE, 2.6, 90.0, impulse_ns=8.5)
LEG_PARTS = ("thigh", "shank", "sole")
#: The push lands in the third step: ten more after it.
STEPS = 13


@pytest.fixture(scope="module")
def pushed_outward():
    return run_episode(EpisodeConfig(gait="normal", steps=STEPS, pushes=[PUSH]))


def _poses(log):
    """(tick, model, data) for each tick, the data posed at the logged ground truth."""
    m = robot.load_model()
    d = mujoco.MjData(m)
    q, base, quat = (np.asarray(log[k], dtype=float) for k in ("q", "base_pos", "base_quat"))
    qadr = [m.joint(n).qposadr[0] for n in robot.JOINT_NAMES]
    for k in range(len(q)):
        d.qpos[0:3], d.qpos[3:7], d.qpos[qadr] = base[k], quat[k], q[k]
        mujoco.mj_kinematics(m, d)
        yield k, m, d


def test_an_outward_push_early_in_single_support_is_caught_by_a_step_across_the_stance_sole(pushed_outward):
    s = pushed_outward.summary()
    assert not s["fell"] and s["pushes"][0]["recovered"]
    log = pushed_outward.log
    t = np.asarray(log["t"], dtype=float)
    force = np.asarray(log["foot_force"], dtype=float)
    crossed = []
    for k, m, d in _poses(log):
        if PUSH.time_s < t[k] < PUSH.time_s + 1.0 and min(force[k]) > 50.0:  # both soles loaded after it
            left, right = (d.geom_xpos[m.geom(f"{leg}_sole").id] for leg in robot.LEGS)
            crossed.append(right[1] - left[1])
    # the right sole lands left of the left sole's centre (it started 0.18 m right of it)
    assert crossed and max(crossed) > 0.0


def test_the_legs_never_pass_through_each_other(pushed_outward):
    worst = np.inf
    for _, m, d in _poses(pushed_outward.log):
        for a in LEG_PARTS:
            for b in LEG_PARTS:
                ga, gb = m.geom(f"left_{a}").id, m.geom(f"right_{b}").id
                worst = min(worst, mujoco.mj_geomDistance(m, d, ga, gb, 0.1, None))
    assert worst > -0.01  # they may touch (soft contacts give a few mm), never cross


def test_the_walk_goes_back_to_its_line_after_the_crossed_step(pushed_outward):
    """The crossed step lands about 0.27 m off the walk's line; ten steps later the walk is back on
    it (before the return to the line it ended 0.27 m to the side, where the capture step took it)."""
    s = pushed_outward.summary()
    assert not s["fell"] and s["pushes"][0]["steps_taken"] >= 1
    assert abs(s["lateral_offset_m"]) < 0.02
    assert float(np.max(np.abs(pushed_outward.log["com"][:, 1]))) > 0.1  # it did go off the line
