"""Analytic LIPM bounds and the pieces of the recovery strategies."""

import math

import numpy as np
import pytest

from pushlab.config import GRAVITY
from pushlab.control.recovery.capturability import (
    MAX_STEP_LATERAL_M,
    MAX_STEP_LENGTH_M,
    bounds,
    cop_reach,
    hip_capacity,
    hip_t1_for,
    step_distance,
)
from pushlab.control.recovery.hip import HipPlan, HipStrategy
from pushlab.control.recovery.step import capture_step_target
from pushlab.control.tuning import MIN_LATERAL_GAP_M
from pushlab.vocabulary import StrategySet

OMEGA = math.sqrt(GRAVITY / 0.67)


def test_n_step_capturability_recursion_converges_to_the_closed_form():
    r, l_max, dt = 0.11, 0.3, 0.3
    d = [step_distance(n, r, OMEGA, l_max, dt) for n in range(0, 12)]
    assert d[0] == pytest.approx(r)
    assert all(b > a for a, b in zip(d, d[1:], strict=False))
    assert d[-1] == pytest.approx(step_distance(math.inf, r, OMEGA, l_max, dt), abs=1e-4)
    assert d[1] == pytest.approx(r + l_max * math.exp(-OMEGA * dt))


def test_hip_capacity_matches_its_formula_and_its_inverse():
    tau, inertia, mass = 200.0, 1.5, 30.0
    extra, t1 = hip_capacity(OMEGA, tau, inertia, mass, theta_max=0.3)
    assert t1 == pytest.approx(math.sqrt(0.3 * inertia / tau))
    assert extra == pytest.approx(tau / (mass * GRAVITY) * (1 - math.exp(-OMEGA * t1)) ** 2)
    half = hip_t1_for(extra / 2, OMEGA, tau, mass, t1)
    assert 0 < half < t1
    assert tau / (mass * GRAVITY) * (1 - math.exp(-OMEGA * half)) ** 2 == pytest.approx(extra / 2)


def test_bounds_grow_ankle_hip_step1_step_inf_in_every_direction():
    for angle in (0.0, 30.0, 90.0, 180.0):
        for double in (True, False):
            dv = bounds(0.67, angle, double).as_dv()
            assert 0 < dv["ankle"] < dv["hip"] < dv["step1"] < dv["step_inf"]
    assert cop_reach(0.0, False, 0.18) == pytest.approx(0.11)
    assert cop_reach(90.0, False, 0.18) == pytest.approx(0.05)
    assert cop_reach(90.0, True, 0.18) == pytest.approx(0.14)
    walking = bounds(0.67, 0.0, False).as_dv(offset=0.05)
    assert walking["ankle"] == pytest.approx(OMEGA * 0.06, rel=1e-3)


def test_hip_bang_bang_follows_the_papers_z_hip():
    hip = HipStrategy()
    hip.start(1.0, HipPlan((1.0, 0.0), torque=100.0, t1=0.05))
    first = hip.trunk_torque(1.01)
    second = hip.trunk_torque(1.07)
    assert np.linalg.norm(first) == pytest.approx(100.0)
    assert np.allclose(second, -first)  # tau a(w) - 2 tau a(w - T1)
    assert np.allclose(hip.trunk_torque(1.11), 0.0)  # + tau a(w - T2), T2 = 2 T1
    assert np.allclose(hip.trunk_torque(0.99), 0.0)
    assert abs(first[1]) == pytest.approx(100.0) and first[0] == pytest.approx(0.0)  # a sagittal push: pitch only


def test_hip_acts_against_the_forward_component_of_the_push_only():
    hip = HipStrategy()
    hip.start(0.0, HipPlan((0.0, 1.0), torque=100.0, t1=0.05))
    assert np.allclose(hip.trunk_torque(0.01), 0.0)  # sideways: no trunk roll
    hip.start(0.0, HipPlan((math.sqrt(0.5), math.sqrt(0.5)), torque=100.0, t1=0.05))
    assert np.allclose(hip.trunk_torque(0.01), [0.0, -100.0 * math.sqrt(0.5)])


def test_algorithm1_stiffness_ramps_up_then_resets():
    hip = HipStrategy()
    hip.start(0.0, HipPlan((1.0, 0.0), torque=100.0, t1=0.05))
    assert hip.stiffness(0.02, np.zeros(1)) == hip.kp_min  # during the bang-bang: minimum stiffness
    ks = []
    for i in range(200):
        k = hip.stiffness(0.1 + 0.005 * i, np.zeros(1))
        if k is None:
            break
        ks.append(k)
    assert 5 < len(ks) < 200  # it ramps, then hands back to the gait's stiffness at the maximum
    assert all(b > a for a, b in zip(ks, ks[1:], strict=False))
    assert ks[-1] == hip.kp_max and not hip.active
    hip.start(1.0, HipPlan((1.0, 0.0), torque=100.0, t1=0.05))
    assert hip.stiffness(1.2, np.zeros(1)) > hip.kp_min
    assert hip.stiffness(1.21, np.array([2.0])) is None  # hip angle out of range: reset to the gait's
    assert not hip.active


def test_capture_step_stays_within_reach_and_never_crosses():
    stance = np.array([0.4, 0.09])  # left stance, right swing
    far = capture_step_target(np.array([2.0, -1.0]), stance, "right")
    assert far[0] == pytest.approx(0.4 + MAX_STEP_LENGTH_M)
    assert stance[1] - far[1] == pytest.approx(MAX_STEP_LATERAL_M)
    crossing = capture_step_target(np.array([0.5, 0.3]), stance, "right")
    assert stance[1] - crossing[1] == pytest.approx(MIN_LATERAL_GAP_M)  # stays on its own side


def test_strategy_sets():
    assert StrategySet("none").allowed == set()
    assert StrategySet("ankle").allowed == {"ankle"}
    assert StrategySet("ankle+hip").allowed == {"ankle", "hip"}
    assert StrategySet("ankle+hip+step").allowed == {"ankle", "hip", "step"}


def test_band_names_the_weakest_strategy_whose_bound_covers_the_push():
    from pushlab.analysis.boundary import band

    analytic = {"ankle": 0.1, "hip": 0.2, "step1": 0.4, "step_inf": 0.6}
    assert band(0.05, analytic) == "ankle"
    assert band(0.15, analytic) == "hip"
    assert band(0.2, analytic) == "hip"
    assert band(0.5, analytic) == "step_inf"
    assert band(0.7, analytic) == "beyond"
