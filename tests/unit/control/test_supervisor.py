"""The recovery supervisor's transitions, tick by tick, against a fixed view of the robot.

The view stands for what the controller answers (ankle reach, hip torque); the supervisor is the
real one, with its real detector and the analytic hip capacity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from pushlab.control.recovery.capturability import hip_capacity
from pushlab.control.recovery.hip import HipPlan
from pushlab.control.recovery.supervisor import BodyModel, CaptureStep, Mode, Observation, RecoverySupervisor
from pushlab.control.tuning import ANKLE_USE, DECIDE_AFTER_S, RECOVERY_WINDOW_S, STEP_RECHECK_S
from pushlab.vocabulary import Strategy, StrategySet

DT = 0.005
BODY = BodyModel(omega=math.sqrt(9.81 / 0.667), trunk_inertia=1.57, mass=31.4)
ZERO = np.zeros(2)
PUSH_ACCEL = np.array([20.0, 0.0])  # well past the 6 m/s^2 threshold


@dataclass
class View:
    reach: float = 0.05  # m of CoP travel along any direction
    torque: float = 216.0
    hip_active: bool = False
    recovery_steps: int = 0

    def ankle_reach(self, direction: np.ndarray) -> float:
        return self.reach

    def hip_torque_limit(self) -> float:
        return self.torque


def obs(t: float, accel=ZERO, xi_err=ZERO, single=False, capture_step=False, com_vel=ZERO) -> Observation:
    return Observation(t, np.asarray(accel, float), ZERO, np.asarray(xi_err, float), np.asarray(com_vel, float),
                       single, capture_step)


def hip_extra(view: View) -> float:
    return hip_capacity(BODY.omega, view.torque, BODY.trunk_inertia, BODY.mass)[0]


def detect_and_decide(sup: RecoverySupervisor, view: View, xi_err, t0=1.0, single=False):
    """A push acts for two ticks, then the acceleration is back: returns the decision's actions."""
    sup.begin_tick(t0)
    assert sup.transition(obs(t0, PUSH_ACCEL, xi_err, single), view) == []
    assert sup.s.mode == Mode.DETECTED and sup.strategy == Strategy.ANKLE
    sup.begin_tick(t0 + DT)
    assert sup.transition(obs(t0 + DT, PUSH_ACCEL, xi_err, single), view) == []
    assert sup.s.mode == Mode.DETECTED
    sup.begin_tick(t0 + 2 * DT)
    actions = sup.transition(obs(t0 + 2 * DT, ZERO, xi_err, single), view)
    assert sup.s.mode == Mode.RECOVERING
    return actions


def test_quiet_walking_stays_walking():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    for k in range(400):
        sup.begin_tick(k * DT)
        assert sup.transition(obs(k * DT, xi_err=[0.01, 0.0]), view) == []
    assert sup.s.mode == Mode.WALKING and sup.strategy == Strategy.WALK and not sup.recovering


def test_a_push_within_the_ankles_reach_is_left_to_the_ankles():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    assert detect_and_decide(sup, view, [0.8 * ANKLE_USE * view.reach, 0.0]) == []
    assert sup.strategy == Strategy.ANKLE and sup.recovering
    assert sup.s.window_end == pytest.approx(1.0 + RECOVERY_WINDOW_S)


def test_the_decision_waits_at_most_decide_after_s_while_the_push_acts():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    t = 1.0
    while True:
        sup.begin_tick(t)
        sup.transition(obs(t, PUSH_ACCEL, [0.01, 0.0]), view)
        if sup.s.mode == Mode.RECOVERING:
            break
        t += DT
    assert t - 1.0 == pytest.approx(DECIDE_AFTER_S, abs=DT)


def test_beyond_the_ankles_the_hip_acts_against_the_push():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    err = ANKLE_USE * view.reach + 0.5 * hip_extra(view)
    (plan,) = detect_and_decide(sup, view, [err, 0.0])
    assert isinstance(plan, HipPlan) and plan.direction == (1.0, 0.0) and plan.torque == view.torque
    assert plan.t1 > 0.0 and sup.strategy == Strategy.HIP
    assert sup.s.step_check_at is None  # the hip is enough: no step considered


def test_beyond_ankles_and_hip_a_step_follows_the_hip_if_the_capture_point_still_runs_away():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    err = np.array([ANKLE_USE * view.reach + hip_extra(view) + 0.02, 0.0])
    (plan,) = detect_and_decide(sup, view, err)
    assert isinstance(plan, HipPlan) and sup.s.step_check_at == pytest.approx(1.0 + 2 * DT + STEP_RECHECK_S)
    check_at, actions, t = sup.s.step_check_at, [], 1.0
    for k in range(3, 40):
        t = 1.0 + k * DT
        sup.begin_tick(t)
        actions = sup.transition(obs(t, xi_err=err), view)
        if actions:
            break
    (step,) = actions
    assert t >= check_at and t - check_at < DT
    assert isinstance(step, CaptureStep) and np.array_equal(step.xi_err, err)
    assert sup.strategy == Strategy.STEP and sup.s.step_check_at is None


def test_the_step_check_passes_when_the_hip_has_brought_the_capture_point_back():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    detect_and_decide(sup, view, [ANKLE_USE * view.reach + hip_extra(view) + 0.02, 0.0])
    t = sup.s.step_check_at
    sup.begin_tick(t)
    assert sup.transition(obs(t, xi_err=[0.5 * ANKLE_USE * view.reach, 0.0]), view) == []
    assert sup.strategy == Strategy.HIP


@pytest.mark.parametrize("strategies, expected", [
    (StrategySet.ANKLE, []), (StrategySet.ANKLE_HIP, [HipPlan]), (StrategySet.ANKLE_HIP_STEP, [HipPlan]),
])
def test_the_strategy_set_caps_the_escalation(strategies, expected):
    sup, view = RecoverySupervisor(strategies, BODY, DT), View()
    actions = detect_and_decide(sup, view, [0.5, 0.0])  # far beyond every bound
    assert [type(a) for a in actions] == expected


def test_without_the_hip_a_large_push_is_answered_by_a_step_at_once():
    sup = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT)
    sup.allowed = StrategySet.ANKLE_HIP_STEP.allowed - {Strategy.HIP}
    (step,) = detect_and_decide(sup, View(), [0.5, 0.0])
    assert isinstance(step, CaptureStep)


def test_a_choice_made_on_two_soles_is_made_again_when_single_support_begins():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View(reach=0.08)
    err = np.array([0.9 * ANKLE_USE * 0.08, 0.0])
    assert detect_and_decide(sup, view, err, single=False) == []
    assert sup.s.redecide_at_single
    view.reach = 0.02  # one sole: the CoP reaches less far
    t = 1.2
    sup.begin_tick(t)
    actions = sup.transition(obs(t, xi_err=err, single=True), view)
    assert [type(a) for a in actions] == [CaptureStep] and not sup.s.redecide_at_single


def test_a_re_decision_ignores_errors_far_off_the_pushs_direction():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View(reach=0.08)
    detect_and_decide(sup, view, [0.9 * ANKLE_USE * 0.08, 0.0])
    view.reach = 0.02
    sup.begin_tick(1.2)
    assert sup.transition(obs(1.2, xi_err=[0.0, 0.2], single=True), view) == []  # 90 deg off the push
    assert not sup.s.redecide_at_single


def test_the_window_closes_and_the_reported_strategy_returns_to_walk():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View()
    detect_and_decide(sup, view, [0.01, 0.0])
    end = sup.s.window_end
    sup.begin_tick(end - DT)
    sup.transition(obs(end - DT), view)
    sup.end_tick(hip_was_active=False, in_capture_step=False)
    assert sup.recovering and sup.strategy == Strategy.ANKLE
    sup.begin_tick(end)
    assert sup.s.mode == Mode.WALKING
    sup.transition(obs(end), view)
    sup.end_tick(hip_was_active=True, in_capture_step=False)
    assert sup.strategy == Strategy.ANKLE  # a hip action still running keeps it reported
    sup.end_tick(hip_was_active=False, in_capture_step=False)
    assert sup.strategy == Strategy.WALK


@pytest.mark.parametrize("level, strategies, expected", [
    ("low", StrategySet.ANKLE_HIP_STEP, []),
    ("medium", StrategySet.ANKLE_HIP_STEP, [HipPlan]),
    ("high", StrategySet.ANKLE_HIP_STEP, [CaptureStep]),
    ("high", StrategySet.ANKLE_HIP, [HipPlan]),
    ("medium-high", StrategySet.ANKLE, []),
])
def test_the_level_policy_picks_the_strategy_capped_by_the_set(level, strategies, expected):
    impacts = []

    def policy(impact: float) -> str:
        impacts.append(impact)
        return level

    sup, view = RecoverySupervisor(strategies, BODY, DT, level_policy=policy), View()
    t0 = 1.0
    sup.begin_tick(t0 - DT)
    sup.transition(obs(t0 - DT, com_vel=[0.25, 0.0]), view)  # the velocity before the push
    actions = detect_and_decide(sup, view, [0.01, 0.0], t0=t0)
    assert [type(a) for a in actions] == expected
    assert impacts == [pytest.approx(0.25)] and sup.predicted_levels[0][2] == level


def test_a_capture_step_is_the_pushs_first_until_one_has_landed_since_it_was_detected():
    sup, view = RecoverySupervisor(StrategySet.ANKLE_HIP_STEP, BODY, DT), View(reach=0.08)
    sup.allowed = StrategySet.ANKLE_HIP_STEP.allowed - {Strategy.HIP}
    (step,) = detect_and_decide(sup, view, [0.5, 0.0])
    assert isinstance(step, CaptureStep) and step.first
    sup.capture_step_landed()
    view.reach = 0.02
    sup.begin_tick(1.3)
    (again,) = sup.transition(obs(1.3, xi_err=[0.5, 0.0], single=True), view)
    assert isinstance(again, CaptureStep) and not again.first
    sup.begin_tick(1.0 + RECOVERY_WINDOW_S + 1.0)  # the window closes; a new push
    (step,) = detect_and_decide(sup, view, [0.5, 0.0], t0=1.0 + RECOVERY_WINDOW_S + 1.0)
    assert step.first
