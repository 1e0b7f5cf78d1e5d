"""The recovery supervisor: an explicit state machine that chooses ankle, hip or step.

States (``Mode``) and transitions, all in ``RecoverySupervisor.transition``:

    WALKING --(detector fires)--------------------------> DETECTED      strategy := ankle
    DETECTED --(push over, or DECIDE_AFTER_S)-----------> RECOVERING    decide(): ankle | hip | step
    RECOVERING --(t >= window_end)----------------------> WALKING       (at the next tick's start)

Inside RECOVERING (and, harmlessly, in WALKING) two pending decisions wait for their moment:
- ``step_check_at`` (a timer): the hip started with a step possibly needed; at that time a
  capture step follows if the capture point still runs past what the ankles carry.
- ``redecide_at_single`` (a guard): the strategy was chosen on two soles, or a capture step has
  landed; when single support begins the choice is made again with the narrower stance.

The reported ``strategy`` is the strongest one acting in the window; each escalation extends the
window to ``RECOVERY_WINDOW_S`` after it. The supervisor never touches the controller: it returns
plans (``HipPlan``, ``CaptureStep``) that the controller carries out.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from pushlab.control.recovery.capturability import hip_capacity
from pushlab.control.recovery.detector import PushDetector
from pushlab.control.recovery.hip import HipPlan, full_hip_plan, hip_plan
from pushlab.control.tuning import (
    ANKLE_USE,
    DECIDE_AFTER_S,
    MAX_RECOVERY_STEPS,
    PRE_PUSH_TICKS,
    RECOVERY_WINDOW_S,
    REDECIDE_CONE_DEG,
    STEP_RECHECK_S,
)
from pushlab.vocabulary import FALL_NEED, RECOVERY_STRATEGIES, PushLevel, Strategy, StrategySet

#: The strategy a predicted push level asks for (the level policy, instead of the analytic bounds).
LEVEL_STRATEGY = {PushLevel.LOW: Strategy.ANKLE, PushLevel.MEDIUM: Strategy.HIP,
                  PushLevel.MEDIUM_HIGH: Strategy.STEP, PushLevel.HIGH: Strategy.STEP}
#: The strategy a predicted strategy need asks for (a strategy model as the policy); a predicted
#: fall asks for the strongest there is.
NEED_STRATEGY = {**{s.value: s for s in RECOVERY_STRATEGIES}, FALL_NEED: RECOVERY_STRATEGIES[-1]}
#: Sensed impact (horizontal COM velocity change over the push, m/s) -> a push level or a strategy need.
LevelPolicy = Callable[[float], str]


class Mode(StrEnum):
    WALKING = "walking"  # no push being recovered; the detector watches
    DETECTED = "detected"  # a push is acting; the strategy is chosen when it is over
    RECOVERING = "recovering"  # a strategy acts until the recovery window closes


@dataclass(frozen=True)
class CaptureStep:
    """Plan a capture step against this capture-point error (m, world x y); ``first``: no capture
    step of this push has landed yet."""

    xi_err: np.ndarray
    first: bool = False


Action = HipPlan | CaptureStep


@dataclass(frozen=True)
class Observation:
    """What one tick tells the supervisor."""

    t: float
    accel_h: np.ndarray  # horizontal pelvis acceleration, world, m/s^2
    accel_ref: np.ndarray  # the pattern's COM acceleration, m/s^2
    xi_err: np.ndarray  # capture point against the pattern's, m
    com_vel: np.ndarray  # horizontal COM velocity, m/s
    single_support: bool  # the plan's phase now
    in_capture_step: bool  # ... is a capture step


class RecoveryView(Protocol):
    """What the supervisor may ask the controller (read only)."""

    hip_active: bool
    recovery_steps: int

    def ankle_reach(self, direction: np.ndarray) -> float: ...

    def hip_torque_limit(self) -> float: ...


@dataclass(frozen=True)
class BodyModel:
    omega: float  # LIPM natural frequency, 1/s
    trunk_inertia: float  # about the hip pitch axis, kg m^2
    mass: float  # kg


@dataclass
class SupervisorState:
    mode: Mode = Mode.WALKING
    strategy: Strategy = Strategy.WALK
    window_end: float = -math.inf
    detected_at: float | None = None
    step_check_at: float | None = None
    redecide_at_single: bool = False
    steps_landed: int = 0  # capture steps landed since the push was detected
    push_dir: np.ndarray = field(default_factory=lambda: np.zeros(2))  # CP error direction at the decision
    vel_before: np.ndarray = field(default_factory=lambda: np.zeros(2))  # COM velocity before the push
    #: the COM velocity of the last PRE_PUSH_TICKS ticks, oldest first
    vel_recent: deque[np.ndarray] = field(default_factory=lambda: deque(maxlen=PRE_PUSH_TICKS))


class RecoverySupervisor:
    def __init__(self, strategies: StrategySet, body: BodyModel, dt: float, level_policy: LevelPolicy | None = None):
        self.allowed = StrategySet(strategies).allowed
        self.body = body
        self.detector = PushDetector(dt)
        self.level_policy = level_policy
        self.s = SupervisorState()
        self.predicted_levels: list[tuple[float, float, str]] = []  # (t, impact m/s, level)

    @property
    def active(self) -> bool:
        return bool(self.allowed)

    @property
    def recovering(self) -> bool:
        return self.s.mode != Mode.WALKING

    @property
    def strategy(self) -> Strategy:
        return self.s.strategy

    def begin_tick(self, t: float) -> None:
        """RECOVERING -> WALKING once the window has closed."""
        if self.s.mode == Mode.RECOVERING and t >= self.s.window_end:
            self.s.mode = Mode.WALKING

    def transition(self, obs: Observation, view: RecoveryView) -> list[Action]:
        """The one transition function: this tick's state change and the plans it asks for."""
        s, actions = self.s, []
        if s.mode == Mode.WALKING and self.detector.update(obs.t, obs.accel_h, obs.accel_ref, obs.xi_err):
            s.mode, s.detected_at, s.steps_landed = Mode.DETECTED, obs.t, 0
            s.vel_before = s.vel_recent[0] if s.vel_recent else obs.com_vel
            self._escalate(Strategy.ANKLE, obs.t)
        if s.mode == Mode.DETECTED:
            if self.detector.push_over(obs.accel_h, obs.accel_ref) or obs.t - s.detected_at >= DECIDE_AFTER_S:
                s.mode, s.detected_at = Mode.RECOVERING, None
                actions = self._decide(obs, view)
        elif s.step_check_at is not None and obs.t >= s.step_check_at:
            s.step_check_at = None
            actions = self._check_step(obs, view)
        elif s.redecide_at_single and obs.single_support:
            s.redecide_at_single = False
            if s.mode == Mode.RECOVERING and not obs.in_capture_step:
                actions = self._redecide(obs, view)
        s.vel_recent.append(obs.com_vel)
        return actions

    def capture_step_landed(self) -> None:
        """A capture step is done: the next single support decides again."""
        self.s.redecide_at_single = True
        self.s.steps_landed += 1

    def end_tick(self, hip_was_active: bool, in_capture_step: bool) -> None:
        """The reported strategy returns to walk once the window closed and no action runs."""
        s = self.s
        if s.strategy != Strategy.WALK and s.mode == Mode.WALKING and not hip_was_active and not in_capture_step:
            s.strategy = Strategy.WALK

    # -- decisions -----------------------------------------------------------------------------
    def _escalate(self, strategy: Strategy, t: float) -> None:
        s = self.s
        if strategy.rank >= s.strategy.rank or t >= s.window_end:
            s.strategy = strategy
        s.window_end = max(s.window_end, t + RECOVERY_WINDOW_S)

    def _hip(self, plan: HipPlan, t: float) -> list[Action]:
        self._escalate(Strategy.HIP, t)
        return [plan]

    def _step(self, xi_err: np.ndarray, t: float) -> list[Action]:
        self._escalate(Strategy.STEP, t)
        return [CaptureStep(xi_err, self.s.steps_landed == 0)]

    def _capacities(self, view: RecoveryView, direction: np.ndarray) -> tuple[float, float, float]:
        """(CP error the ankles are trusted with, hip torque limit, what the hip adds along ``direction``)."""
        b = self.body
        torque = view.hip_torque_limit()
        hip_extra, _ = hip_capacity(b.omega, torque, b.trunk_inertia, b.mass)
        # the hip acts against the push's forward component only
        return ANKLE_USE * view.ankle_reach(direction), torque, hip_extra * abs(float(direction[0]))

    def _hip_plan(self, need: float, torque: float, direction: np.ndarray) -> HipPlan:
        b = self.body
        return hip_plan(b.omega, need, torque, b.trunk_inertia, b.mass, direction)

    def _decide(self, obs: Observation, view: RecoveryView) -> list[Action]:
        """The push is over: ankle, ankle + hip (a step to follow if needed), or a capture step."""
        s, xi_err = self.s, obs.xi_err
        err = float(np.hypot(*xi_err))
        if err < 1e-6:
            return []
        direction = xi_err / err
        s.push_dir = direction
        if self.level_policy is not None:
            return self._decide_by_level(obs, view, direction)
        ankle, torque, hip_extra = self._capacities(view, direction)
        s.redecide_at_single = not obs.single_support  # decided on two soles: again on one
        if err <= ankle or self.allowed == {Strategy.ANKLE}:
            return []
        if Strategy.STEP in self.allowed and err > ankle + hip_extra:
            if Strategy.HIP not in self.allowed:
                return self._step(xi_err, obs.t)
            s.step_check_at = obs.t + STEP_RECHECK_S  # escalate only if the hip falls short
        if Strategy.HIP in self.allowed:
            return self._hip(self._hip_plan(err - ankle, torque, direction), obs.t)
        return []

    def _check_step(self, obs: Observation, view: RecoveryView) -> list[Action]:
        err = float(np.hypot(*obs.xi_err))
        if err > 1e-6 and err > ANKLE_USE * view.ankle_reach(obs.xi_err / err):
            return self._step(obs.xi_err, obs.t)
        return []

    def _redecide(self, obs: Observation, view: RecoveryView) -> list[Action]:
        """The support has narrowed to one sole since the strategy was chosen: choose again."""
        s, xi_err = self.s, obs.xi_err
        err = float(np.hypot(*xi_err))
        if err < 1e-6 or s.step_check_at is not None:
            return []
        direction = xi_err / err
        if float(np.dot(direction, s.push_dir)) < math.cos(math.radians(REDECIDE_CONE_DEG)):
            return []  # only an error along the push is the push's; the rest is the walk's to absorb
        reach, torque, hip_extra = self._capacities(view, direction)
        hip_left = Strategy.HIP in self.allowed and not view.hip_active
        if not hip_left:
            hip_extra = 0.0
        step_left = view.recovery_steps < MAX_RECOVERY_STEPS
        if Strategy.STEP in self.allowed and step_left and err > reach + hip_extra:
            return self._step(xi_err, obs.t)
        if hip_left and err > reach:
            return self._hip(self._hip_plan(err - reach, torque, direction), obs.t)
        return []

    def _decide_by_level(self, obs: Observation, view: RecoveryView, direction: np.ndarray) -> list[Action]:
        """The level policy: the classifier's push level (or strategy need) picks the strategy,
        capped by the set."""
        impact = float(np.hypot(*(obs.com_vel - self.s.vel_before)))
        level = self.level_policy(impact)
        self.predicted_levels.append((obs.t, impact, level))
        want = LEVEL_STRATEGY.get(level) or NEED_STRATEGY.get(level, Strategy.ANKLE)
        while want != Strategy.ANKLE and want not in self.allowed:
            want = Strategy.HIP if want == Strategy.STEP else Strategy.ANKLE
        if want == Strategy.STEP:
            return self._step(obs.xi_err, obs.t)
        if want == Strategy.HIP:
            b = self.body
            return self._hip(full_hip_plan(b.omega, view.hip_torque_limit(), b.trunk_inertia, b.mass, direction),
                             obs.t)
        return []
