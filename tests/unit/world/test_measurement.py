"""Measurement of the plant's state: support polygons, the Fig. 1 region, ZMP and capture-point margins."""

from __future__ import annotations

import math

import pytest

from pushlab.config import GRAVITY, SAFE_MARGIN_M
from pushlab.vocabulary import Region
from pushlab.world.measurement import measure

HL, HW = 0.1, 0.05
LEFT = ((0.0, 0.09, 0.0), 0.0)
RIGHT = ((0.0, -0.09, 0.0), 0.0)
COM = (0.0, 0.0, 0.5)
AT_REST = (0.0, 0.0, 0.0)


def _measure(soles, zmp, com=COM, vel=AT_REST, contact=None):
    contact = contact if contact is not None else [True, True]
    return measure(soles, zmp, [0.01, 0.02], com, vel, contact, HL, HW)


def test_one_sole_with_the_zmp_at_its_centre_is_single_support_safe():
    m = _measure([LEFT], (0.0, 0.09), com=(0.0, 0.09, 0.5), contact=[True, False])
    assert m.region == Region.SINGLE_SUPPORT_SAFE
    assert m.margin == pytest.approx(HW)
    assert m.safe_margin == pytest.approx(HW - SAFE_MARGIN_M)
    assert len(m.support_polygon) == len(m.safe_polygon) == 4
    assert m.zmp_ref == [0.01, 0.02] and m.contact == [True, False] and m.com == [0.0, 0.09, 0.5]


def test_two_soles_give_the_cog_path_between_the_centres_and_double_support_elsewhere():
    assert _measure([LEFT, RIGHT], (0.0, 0.0)).region == Region.COG_PATH
    off = _measure([LEFT, RIGHT], (0.05, 0.0))
    assert off.region == Region.DOUBLE_SUPPORT_SAFE
    assert off.margin == pytest.approx(HL - 0.05)


def test_a_zmp_outside_the_safe_polygon_is_outside_with_a_negative_margin():
    m = _measure([LEFT], (0.2, 0.09), contact=[True, False])
    assert m.region == Region.OUTSIDE
    assert m.margin == pytest.approx(-(0.2 - HL))
    assert m.safe_margin < m.margin < 0.0


def test_without_contact_there_is_no_polygon_no_region_and_no_margin():
    m = _measure([], None, contact=[False, False])
    assert (m.support_polygon, m.safe_polygon, m.region) == ([], [], Region.OUTSIDE)
    assert m.margin is None and m.safe_margin is None and m.cp_margin is None and m.zmp is None


def test_without_a_zmp_the_capture_point_is_still_measured():
    m = _measure([LEFT, RIGHT], None)
    assert m.region == Region.OUTSIDE and m.margin is None
    assert m.cp_margin == pytest.approx(HL)


def test_the_capture_point_is_the_com_plus_its_velocity_over_omega():
    vel = (0.3, -0.1, 0.0)
    m = _measure([LEFT, RIGHT], (0.0, 0.0), vel=vel)
    omega = math.sqrt(GRAVITY / COM[2])
    assert m.capture_point == pytest.approx([vel[0] / omega, vel[1] / omega])
    assert m.cp_margin == pytest.approx(HL - vel[0] / omega)


def test_the_standing_world_measures_both_feet_and_a_safe_zmp(standing_world):
    world, _, hold = standing_world()
    for _ in range(40):
        world.step(hold)
    m, truth = world.measure(), world.truth()
    assert m.contact == [True, True]
    assert m.region in (Region.COG_PATH, Region.DOUBLE_SUPPORT_SAFE)
    assert m.margin > 0.02 and m.zmp == pytest.approx(truth.zmp)  # measured on the plant's ground truth
    assert m.com == pytest.approx(truth.com)
    assert m.to_dict()["region"] == m.region
