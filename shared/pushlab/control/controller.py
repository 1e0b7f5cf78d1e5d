"""The walking controller: ``WalkingController.step(state) -> JointCommand``, once per control tick.

Plain synchronous code: the in-process episode, the controller service and the dataset sweeps
all call it, so they agree bit for bit. Its input is ``SensorReadings`` and nothing else: the
state estimator (``control.estimation``) turns them into the ``Estimate`` the tick works on.
A tick, in order:

0. estimation: orientation, base velocity, contacts, COM, centres of pressure from the sensors;
1. the plan follows the feet: a swing that met the floor early lands, completed phases advance;
2. the recovery supervisor sees the capture-point error and the pelvis acceleration and may ask
   for a hip action or a capture step (``control.recovery``);
3. the preview controller advances the COM pattern; the swing sole moves along its profile;
4. feedback: stabiliser (ankle CoP, weight split), trunk attitude and heading through the hips;
5. posture: leg IK, gravity compensation, the hip action's torques and Algorithm 1 stiffness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pushlab import robot
from pushlab.config import CONTACT_FRACTION, CONTROL_HZ, GAITS, GRAVITY, SAFE_MARGIN_M, Gait
from pushlab.control.estimation.estimator import Estimate, StateEstimator
from pushlab.control.footsteps import Phase, other, swing_sole
from pushlab.control.frames import horizontal_accel, trunk_roll_pitch
from pushlab.control.heading import HeadingControl
from pushlab.control.pattern import PatternBlend, WalkPattern
from pushlab.control.posture import (
    ANKLE_PITCH,
    ANKLE_ROLL,
    HIP_PITCH,
    HIP_ROLL,
    LEG_SLICE,
    InitialPose,
    LegIK,
    PostureModel,
    left_share,
    stand_pose,
)
from pushlab.control.recovery.hip import HipStrategy
from pushlab.control.recovery.step import (
    CaptureTiming,
    blends,
    replan,
    start_capture,
    swing_lift,
    touchdown_swing,
)
from pushlab.control.recovery.supervisor import (
    BodyModel,
    CaptureStep,
    LevelPolicy,
    Observation,
    RecoverySupervisor,
)
from pushlab.control.stabilizer import Stabilizer, StabilizerGains, StabilizerOutput
from pushlab.control.tuning import (
    COM_ADAPT_S,
    EARLY_TOUCHDOWN_FROM,
    EARLY_TOUCHDOWN_MIN_STEP_M,
    HIP_TORQUE_USE,
    KD_LEG,
    KP_LEG,
    RECOVERY_DS_ANKLE_GAIN,
    RECOVERY_FORCE_GAIN,
    REPLAN_BLEND_S,
    STEP_STANCE_ANKLE_KP,
    TOUCHDOWN_FRACTION,
)
from pushlab.state import JointCommand, SensorReadings
from pushlab.support import ray_exit_distance, support_polygon
from pushlab.vocabulary import Strategy, StrategySet, Support


@dataclass
class WalkingOptions:
    """What a caller chooses about the controller (everything tuned lives in ``control.tuning``)."""

    strategies: StrategySet = StrategySet.ANKLE_HIP_STEP
    #: when set, the predicted push level picks the strategy instead of the analytic bounds
    #: (``pushlab.analysis.level_policy.push_level_policy`` wraps a trained model)
    push_level_policy: LevelPolicy | None = None
    gains: StabilizerGains = field(default_factory=StabilizerGains)


@dataclass
class _Targets:
    """One tick's pattern targets before feedback."""

    support: Support
    ref_now: np.ndarray
    com_ref_xy: np.ndarray
    soles: dict[str, np.ndarray]
    swing_progress: float


class WalkingController:
    def __init__(self, gait: Gait | str = "normal", steps: int = 10, speed: float | None = None,
                 control_hz: int = CONTROL_HZ, options: WalkingOptions | None = None):
        self.gait = GAITS[gait] if isinstance(gait, str) else gait
        self.speed = self.gait.default_speed if speed is None else float(speed)
        self.dt = 1.0 / control_hz
        self.geo = robot.geometry()
        self.opt = options or WalkingOptions()
        self.stab = Stabilizer(self.opt.gains, self.dt)
        self.posture = PostureModel()
        self.ik = LegIK(self.geo)
        self.steps_planned = steps
        half_w = self.gait.step_width / 2.0
        feet = {"left": np.array([0.0, half_w, 0.0]), "right": np.array([0.0, -half_w, 0.0])}
        self.q0, self.base0, com0 = stand_pose(self.ik, self.posture, feet, self.gait.hip_height)
        self.z_c = float(com0[2])
        self.omega = math.sqrt(GRAVITY / self.z_c)
        self.pattern = WalkPattern(self.gait, steps, self.speed, self.dt, self.z_c, com0, feet)
        self.com_offset = com0 - self.base0  # COM minus pelvis of the commanded posture
        self.k = 0
        self.steps_completed = 0
        self.recovery_steps = 0
        self._q_prev = self.q0.copy()
        self._com_cmd_prev = com0[:2].copy()
        self._soft_ankle_until = -math.inf
        self.done = False
        body = BodyModel(self.omega, self.geo.trunk_inertia_pitch, self.geo.mass)
        self.supervisor = RecoverySupervisor(self.opt.strategies, body, self.dt, self.opt.push_level_policy)
        self.hip = HipStrategy()
        self.heading = HeadingControl(self.opt.gains.heading, self.dt)
        self._touchdown_n = TOUCHDOWN_FRACTION * self.geo.mass * GRAVITY  # a sole carrying this has landed
        self._state: Estimate | None = None
        self.timing = CaptureTiming(self.dt)  # step timing adaptation of capture steps
        self._ref_blend = PatternBlend(REPLAN_BLEND_S)  # the trunk target's lag behind a restarted pattern
        self.estimator = StateEstimator(self.dt)
        self._kp = np.concatenate([KP_LEG, KP_LEG])
        self._kd = np.concatenate([KD_LEG, KD_LEG]).tolist()

    @property
    def feet(self) -> dict[str, np.ndarray]:
        return self.pattern.feet

    @property
    def plan(self):
        return self.pattern.plan

    @property
    def detector(self):
        return self.supervisor.detector

    @property
    def predicted_levels(self) -> list[tuple[float, float, str]]:
        return self.supervisor.predicted_levels

    def initial_pose(self) -> InitialPose:
        return InitialPose(list(map(float, self.base0)), [1.0, 0.0, 0.0, 0.0], list(map(float, self.q0)))

    # -- the control tick ----------------------------------------------------------------------
    def step(self, readings: SensorReadings) -> JointCommand:
        if not isinstance(readings, SensorReadings):
            raise TypeError(f"the controller takes SensorReadings only, not {type(readings).__name__}")
        t = self.k * self.dt
        self._state = state = self.estimator.update(readings)
        self.supervisor.begin_tick(t)
        self._early_touchdown(t, state)
        self._advance_phase(t, state)
        com = np.asarray(state.com[:2])
        if self.supervisor.active:
            self._recovery_tick(t, state, com)
        ref_now, com_ref_xy = self.pattern.advance_preview(self.k)
        targets = _pattern_targets(self.pattern.phase, self.feet, self.gait, t + self.dt, ref_now, com_ref_xy)
        share_left = left_share(targets.support, self.feet, ref_now)
        fb = self._stabilize(state, targets, share_left)
        base = self._trunk_target(com, com_ref_xy)
        q_des = self.ik.solve(base, targets.soles["left"], targets.soles["right"])
        kp = self._kp.copy()  # both legs' stiffness, lowered below where the tick asks
        hip_active = self.hip.active
        self._attitude(state, targets, fb, hip_active, q_des)
        if t < self._soft_ankle_until and targets.support != Support.DOUBLE:
            s0 = LEG_SLICE[targets.support].start
            kp[s0 + ANKLE_PITCH] = kp[s0 + ANKLE_ROLL] = STEP_STANCE_ANKLE_KP
        self.posture.com(base, q_des)  # the gravity torques below are for the commanded posture
        tau_ff = self.posture.gravity_torques(share_left)
        if hip_active:
            self.hip.apply(t, state.q, targets.support, q_des, kp, tau_ff)
        qd_des = (q_des - self._q_prev) / self.dt if self.k > 0 else np.zeros_like(q_des)
        self._q_prev = q_des
        self.k += 1
        self.done = t >= self.plan.end_time
        self.supervisor.end_tick(hip_active, self.pattern.phase.recovery)
        return JointCommand(
            seq=readings.seq, q_des=q_des.tolist(), qd_des=qd_des.tolist(), kp=kp.tolist(), kd=list(self._kd),
            tau_ff=tau_ff.tolist(), strategy=self.supervisor.strategy, zmp_ref=ref_now.tolist(),
            com_ref=[*com_ref_xy.tolist(), self.z_c], support=targets.support,
            steps_completed=self.steps_completed, recovery_steps=self.recovery_steps, done=self.done,
            **_estimate_report(state),
        )

    def _stabilize(self, state: Estimate, targets: _Targets, share_left: float) -> StabilizerOutput:
        """Stabiliser feedback; while recovering in double support each sole's CoP goes to its centre
        and the weight follows the plan faster (a capture step lands on a stiff leg)."""
        support, recovering = targets.support, self.supervisor.recovering
        cop_ref = {leg: (targets.ref_now if support == leg else None) for leg in robot.LEGS}
        ds_gain = None
        if recovering and support == Support.DOUBLE:
            cop_ref = {leg: self.feet[leg][:2] for leg in robot.LEGS}
            ds_gain = RECOVERY_DS_ANKLE_GAIN
        scale = RECOVERY_FORCE_GAIN if recovering else 1.0
        fb = self.stab.update(state.foot_cop, state.foot_force, cop_ref, share_left, support == Support.DOUBLE,
                              scale, ds_gain)
        for leg in robot.LEGS:
            targets.soles[leg][2] += fb.foot_dz[leg]
        return fb

    def _trunk_target(self, com: np.ndarray, com_ref_xy: np.ndarray) -> np.ndarray:
        """The pelvis target under the COM pattern; the trunk-to-COM offset is learnt while walking."""
        if not self.supervisor.recovering:
            self.com_offset[:2] += (self.dt / COM_ADAPT_S) * (com - self._com_cmd_prev)
        xy = com_ref_xy - self.com_offset[:2] - self._ref_blend.step(self.dt)  # lagging a restarted pattern
        base = np.array([xy[0], xy[1], self.gait.hip_height])
        self._com_cmd_prev = com_ref_xy.copy()
        return base

    def _attitude(self, state: Estimate, targets: _Targets, fb: StabilizerOutput, hip_active: bool,
                  q_des: np.ndarray) -> None:
        """Ankle offsets of the stabiliser; trunk roll and pitch (unless the hip acts) and heading."""
        quat = list(state.base_quat)
        roll, pitch = trunk_roll_pitch(quat)
        trunk_gain = 0.0 if hip_active else self.opt.gains.trunk
        for leg in robot.LEGS:
            s0 = LEG_SLICE[leg].start
            q_des[s0 + ANKLE_PITCH] += fb.ankle_pitch[leg]
            q_des[s0 + ANKLE_ROLL] += fb.ankle_roll[leg]
            if targets.support in (Support.DOUBLE, leg):
                q_des[s0 + HIP_ROLL] += trunk_gain * roll
                q_des[s0 + HIP_PITCH] += trunk_gain * pitch
        self.heading.apply(quat, targets.support, targets.swing_progress, q_des)

    # -- the plan follows the feet ---------------------------------------------------------------
    def _advance_phase(self, t: float, state: Estimate) -> None:
        i = self.plan.phase_at(t)
        while self.pattern.phase_index < i:  # footsteps completed since the last tick
            prev = self.pattern.phase
            if prev.kind == "single":
                self.steps_completed += 1
                leg = other(prev.stance)
                self.feet[leg][:2] = prev.swing_to
                if prev.recovery:
                    self.supervisor.capture_step_landed()
                else:
                    landed = np.asarray(state.foot_pos[robot.LEGS.index(leg)][:2], dtype=float)
                    delta = self.pattern.follow_landing(self.pattern.phase_index, leg, landed)
                    if delta is not None:
                        self._com_cmd_prev += delta
            self.pattern.phase_index += 1

    def _replan(self, swing_phase: Phase, state: Estimate, transfer: list[Phase] | None = None,
                blend: bool = True, restart: bool = True) -> None:
        """Re-plan; the pattern restarts from the measured COM state (``blend``: gradually)."""
        steps_left = max(0, self.steps_planned - self.steps_completed - 1)
        i = self.pattern.phase_index
        self.pattern.replace_plan(replan(self.plan, i, swing_phase, self.gait, self.speed, steps_left, transfer), i)
        zmp = None if state.zmp is None else np.asarray(state.zmp)
        if restart:  # with blend, the trunk target's lag behind the restarted pattern
            self._ref_blend.restart(*self.pattern.restart(np.asarray(state.com[:2]), np.asarray(state.com_vel[:2]),
                                                          zmp, blend))

    def _early_touchdown(self, t: float, state: Estimate) -> None:
        """A swing that meets the floor early lands there and then: a capture step always, a planned
        step while recovering with the step strategy allowed (that re-plans the footsteps)."""
        ph = self.pattern.phase
        walking_step = Strategy.STEP in self.supervisor.allowed and self.supervisor.recovering
        if ph.kind != "single" or not (ph.recovery or walking_step):
            return
        if not ph.recovery and float(np.hypot(*(ph.swing_to - ph.swing_from))) < EARLY_TOUCHDOWN_MIN_STEP_M:
            return  # a planned step (nearly) in place lands when planned: it is near the floor throughout
        if t - ph.t0 < EARLY_TOUCHDOWN_FROM * ph.duration or t >= ph.t1:
            return
        i = robot.LEGS.index(other(ph.stance))
        if state.foot_force[i] < self._touchdown_n:
            return
        landed = np.asarray(state.foot_pos[i][:2], dtype=float)
        _anchor_feet(self.feet, state, self._touchdown_n)
        self._replan(touchdown_swing(ph, t, self.feet[ph.stance][:2].copy(), landed), state,
                     blend=self.timing.step is not None)
        self._soft_ankle_until = min(self._soft_ankle_until, t)

    # -- recovery --------------------------------------------------------------------------------
    def _recovery_tick(self, t: float, state: Estimate, com: np.ndarray) -> None:
        """Hot path (every tick): the capture points in floats, arrays for the supervisor."""
        pattern = self.pattern.preview.state  # the pattern at time t
        (px, pvx, pax), (py, pvy, pay) = pattern.tolist()
        w = self.omega
        rx, ry = px + pvx / w, py + pvy / w  # the pattern's capture point
        cx, cy = com.tolist()
        vx, vy = state.com_vel[0:2]
        xi_err = np.array((cx + vx / w - rx, cy + vy / w - ry))
        ph = self.pattern.phase
        self.timing.dcm.update(xi_err + (rx, ry), xi_err, not self.supervisor.recovering)
        obs = Observation(t, horizontal_accel(state.base_quat, state.accel), np.array((pax, pay)),
                          xi_err, np.array((vx, vy)), ph.kind == "single", ph.recovery)
        for action in self.supervisor.transition(obs, self):
            if isinstance(action, CaptureStep):
                self._capture_step(t, state, action)
            else:
                self.hip.start(t, action)
        # step timing adaptation of a running capture step; the walk after it re-planned
        if (new := self.timing.tick(self.pattern, t, self.omega, self.gait)) is not None:
            self._replan(new, state, restart=False)
            self._soft_ankle_until = new.t1

    def _capture_step(self, t: float, state: Estimate, action: CaptureStep) -> None:
        i, xi_err = self.pattern.phase_index, action.xi_err
        if self.timing.running(i):
            return  # this swing already is one
        _anchor_feet(self.feet, state, self._touchdown_n)
        transfer, swing_phase, self.timing.step = start_capture(self.plan, i, t, self.feet, self.gait, xi_err,
                                                                self.omega, state.foot_force, self.geo.mass * GRAVITY,
                                                                _com_and_capture_point(state, self.omega))
        self._replan(swing_phase, state, transfer, blend=blends(self.plan, i, swing_phase, self.timing.step))
        self.timing.planned(self.pattern, i + len(transfer), xi_err, action.first)
        self._soft_ankle_until = swing_phase.t1
        self.recovery_steps += 1
        self.hip.active = False

    # -- what the supervisor may ask (RecoveryView) ---------------------------------------------
    @property
    def hip_active(self) -> bool:
        return self.hip.active

    def ankle_reach(self, direction: np.ndarray) -> float:
        """How far the CoP can go from the current ZMP reference along ``direction`` (safe soles)."""
        ph = self.pattern.phase
        legs = [ph.stance] if ph.kind == "single" else list(robot.LEGS)
        soles = [(self.feet[leg][:2], 0.0) for leg in legs]
        g = self.geo
        poly = support_polygon(soles, g.sole_half_length, g.sole_half_width, SAFE_MARGIN_M)
        return ray_exit_distance(poly, self.pattern.zmp_ref_at(self.k), direction)

    def hip_torque_limit(self) -> float:
        limit = self.geo.torque_limits[robot.joint_index("left_hip_pitch")]
        loaded = sum(f > CONTACT_FRACTION * self.geo.mass * GRAVITY for f in self._state.foot_force)
        return HIP_TORQUE_USE * limit * max(1, loaded)


def _anchor_feet(feet: dict[str, np.ndarray], state: Estimate, touchdown_n: float) -> None:
    """Re-plan from where the loaded soles are (a push can slide the stance sole)."""
    for i, leg in enumerate(robot.LEGS):
        if state.foot_force[i] > touchdown_n:
            feet[leg][:2] = state.foot_pos[i][:2]


def _com_and_capture_point(state: Estimate, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """The estimated COM and capture point (x y): where the trunk is and where a push takes it."""
    com = np.asarray(state.com[:2], dtype=float)
    return com, com + np.asarray(state.com_vel[:2], dtype=float) / omega


def _pattern_targets(ph: Phase, feet: dict[str, np.ndarray], gait: Gait, t_next: float, ref_now: np.ndarray,
                     com_ref_xy: np.ndarray) -> _Targets:
    """The plan's targets of this tick: support, ZMP and COM references, both soles (the swing sole
    where it is due at ``t_next``)."""
    soles = {leg: feet[leg].copy() for leg in robot.LEGS}
    support, hor = Support.DOUBLE, 0.0
    if ph.kind == "single":
        support = Support(ph.stance)
        hor, soles[other(ph.stance)] = swing_sole(ph, t_next, swing_lift(ph, gait))
    return _Targets(support, ref_now, com_ref_xy, soles, hor)


def _floats(v) -> list[float]:
    return [float(x) for x in v]


def _estimate_report(e: Estimate) -> dict:
    """The estimate's telemetry fields of ``JointCommand`` (its float tuples as lists)."""
    return {
        "est_base_pos": list(e.base_pos), "est_base_quat": list(e.base_quat),
        "est_base_linvel": list(e.base_linvel), "est_com": list(e.com), "est_com_vel": list(e.com_vel),
        "est_zmp": None if e.zmp is None else list(e.zmp), "est_foot_force": _floats(e.foot_force),
    }


__all__ = ["InitialPose", "WalkingController", "WalkingOptions"]
