"""Support polygons, margins and the Fig. 1 regions."""

import math
import random

import pytest

from pushlab.support import classify_region, convex_polygon, signed_distance, sole_corners, support_polygon

HL, HW = 0.12, 0.06


def test_signed_distance_inside_and_outside_a_rectangle():
    rect = sole_corners((0.0, 0.0), 0.0, HL, HW)
    assert signed_distance(rect, (0.0, 0.0)) == pytest.approx(HW)
    assert signed_distance(rect, (0.1, 0.0)) == pytest.approx(0.02)
    assert signed_distance(rect, (0.15, 0.0)) == pytest.approx(-0.03)
    assert signed_distance(rect, (0.15, 0.1)) == pytest.approx(-math.hypot(0.03, 0.04))


def test_hull_of_two_soles_and_rotation():
    left = ((0.1, 0.09), 0.0)
    right = ((0.0, -0.09), 0.0)
    poly = support_polygon([left, right], HL, HW)
    assert len(poly) == 6  # the two outer corners of each sole overlap the hull's edges
    assert signed_distance(poly, (0.05, 0.0)) > 0.04
    rotated = sole_corners((0.0, 0.0), math.pi / 2, HL, HW)
    assert signed_distance(rotated, (0.0, 0.1)) == pytest.approx(0.02)
    assert convex_polygon([(0, 0), (1, 0), (0, 1), (0.2, 0.2)]) == [(0, 0), (1, 0), (0, 1)]


def test_regions_of_the_paper_fig1():
    left = ((0.0, 0.09), 0.0)
    right = ((0.0, -0.09), 0.0)
    safe_single = support_polygon([left], HL, HW, 0.01)
    assert classify_region((0.0, 0.09), [left], safe_single) == "single_support_safe"
    assert classify_region((0.115, 0.09), [left], safe_single) == "outside"
    safe_double = support_polygon([left, right], HL, HW, 0.01)
    assert classify_region((0.0, 0.0), [left, right], safe_double) == "cog_path"
    assert classify_region((0.08, 0.0), [left, right], safe_double) == "double_support_safe"
    assert classify_region(None, [], None) == "outside"


def test_regions_are_the_vocabulary_members_in_fig1_order():
    from pushlab.vocabulary import Region

    left = ((0.0, 0.09), 0.0)
    safe_single = support_polygon([left], HL, HW, 0.01)
    region = classify_region((0.0, 0.09), [left], safe_single)
    assert isinstance(region, Region) and region is Region.SINGLE_SUPPORT_SAFE
    assert list(Region) == ["single_support_safe", "double_support_safe", "cog_path", "outside"]  # label tie order


def test_sole_corners_are_the_rotated_local_corners_bit_for_bit():
    """The corners written out term by term equal ``c + R (x, y)`` over the local corners, as
    the loop over them computed it (``a + (-b)`` is ``a - b`` exactly)."""
    rng = random.Random(7)
    for _ in range(2000):
        center = (rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0))
        yaw, hl, hw = rng.uniform(-math.pi, math.pi), rng.uniform(0.01, 0.2), rng.uniform(0.01, 0.1)
        c, s = math.cos(yaw), math.sin(yaw)
        local = ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
        reference = [(center[0] + c * x - s * y, center[1] + s * x + c * y) for x, y in local]
        assert sole_corners(center, yaw, hl, hw) == reference
