"""The double support after a push's first capture step from behind starts its ZMP reference at the
tracked capture point (issue 16: pushed from behind, the weight did not move onto the new sole)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab.config import GAITS, GRAVITY
from pushlab.control.footsteps import plan_walk
from pushlab.control.pattern import WalkPattern
from pushlab.control.recovery.step import CaptureTiming, capture_swing, from_behind, landing_zmp, replan
from pushlab.control.tuning import BEHIND_CONE_DEG, LANDING_ZMP_MAX

GAIT = GAITS["normal"]
DT = 0.005
OLD, NEW = np.array([0.40, 0.09]), np.array([0.66, -0.13])


def test_the_start_is_the_capture_point_projected_on_the_way_to_the_new_sole():
    way = NEW - OLD
    on_way = OLD + 0.3 * way
    beside = on_way + 0.05 * np.array([way[1], -way[0]]) / np.linalg.norm(way)  # 5 cm off the line
    assert np.allclose(landing_zmp(OLD, NEW, beside), on_way)


def test_the_start_is_at_most_part_way_and_never_behind_the_old_sole():
    assert np.allclose(landing_zmp(OLD, NEW, NEW + 0.2), OLD + LANDING_ZMP_MAX * (NEW - OLD))
    assert np.allclose(landing_zmp(OLD, NEW, OLD - np.array([0.1, 0.0])), OLD)
    assert np.allclose(landing_zmp(OLD, OLD, NEW), OLD)  # no way to go


@pytest.mark.parametrize("deg, behind", [(0.0, True), (BEHIND_CONE_DEG - 1.0, True), (-(BEHIND_CONE_DEG - 1.0), True),
                                         (BEHIND_CONE_DEG + 1.0, False), (90.0, False), (180.0, False)])
def test_from_behind_is_a_cone_about_the_walk(deg, behind):
    a = math.radians(deg)
    assert from_behind(np.array([math.cos(a), math.sin(a)])) is behind
    assert not from_behind(np.zeros(2))


def _pattern_with_capture_step(xi_err: np.ndarray) -> tuple[WalkPattern, int]:
    """A walk whose double support before its first step is re-planned with a capture step
    (and the index of its swing)."""
    w = GAIT.step_width / 2.0
    feet = {"left": np.array([0.0, w, 0.0]), "right": np.array([0.0, -w, 0.0])}
    pat = WalkPattern(GAIT, 6, 0.25, DT, 0.667, np.zeros(3), feet)
    plan = plan_walk(GAIT, 6, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single") - 1
    omega = math.sqrt(GRAVITY / 0.667)
    trunk = (np.zeros(2), np.zeros(2))
    phases, _ = capture_swing(plan, i, plan.phases[i].t0 + 0.1, feet, GAIT, xi_err, omega,
                              {"left": 0.9, "right": 0.1}, trunk)
    pat.replace_plan(replan(plan, i, phases[-1], GAIT, 0.25, 3, phases[:-1]), i)
    return pat, i + len(phases) - 1


def _tracked(timing: CaptureTiming, xi: np.ndarray) -> None:
    for _ in range(200):  # the low-passed DCM settles on xi
        timing.dcm.update(xi, np.zeros(2), walking=False)


def test_a_first_capture_step_from_behind_starts_its_double_support_at_the_capture_point():
    pat, i = _pattern_with_capture_step(np.array([0.1, 0.0]))
    ds = pat.plan.phases[i + 1]
    old, new = ds.zmp_from.copy(), ds.zmp_to.copy()
    timing = CaptureTiming(DT)
    xi = old + 0.3 * (new - old)
    _tracked(timing, xi)
    timing.planned(pat, i, np.array([0.1, 0.0]), first=True)
    assert np.allclose(pat.plan.phases[i + 1].zmp_from, xi)
    k = int(round(ds.t0 / DT)) + 1
    assert np.allclose(pat.zmp_ref[k], xi + (new - xi) * DT / ds.duration)  # the reference was rebuilt


@pytest.mark.parametrize("xi_err, first", [(np.array([0.0, 0.1]), True), (np.array([0.1, 0.0]), False)])
def test_a_sideways_capture_step_or_a_later_one_keeps_its_double_support_on_the_old_sole(xi_err, first):
    pat, i = _pattern_with_capture_step(xi_err)
    ds = pat.plan.phases[i + 1]
    old, ref = ds.zmp_from.copy(), pat.zmp_ref.copy()
    timing = CaptureTiming(DT)
    _tracked(timing, ds.zmp_to)
    timing.planned(pat, i, xi_err, first)
    assert np.array_equal(pat.plan.phases[i + 1].zmp_from, old) and np.array_equal(pat.zmp_ref, ref)
