"""The walking controller core: preview-control COM pattern, swing feet, leg IK, stabiliser and
push recovery (ankle, hip and step strategies chosen by capturability).

``WalkingController.step(state) -> JointCommand`` is plain synchronous code: the in-process
episode, the controller service and the dataset sweeps all call it, so they agree bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pushlab import robot
from pushlab.config import CONTACT_FRACTION, CONTROL_HZ, GAITS, GRAVITY, SAFE_MARGIN_M, Gait
from pushlab.control.footsteps import (
    FootstepPlan,
    Phase,
    append_pause_and_walk,
    append_steps,
    other,
    plan_walk,
    swing_profile,
)
from pushlab.control.kinematics import leg_ik
from pushlab.control.preview import PreviewController, preview_gains
from pushlab.control.recovery.capturability import hip_capacity
from pushlab.control.recovery.strategies import (
    LEVEL_STRATEGY,
    STRATEGY_RANK,
    HipStrategy,
    PushDetector,
    capture_step_target,
    hip_plan,
    strategies_allowed,
)
from pushlab.control.stabilizer import Stabilizer, StabilizerGains
from pushlab.state import JointCommand, RobotState
from pushlab.world.support import ray_exit_distance, support_polygon

LEG_SLICE = {"left": slice(0, 6), "right": slice(6, 12)}
HIP_YAW, HIP_ROLL, HIP_PITCH, ANKLE_PITCH, ANKLE_ROLL = 0, 1, 2, 4, 5  # offsets inside a leg's slice
# Servo stiffness (N m / rad) and damping (N m s / rad) per leg joint, LEG_JOINTS order.
KP_LEG = np.array([1500.0, 5000.0, 5000.0, 5000.0, 3000.0, 2500.0])
KD_LEG = np.array([15.0, 40.0, 40.0, 40.0, 25.0, 20.0])
PREVIEW_HORIZON_S = 1.6
EYE3 = np.eye(3)
RECOVERY_WINDOW_S = 2.0  # after a push: COM-offset learning paused, strategy reported
RECOVERY_DS_S = 0.45  # double support after a recovery step (time for the weight to move over)
RECOVERY_SWING_HEIGHT_M = 0.04
MAX_RECOVERY_STEPS = 4
MIN_RECOVERY_SWING_S = 0.25
MAX_RECOVERY_SWING_S = 0.40
ANKLE_BIAS_MAX = 0.08  # rad: keeps the ankle strategy's torque within what the sole can carry
ANKLE_USE = 0.8  # fraction of the CoP reach the ankle strategy is trusted with
TOUCHDOWN_FRACTION = 0.15  # of the weight on a swing sole: it has landed
FOLLOW_LANDING_MIN_M = 0.015  # a landing this far off its target moves the plan with it
REDECIDE_CONE_DEG = 60.0  # a re-decision acts on capture-point errors this close to the push's direction
HEADING_SMOOTH_S = 0.05  # time constant of the heading control's hip yaw offsets
DECIDE_AFTER_S = 0.06  # the strategy is chosen once the push is over (or this long after detection)


@dataclass
class WalkingOptions:
    """Switches of the walking controller (the feedback gains live in StabilizerGains)."""

    stabilize: bool = True
    #: time constant (s) of the trunk-to-COM offset learnt from the measured COM (0: off)
    com_adapt_s: float = 3.0
    #: strategy set: none | ankle | ankle+hip | ankle+hip+step
    strategies: str = "ankle+hip+step"
    #: a re-plan restarts the pattern from the measured COM state
    resync: bool = True
    #: while recovering, solve the swing leg against the measured trunk (measured worse: hard landings)
    recovery_ik: bool = False
    #: stance ankle stiffness (N m/rad) during a capture step; 200 (a compliant ankle) was
    #: measured worse than keeping it near the gait's
    soft_ankle_kp: float = 2500.0
    #: ankle strategy gain: rad of ankle bias per metre of capture-point error (negative: the
    #: ankles yield to the push, so the servos do not drive the CoP onto the toe and tip the sole)
    ankle_cp_gain: float = 0.0
    #: after a capture step: stand this long (s) before walking on (0: walk on at once)
    pause_after_step: float = 0.5
    #: capture-point excursion (m) beyond what ankles and hip absorb before a step is taken
    step_margin: float = 0.0
    #: with the hip allowed, a step comes only if the capture point still runs away this long (s)
    #: after the hip strategy started (0: step at once)
    step_recheck_s: float = 0.05
    #: a planned step that lands off its target translates the rest of the plan with it
    follow_landings: bool = True
    #: while recovering, the weight-split (foot force difference) control runs this many times
    #: faster, so a capture step does not land on a stiff leg that takes the whole weight at once
    recovery_force_gain: float = 3.0
    #: a strategy chosen in double support is chosen again when single support begins
    redecide: bool = True
    #: ankle strategy in double support: while recovering, each loaded sole's CoP is driven
    #: toward its centre (rad/s of ankle angle per m of CoP error; 0: off, as in unpushed walking),
    #: so a sole that landed on its toe or edge lays flat instead of rolling the body over it
    recovery_ds_ankle: float = 1.0
    #: re-plans (capture steps, their landing) start from the measured positions of loaded soles
    anchor_feet: bool = True
    #: a recovery swing that touches the floor early lands there and then
    early_touchdown: bool = True
    #: ... and so does a planned step's swing while recovering from a push (a re-plan of the
    #: footsteps: part of the step strategy, so only with ``step`` in the set)
    early_touchdown_walking: bool = True
    #: when set, the predicted push level picks the strategy instead of the analytic bounds:
    #: called with the sensed impact (horizontal COM velocity change over the push, m/s), it
    #: returns a level (``pushlab.classifier.policy.push_level_policy`` wraps a trained model)
    push_level_policy: Callable[[float], str] | None = None
    gains: StabilizerGains = field(default_factory=StabilizerGains)


@dataclass
class InitialPose:
    base_pos: list[float]
    base_quat: list[float]
    q: list[float]


class PostureModel:
    """The robot's own model evaluated at a commanded posture (a private MjData).

    Gives the COM of the posture and the joint torques that hold it statically when the feet
    carry the weight in a given split (gravity compensation through the support legs).
    """

    def __init__(self):
        self.model = m = robot.load_model()
        self.data = mujoco.MjData(m)
        self.trunk = m.body(robot.ROOT_BODY).id
        self.qadr = np.array([m.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in robot.JOINT_NAMES])
        self.sites = {leg: m.site(s).id for leg, s in robot.SOLE_SITES.items()}
        self.data.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
        self._jac = np.zeros((6, m.nv))
        self._bias = np.zeros(m.nv)

    def com(self, base_pos: np.ndarray, q: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        d.qpos[0:3] = base_pos
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        return d.subtree_com[self.trunk].copy()

    def gravity_torques(self, share_left: float) -> np.ndarray:
        """Static joint torques for the posture of the last ``com`` call.

        The weight is carried by the left sole for ``share_left`` and by the right for the rest:
        each sole's wrench balances its share of the floating-base gravity load.
        """
        m, d = self.model, self.data
        mujoco.mj_rne(m, d, 0, self._bias)  # gravity only: the posture model has zero velocity
        base_load = self._bias[0:6]
        tau = self._bias[self.vadr].copy()
        for leg, share in (("left", share_left), ("right", 1.0 - share_left)):
            if share <= 0.0:
                continue
            mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self.sites[leg])
            wrench = np.linalg.solve(self._jac[:, 0:6].T, share * base_load)
            tau -= self._jac[:, self.vadr].T @ wrench
        return tau


class WalkingController:
    def __init__(
        self,
        gait: Gait | str = "normal",
        steps: int = 10,
        speed: float | None = None,
        control_hz: int = CONTROL_HZ,
        options: WalkingOptions | None = None,
    ):
        self.gait = GAITS[gait] if isinstance(gait, str) else gait
        self.speed = self.gait.default_speed if speed is None else float(speed)
        self.dt = 1.0 / control_hz
        self.geo = robot.geometry()
        self.opt = options or WalkingOptions()
        self.stab = Stabilizer(self.opt.gains, self.dt)
        self.posture = PostureModel()
        self.sole_offset = np.array([self.geo.sole_center_x, 0.0, -self.geo.ankle_height])
        self.steps_planned = steps
        self.plan = plan_walk(self.gait, steps, self.speed)
        half_w = self.gait.step_width / 2.0
        self.feet = {"left": np.array([0.0, half_w, 0.0]), "right": np.array([0.0, -half_w, 0.0])}
        q0, base0, com0 = self._stand_pose()
        self.q0, self.base0 = q0, base0
        self.z_c = float(com0[2])
        self.omega = math.sqrt(GRAVITY / self.z_c)
        self.gains = preview_gains(self.dt, self.z_c, PREVIEW_HORIZON_S)
        self.preview = PreviewController(self.gains, com0[:2])
        self.com_offset = com0 - base0  # COM minus pelvis of the commanded posture
        self._rebuild_reference()
        self.k = 0
        self.steps_completed = 0
        self._phase_index = 0
        self._q_prev = q0.copy()
        self._com_cmd_prev = com0[:2].copy()
        self.done = False
        # push recovery
        self.allowed = strategies_allowed(self.opt.strategies)
        self.detector = PushDetector(self.dt)
        self.hip = HipStrategy()
        self.recovery_steps = 0
        self._recover_until = -math.inf
        self._pending_since: float | None = None
        self._strategy = "walk"
        self._hip_capture: np.ndarray | None = None
        self._soft_ankle_until = -math.inf
        self._step_check_at: float | None = None
        self._vel_prev = np.zeros(2)
        self._redecide_in_single = False
        self._push_dir = np.zeros(2)  # capture-point error direction when the push was decided
        self._vel_before = np.zeros(2)
        self.predicted_levels: list[tuple[float, float, str]] = []  # (t, impact m/s, level)
        self._touchdown_n = TOUCHDOWN_FRACTION * self.geo.mass * GRAVITY  # a sole carrying this has landed
        self._yaw_cmd = {leg: 0.0 for leg in robot.LEGS}  # hip yaw offsets of the heading control
        self._yaw_liftoff = {leg: 0.0 for leg in robot.LEGS}  # ... when the leg lifted off

    # -- setup ---------------------------------------------------------------------------------
    def _stand_pose(self):
        """Standing posture on the plan's start feet with the COM above their midpoint."""
        mid = (self.feet["left"] + self.feet["right"]) / 2.0
        base = np.array([mid[0], mid[1], self.gait.hip_height])
        for _ in range(4):
            q = self._ik(base, self.feet["left"], self.feet["right"])
            com = self.posture.com(base, q)
            base[:2] += mid[:2] - com[:2]
        q = self._ik(base, self.feet["left"], self.feet["right"])
        return q, base, self.posture.com(base, q)

    def initial_pose(self) -> InitialPose:
        return InitialPose(list(map(float, self.base0)), [1.0, 0.0, 0.0, 0.0], list(map(float, self.q0)))

    def _rebuild_reference(self) -> None:
        self.zmp_ref = self.plan.zmp_reference(self.dt, self.plan.end_time + PREVIEW_HORIZON_S + self.dt)

    # -- kinematics ----------------------------------------------------------------------------
    def _ik(self, base: np.ndarray, left_sole: np.ndarray, right_sole: np.ndarray) -> np.ndarray:
        """Joint angles for level soles at the given centres below an upright trunk at ``base``."""
        q = np.empty(robot.NUM_JOINTS)
        for leg, sole in (("left", left_sole), ("right", right_sole)):
            q[LEG_SLICE[leg]] = self._leg_ik(leg, base, EYE3, sole)
        return q

    def _leg_ik(self, leg: str, base: np.ndarray, trunk_rot: np.ndarray, sole: np.ndarray) -> np.ndarray:
        side = 1.0 if leg == "left" else -1.0
        hip = base + trunk_rot @ np.array([0.0, side * self.geo.hip_offset_y, 0.0])
        ankle = sole - self.sole_offset
        return leg_ik(hip, trunk_rot, ankle, EYE3, self.geo.thigh, self.geo.shank, clamp=True)

    def _left_share(self, support: str, zmp_ref: np.ndarray) -> float:
        """Fraction of the weight on the left sole: from the ZMP reference between the soles."""
        if support != "double":
            return 1.0 if support == "left" else 0.0
        a, b = self.feet["right"][:2], self.feet["left"][:2]
        ab = b - a
        s = float(np.dot(zmp_ref - a, ab) / max(float(np.dot(ab, ab)), 1e-9))
        return min(max(s, 0.0), 1.0)

    # -- the control tick ----------------------------------------------------------------------
    def step(self, state: RobotState) -> JointCommand:
        t = self.k * self.dt
        if self.opt.early_touchdown:
            self._early_touchdown(t, state)
        self._advance_phase(t, state)
        com = np.asarray(state.com[:2])
        com_vel = np.asarray(state.com_vel[:2])
        xi_meas = com + com_vel / self.omega
        pattern = self.preview.state  # the pattern at time t
        xi_ref = pattern[:, 0] + pattern[:, 1] / self.omega
        self._xi_err = xi_meas - xi_ref
        if self.allowed:
            self._recovery_tick(t, state, self._xi_err, pattern[:, 2])

        k = self.k
        n = self.gains.horizon
        last = len(self.zmp_ref) - 1
        future = self.zmp_ref[min(k + 1, last) : min(k + 1 + n, last + 1)]
        if len(future) < n:
            future = np.vstack([future, np.repeat(self.zmp_ref[-1:], n - len(future), axis=0)])
        ref_now = self.zmp_ref[min(k, last)]
        com_ref_xy = self.preview.step(ref_now, future)[:, 0]

        ph = self.plan.phases[self._phase_index]
        left, right = self.feet["left"].copy(), self.feet["right"].copy()
        support = "double"
        hor = 0.0  # swing progress (single support)
        if ph.kind == "single":
            support = ph.stance
            hor, height = swing_profile((t + self.dt - ph.t0) / ph.duration)
            pos = ph.swing_from + (ph.swing_to - ph.swing_from) * hor
            lift = RECOVERY_SWING_HEIGHT_M if ph.recovery else self.gait.swing_height
            swing = np.array([pos[0], pos[1], (1.0 - hor) * ph.swing_z0 + lift * height])
            if ph.stance == "left":
                right = swing
            else:
                left = swing

        share_left = self._left_share(support, ref_now)
        fb = None
        if self.opt.stabilize:
            cop_ref = {leg: (ref_now if support == leg else None) for leg in robot.LEGS}
            recovering = t < self._recover_until
            ds_gain = None
            if recovering and support == "double" and self.opt.recovery_ds_ankle > 0.0:
                cop_ref = {leg: self.feet[leg][:2] for leg in robot.LEGS}
                ds_gain = self.opt.recovery_ds_ankle
            # recovering, the weight must follow the plan between the soles faster (a capture step
            # lands on a stiff leg and would otherwise carry the whole weight at once)
            scale = self.opt.recovery_force_gain if recovering else 1.0
            fb = self.stab.update(state.foot_cop, state.foot_force, cop_ref, share_left, support == "double", scale,
                                  ds_gain)
            left[2] += fb.foot_dz["left"]
            right[2] += fb.foot_dz["right"]

        if self.opt.com_adapt_s > 0.0 and t >= self._recover_until:  # learn the trunk-to-COM offset
            self.com_offset[:2] += (self.dt / self.opt.com_adapt_s) * (com - self._com_cmd_prev)
        base = np.array([com_ref_xy[0] - self.com_offset[0], com_ref_xy[1] - self.com_offset[1], self.gait.hip_height])
        self._com_cmd_prev = com_ref_xy.copy()
        q_des = self._ik(base, left, right)
        if support in robot.LEGS and self._strategy != "walk" and self.opt.recovery_ik:
            # recovering: place the swing sole in the world from the measured trunk pose, so a
            # trunk leaning over its stance toe does not drive the swing foot into the floor
            swing_leg = other(support)
            sole = left if swing_leg == "left" else right
            q_des[LEG_SLICE[swing_leg]] = self._leg_ik(
                swing_leg, np.asarray(state.base_pos), quat_to_mat(state.base_quat), sole
            )
        kp = np.concatenate([KP_LEG, KP_LEG])
        kd = np.concatenate([KD_LEG, KD_LEG])
        hip_active = self.hip.active
        if fb is not None:
            roll, pitch = trunk_roll_pitch(state.base_quat)
            trunk_gain = 0.0 if hip_active else self.opt.gains.trunk
            for leg in robot.LEGS:
                s0 = LEG_SLICE[leg].start
                q_des[s0 + ANKLE_PITCH] += fb.ankle_pitch[leg]
                q_des[s0 + ANKLE_ROLL] += fb.ankle_roll[leg]
                if support in ("double", leg):
                    q_des[s0 + HIP_ROLL] += trunk_gain * roll
                    q_des[s0 + HIP_PITCH] += trunk_gain * pitch
            self._heading(state, support, hor, q_des)

        if self._strategy != "walk" and self.opt.ankle_cp_gain != 0.0:
            # the paper's ankle strategy, delta_theta_ankle = x_ankle: a pitch / roll bias from the
            # capture-point error, saturated so the CoP stays inside the sole
            bias = np.clip(self.opt.ankle_cp_gain * self._xi_err, -ANKLE_BIAS_MAX, ANKLE_BIAS_MAX)
            for leg in robot.LEGS:
                if support in ("double", leg):
                    s0 = LEG_SLICE[leg].start
                    q_des[s0 + ANKLE_PITCH] += bias[0]
                    q_des[s0 + ANKLE_ROLL] -= bias[1]
        if t < self._soft_ankle_until and support in robot.LEGS:
            s0 = LEG_SLICE[support].start  # a compliant stance ankle keeps the sole flat while stepping
            kp[s0 + ANKLE_PITCH] = kp[s0 + ANKLE_ROLL] = self.opt.soft_ankle_kp
        self.posture.com(base, q_des)  # the gravity torques below are for the commanded posture
        tau_ff = self.posture.gravity_torques(share_left)
        if hip_active:
            self._apply_hip(t, state, support, q_des, kp, tau_ff)

        qd_des = (q_des - self._q_prev) / self.dt if k > 0 else np.zeros_like(q_des)
        self._q_prev = q_des
        self.k += 1
        self.done = t >= self.plan.end_time
        if self._strategy != "walk" and t >= self._recover_until and not hip_active and not ph.recovery:
            self._strategy = "walk"
        return JointCommand(
            seq=state.seq,
            q_des=q_des.tolist(),
            qd_des=qd_des.tolist(),
            kp=kp.tolist(),
            kd=kd.tolist(),
            tau_ff=tau_ff.tolist(),
            strategy=self._strategy,
            zmp_ref=[float(v) for v in ref_now],
            com_ref=[float(com_ref_xy[0]), float(com_ref_xy[1]), self.z_c],
            support=support,
            steps_completed=self.steps_completed,
            recovery_steps=self.recovery_steps,
            done=self.done,
        )

    def _heading(self, state: RobotState, support: str, swing_progress: float, q_des: np.ndarray) -> None:
        """Keep the trunk and the footholds on the plan's heading (yaw 0) after a yaw slip.

        Single support: the stance hip turns the trunk back (proportional to its yaw) and the
        swinging hip moves from where it lifted off to minus the trunk's yaw, so the sole lands
        pointing along the path. Double support holds both (the soles fix the trunk's yaw). The
        offsets are smoothed so no phase change steps a hip.
        """
        gain = self.opt.gains.heading
        yaw = trunk_yaw(state.base_quat)
        blend = min(1.0, self.dt / HEADING_SMOOTH_S)
        for leg in robot.LEGS:
            if support == "double":
                target = self._yaw_cmd[leg]
            elif support == leg:
                target = gain * yaw
            else:
                target = (1.0 - swing_progress) * self._yaw_liftoff[leg] - swing_progress * gain * yaw
            if support != other(leg):
                self._yaw_liftoff[leg] = self._yaw_cmd[leg]
            self._yaw_cmd[leg] += blend * (target - self._yaw_cmd[leg])
            q_des[LEG_SLICE[leg].start + HIP_YAW] += self._yaw_cmd[leg]

    def _advance_phase(self, t: float, state: RobotState) -> None:
        i = self.plan.phase_at(t)
        while self._phase_index < i:  # footsteps completed since the last tick
            prev = self.plan.phases[self._phase_index]
            if prev.kind == "single":
                self.steps_completed += 1
                self.feet[other(prev.stance)][:2] = prev.swing_to
                if prev.recovery:
                    self._redecide_in_single = self.opt.redecide
                elif self.opt.follow_landings:
                    self._follow_landing(self._phase_index, other(prev.stance), state)
            self._phase_index += 1

    def _follow_landing(self, i: int, leg: str, state: RobotState) -> None:
        """A planned step landed off its target (after a slip or a push): the plan and the
        pattern translate by the landing error, so the walk goes on from where the robot is.

        Feet, footholds, ZMP reference and pattern move together, so the joint targets do not
        jump; only the pattern's notion of "where" changes.
        """
        landed = np.asarray(state.foot_pos[robot.LEGS.index(leg)][:2], dtype=float)
        delta = landed - self.plan.phases[i].swing_to
        if float(np.hypot(*delta)) < FOLLOW_LANDING_MIN_M:
            return
        for ph in self.plan.phases[i + 1 :]:
            for name in ("zmp_from", "zmp_to", "swing_from", "swing_to"):
                pos = getattr(ph, name)
                if pos is not None:
                    setattr(ph, name, pos + delta)
        self.plan.phases[i].swing_to = landed.copy()
        for foot in self.feet.values():
            foot[:2] += delta
        self.preview.state[:, 0] += delta
        self._com_cmd_prev += delta
        self._rebuild_reference()

    def _recovery_tick(self, t: float, state: RobotState, xi_err: np.ndarray, acc_ref: np.ndarray):
        vel = np.asarray(state.com_vel[:2])
        try:
            self._tick_recovery(t, state, xi_err, acc_ref)
        finally:
            self._vel_prev = vel

    def _tick_recovery(self, t: float, state: RobotState, xi_err: np.ndarray, acc_ref: np.ndarray):
        accel_h = horizontal_accel(state.base_quat, state.accel)
        # while recovering, landing impacts would read as pushes: the landing check takes over
        if t >= self._recover_until and self.detector.update(t, accel_h, acc_ref, xi_err):
            self._pending_since = t
            self._vel_before = self._vel_prev
            self._set_strategy("ankle", t)
        if self._pending_since is not None:
            jump = float(np.hypot(*(accel_h - acc_ref)))
            if jump < 0.5 * self.detector.accel_threshold or t - self._pending_since >= DECIDE_AFTER_S:
                self._pending_since = None
                self._decide(t, state, xi_err)
        elif self._step_check_at is not None and t >= self._step_check_at:
            self._step_check_at = None
            err = float(np.hypot(*xi_err))
            if err > 1e-6 and err > ANKLE_USE * self._ankle_reach(xi_err / err):
                self._capture_step(t, state, xi_err)
        elif self._redecide_in_single and self.plan.phases[self._phase_index].kind == "single":
            self._redecide_in_single = False
            if t < self._recover_until and not self.plan.phases[self._phase_index].recovery:
                self._redecide(t, state, xi_err)

    def _set_strategy(self, name: str, t: float) -> None:
        if STRATEGY_RANK[name] >= STRATEGY_RANK[self._strategy] or t >= self._recover_until:
            self._strategy = name
        self._recover_until = max(self._recover_until, t + RECOVERY_WINDOW_S)

    def _resync(self, state: RobotState) -> None:
        """Restart the pattern from the measured COM state (the ankle strategy's first move)."""
        if not self.opt.resync:
            return
        zmp = None if state.zmp is None else np.asarray(state.zmp)
        self.preview.reset(np.asarray(state.com[:2]), np.asarray(state.com_vel[:2]), zmp)

    def _ankle_reach(self, direction: np.ndarray) -> float:
        """How far the CoP can go from the current ZMP reference along ``direction`` (safe soles)."""
        k = min(self.k, len(self.zmp_ref) - 1)
        ph = self.plan.phases[self._phase_index]
        legs = [ph.stance] if ph.kind == "single" else list(robot.LEGS)
        soles = [(self.feet[leg][:2], 0.0) for leg in legs]
        g = self.geo
        poly = support_polygon(soles, g.sole_half_length, g.sole_half_width, SAFE_MARGIN_M)
        return ray_exit_distance(poly, self.zmp_ref[k], direction)

    def _decide(self, t: float, state: RobotState, xi_err: np.ndarray) -> None:
        """Choose the strategy once the push is over: ankle, ankle + hip, or a capture step."""
        err = float(np.hypot(*xi_err))
        if err < 1e-6:
            return
        direction = xi_err / err
        self._push_dir = direction
        if self.opt.push_level_policy is not None:
            self._decide_by_level(t, state, xi_err, direction)
            return
        ankle, torque, hip_extra = self._capacities(state, direction)
        # decided on two soles: decide again when the stance narrows to one
        self._redecide_in_single = self.opt.redecide and self.plan.phases[self._phase_index].kind == "double"
        if err <= ankle or self.allowed == {"ankle"}:
            return
        if "step" in self.allowed and err > ankle + hip_extra + self.opt.step_margin:
            if "hip" not in self.allowed or self.opt.step_recheck_s <= 0.0:
                self._capture_step(t, state, xi_err)
                return
            self._step_check_at = t + self.opt.step_recheck_s  # escalate only if the hip falls short
        if "hip" in self.allowed:
            self._start_hip(t, direction, err - ankle, torque)

    def _capacities(self, state: RobotState, direction: np.ndarray) -> tuple[float, float, float]:
        """(capture-point error the ankles are trusted with, hip torque limit, what the hip adds)."""
        torque = self._hip_torque_limit(state)
        hip_extra, _ = hip_capacity(self.omega, torque, self.geo.trunk_inertia_pitch, self.geo.mass)
        # the hip acts against the push's forward component only
        return ANKLE_USE * self._ankle_reach(direction), torque, hip_extra * abs(float(direction[0]))

    def _start_hip(self, t: float, direction: np.ndarray, need: float, torque: float) -> None:
        tau, t1 = hip_plan(self.omega, need, torque, self.geo.trunk_inertia_pitch, self.geo.mass)
        self.hip.start(t, direction, tau, t1)
        self._hip_capture = None  # taken on the next tick, against that tick's gait targets
        self._set_strategy("hip", t)

    def _redecide(self, t: float, state: RobotState, xi_err: np.ndarray) -> None:
        """The support has narrowed to one sole since the strategy was chosen: choose again."""
        err = float(np.hypot(*xi_err))
        if err < 1e-6 or self._step_check_at is not None:
            return
        direction = xi_err / err
        if float(np.dot(direction, self._push_dir)) < math.cos(math.radians(REDECIDE_CONE_DEG)):
            return  # only an error along the push is the push's; the rest is the walk's to absorb
        reach, torque, hip_extra = self._capacities(state, direction)
        if "hip" not in self.allowed or self.hip.active:
            hip_extra = 0.0  # the hip is spent or not allowed
        step_left = self.recovery_steps < MAX_RECOVERY_STEPS
        if "step" in self.allowed and step_left and err > reach + hip_extra + self.opt.step_margin:
            self._capture_step(t, state, xi_err)
        elif "hip" in self.allowed and not self.hip.active and err > reach:
            self._start_hip(t, direction, err - reach, torque)

    def _decide_by_level(self, t: float, state: RobotState, xi_err: np.ndarray, direction: np.ndarray) -> None:
        """The level policy: the classifier's push level picks the strategy (capped by the set)."""
        impact = float(np.hypot(*(np.asarray(state.com_vel[:2]) - self._vel_before)))
        level = self.opt.push_level_policy(impact)
        self.predicted_levels.append((t, impact, level))
        want = LEVEL_STRATEGY.get(level, "ankle")
        while want != "ankle" and want not in self.allowed:
            want = "hip" if want == "step" else "ankle"
        if want == "step":
            self._capture_step(t, state, xi_err)
        elif want == "hip":
            torque = self._hip_torque_limit(state)
            _, t1 = hip_capacity(self.omega, torque, self.geo.trunk_inertia_pitch, self.geo.mass)
            self.hip.start(t, direction, torque, t1)
            self._hip_capture = None
            self._set_strategy("hip", t)

    def _hip_torque_limit(self, state: RobotState) -> float:
        limit = self.geo.torque_limits[robot.joint_index("left_hip_pitch")]
        loaded = sum(f > CONTACT_FRACTION * self.geo.mass * GRAVITY for f in state.foot_force)
        return 0.9 * limit * max(1, loaded)

    def _apply_hip(self, t, state, support, q_des, kp, tau_ff) -> None:
        """Bang-bang trunk torque through the loaded hips, compliant hips stiffening back (Alg. 1)."""
        legs = [leg for leg in robot.LEGS if support in ("double", leg)]
        torque = self.hip.trunk_torque(t)
        q = np.asarray(state.q)
        devs = np.array([q[LEG_SLICE[leg].start + HIP_PITCH] - q_des[LEG_SLICE[leg].start + HIP_PITCH] for leg in legs])
        k_hip = self.hip.stiffness(t, devs)
        if k_hip is None:
            return
        if self._hip_capture is None:  # the hips' deviation from the gait's targets at the push
            self._hip_capture = q - q_des
        progress = (k_hip - self.hip.kp_min) / (self.hip.kp_max - self.hip.kp_min)
        for leg in legs:
            s0 = LEG_SLICE[leg].start
            for j, axis in ((HIP_ROLL, 0), (HIP_PITCH, 1)):
                tau_ff[s0 + j] -= torque[axis] / len(legs)
                kp[s0 + j] = min(kp[s0 + j], k_hip)
                # Algorithm 1's target, "the current hip angle": the gait's target plus the hip's
                # deviation at the push, fading out as the stiffness rises back
                q_des[s0 + j] += (1.0 - progress) * self._hip_capture[s0 + j]

    def _capture_step(self, t: float, state: RobotState, xi_err: np.ndarray) -> None:
        """Move the next footstep by the capture-point error (grown to touch-down) and re-plan.

        The step lands where the plan had it plus ``xi_err exp(omega T)``: the capture point then
        sits where the gait expects it relative to the new foot, so walking carries on from there.
        """
        i = self._phase_index
        ph = self.plan.phases[i]
        self._anchor_feet(state)
        if ph.kind == "single":
            swing = other(ph.stance)
            duration = min(max(ph.t1 - t, MIN_RECOVERY_SWING_S), MAX_RECOVERY_SWING_S)
            hor, height = swing_profile((t - ph.t0) / ph.duration)
            start_xy = ph.swing_from + (ph.swing_to - ph.swing_from) * hor
            lift = RECOVERY_SWING_HEIGHT_M if ph.recovery else self.gait.swing_height
            z0 = (1.0 - hor) * ph.swing_z0 + lift * height
            nominal = ph.swing_to
        else:
            nxt = next((p for p in self.plan.phases[i:] if p.kind == "single"), None)
            if nxt is None:  # standing at the end: step with the leg on the push's side
                swing = "left" if xi_err[1] > 0 else "right"
                side = 1.0 if swing == "left" else -1.0
                nominal = self.feet[other(swing)][:2] + np.array([0.0, side * self.gait.step_width])
            else:
                swing, nominal = other(nxt.stance), nxt.swing_to
            duration, start_xy, z0 = MAX_RECOVERY_SWING_S, self.feet[swing][:2].copy(), 0.0
        stance = other(swing)
        stance_xy = self.feet[stance][:2].copy()
        target = capture_step_target(nominal + xi_err * math.exp(self.omega * duration), stance_xy, swing)
        swing_phase = Phase("single", t, t + duration, stance_xy.copy(), stance_xy.copy(), stance=stance,
                            swing_from=start_xy.copy(), swing_to=target.copy(), recovery=True, swing_z0=float(z0))
        self._replan(i, swing_phase, state)
        self._soft_ankle_until = t + duration
        self.recovery_steps += 1
        self.hip.active = False
        self._set_strategy("step", t)

    def _replan(self, i: int, swing_phase: Phase, state: RobotState) -> None:
        """Phases before ``i`` kept, then ``swing_phase`` (a recovery step), then the rest of the walk."""
        stance, swing = swing_phase.stance, other(swing_phase.stance)
        stance_xy, target, t_end = swing_phase.zmp_from, swing_phase.swing_to, swing_phase.t1
        phases = self.plan.phases[:i] + [swing_phase]
        phases.append(Phase("double", t_end, t_end + RECOVERY_DS_S, stance_xy.copy(), target.copy()))
        feet = {stance: stance_xy.copy(), swing: target.copy()}
        left_after = max(0, self.steps_planned - self.steps_completed - 1)
        if self.opt.pause_after_step > 0.0:
            append_pause_and_walk(phases, self.gait, self.speed, t_end + RECOVERY_DS_S, feet, left_after,
                                  self.opt.pause_after_step)
        else:
            append_steps(phases, self.gait, self.speed, t_end + RECOVERY_DS_S, feet, stance, left_after)
        self.plan = FootstepPlan(phases)
        self._phase_index = i
        self._rebuild_reference()
        self._resync(state)

    def _anchor_feet(self, state: RobotState) -> None:
        """Re-plan from where the loaded soles are (a push can slide the stance sole)."""
        if not self.opt.anchor_feet:
            return
        for i, leg in enumerate(robot.LEGS):
            if state.foot_force[i] > self._touchdown_n:
                self.feet[leg][:2] = state.foot_pos[i][:2]

    def _early_touchdown(self, t: float, state: RobotState) -> None:
        """A recovery swing that meets the floor early lands there and then (no driving it in)."""
        ph = self.plan.phases[self._phase_index]
        walking_step = self.opt.early_touchdown_walking and "step" in self.allowed and t < self._recover_until
        recovering = ph.recovery or walking_step
        if ph.kind != "single" or not recovering or t - ph.t0 < 0.4 * ph.duration or t >= ph.t1:
            return
        i = robot.LEGS.index(other(ph.stance))
        if state.foot_force[i] < self._touchdown_n:
            return
        landed = np.asarray(state.foot_pos[i][:2], dtype=float)
        self._anchor_feet(state)
        stance_xy = self.feet[ph.stance][:2].copy()
        swing_phase = Phase("single", ph.t0, t, stance_xy, stance_xy.copy(), stance=ph.stance, swing_from=ph.swing_from,
                            swing_to=landed, recovery=True, swing_z0=ph.swing_z0)
        self._replan(self._phase_index, swing_phase, state)
        self._soft_ankle_until = min(self._soft_ankle_until, t)


def quat_to_mat(quat) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def trunk_yaw(quat) -> float:
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def trunk_roll_pitch(quat) -> tuple[float, float]:
    w, x, y, z = quat
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


def horizontal_accel(quat, specific_force) -> np.ndarray:
    """Horizontal acceleration (world) from the pelvis accelerometer's specific force."""
    f = quat_to_mat(quat) @ np.asarray(specific_force)
    return f[:2]


__all__ = ["FootstepPlan", "InitialPose", "Phase", "WalkingController", "WalkingOptions"]
