"""Ball pushes act where they are aimed: along the push line at every angle, with the level's impulse,
and the bumper that makes it so adds no mass or inertia to the trunk."""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest

from pushlab import robot
from pushlab.config import PUSH_LEVELS
from pushlab.vocabulary import PushMode
from pushlab.world.pushes import PushSpec, nominal_impulse_ns

ANGLES = tuple(range(0, 360, 15))
ANGLE_TOL_DEG = 3.0
IMPULSE_TOL = 0.05


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _delivered(world, hold, spec: PushSpec, max_ticks: int = 200):
    world.schedule_push(spec)
    for _ in range(max_ticks):
        world.step(hold)
        if world.pushes:
            return world.pushes[0]
    raise AssertionError("push not delivered")


@pytest.mark.parametrize("level", list(PUSH_LEVELS))
def test_a_ball_push_acts_along_its_line_with_the_levels_impulse_at_every_angle(level, standing_world):
    lvl = PUSH_LEVELS[level]
    mid = 0.5 * (lvl.speed_min + lvl.speed_max)
    nominal = nominal_impulse_ns(level)
    for angle in ANGLES:
        world, _, hold = standing_world()
        rec = _delivered(world, hold, PushSpec(level, 0.1, float(angle), speed_mps=mid))
        assert rec.mode == PushMode.BALL
        assert abs(_wrap_deg(rec.delivered_angle_deg - angle)) <= ANGLE_TOL_DEG, (level, angle, rec)
        assert rec.impulse_ns == pytest.approx(nominal, rel=IMPULSE_TOL), (level, angle, rec.impulse_ns / nominal)
        along = math.hypot(*rec.impulse_vec_ns) * math.cos(math.radians(rec.delivered_angle_deg - angle))
        assert along == pytest.approx(rec.impulse_ns, rel=1e-9)  # the heading frame is the push's frame


def test_the_heading_frame_impulse_of_an_exact_push_is_its_impulse_at_its_angle(standing_world):
    world, _, hold = standing_world()
    rec = _delivered(world, hold, PushSpec(PushMode.IMPULSE, 0.1, -120.0, impulse_ns=4.0))
    expected = [4.0 * math.cos(math.radians(-120.0)), 4.0 * math.sin(math.radians(-120.0))]
    assert np.allclose(rec.impulse_vec_ns, expected, atol=1e-9)
    assert rec.delivered_angle_deg == pytest.approx(-120.0, abs=1e-6)
    assert set(rec.to_dict()) >= {"impulse_vec_ns", "delivered_angle_deg"}


def test_the_bumper_adds_no_mass_or_inertia_and_is_the_only_torso_geom_the_ball_hits():
    with open(robot.model_xml_path()) as f:
        xml = f.read()
    without = re.sub(rf'<geom name="{robot.BUMPER_GEOM}"[^>]*/>', "", xml)
    assert without != xml
    m, ref = robot.load_model(), mujoco.MjModel.from_xml_string(without)
    trunk = m.body(robot.ROOT_BODY).id
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_subtreemass"):
        assert np.array_equal(getattr(m, field)[trunk], getattr(ref, field)[trunk]), field
    ball, bumper, torso = m.geom(robot.BALL_BODY), m.geom(robot.BUMPER_GEOM), m.geom("torso")
    assert bumper.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER and np.allclose(bumper.pos[:2], 0.0)
    assert np.allclose(m.body_ipos[trunk][:2], 0.0)  # the trunk's COM is on the bumper's axis
    assert bumper.contype[0] & ball.conaffinity[0] and not torso.contype[0] & ball.conaffinity[0]
    half_diagonal = math.hypot(torso.size[0], torso.size[1])
    assert bumper.size[0] >= half_diagonal  # the round section encloses the box
    com_height = robot.geometry().trunk_com_height
    assert abs(com_height - bumper.pos[2]) < bumper.size[1] - ball.size[0]  # the ball meets its side
