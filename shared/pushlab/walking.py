"""The walking controller core: preview-control COM pattern, swing feet, leg IK, stabiliser.

``WalkingController.step(state) -> JointCommand`` is plain synchronous code: the in-process
episode, the controller service and the dataset sweeps all call it, so they agree bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from pushlab import robot
from pushlab.config import CONTROL_HZ, GAITS, GRAVITY, Gait
from pushlab.footsteps import FootstepPlan, Phase, plan_walk, swing_profile
from pushlab.kinematics import leg_ik
from pushlab.preview import PreviewController, preview_gains
from pushlab.stabilizer import Stabilizer, StabilizerGains
from pushlab.state import JointCommand, RobotState

LEG_SLICE = {"left": slice(0, 6), "right": slice(6, 12)}
# Servo stiffness (N m / rad) and damping (N m s / rad) per leg joint, LEG_JOINTS order.
KP_LEG = np.array([1500.0, 5000.0, 5000.0, 5000.0, 3000.0, 2500.0])
KD_LEG = np.array([15.0, 40.0, 40.0, 40.0, 25.0, 20.0])
PREVIEW_HORIZON_S = 1.6


@dataclass
class WalkingOptions:
    """Switches of the walking controller (the feedback gains live in StabilizerGains)."""

    #: solve the swing leg against the measured trunk orientation (keeps the swing sole level)
    swing_attitude: bool = False
    #: move the trunk so the whole-body COM (swing leg included) follows the pattern
    track_full_com: bool = False
    stabilize: bool = True
    #: mass (kg) of each leg lumped at its sole in the ZMP model (0: single-mass LIPM)
    foot_mass: float = 0.0
    #: time constant (s) of the trunk-to-COM offset learnt from the measured COM (0: off)
    com_adapt_s: float = 3.0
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
        self.plan = plan_walk(self.gait, steps, self.speed)
        self.feet = {
            leg: np.array([*self.plan.phases[0].zmp_from, 0.0]) for leg in robot.LEGS
        }  # placeholder, set below
        half_w = self.gait.step_width / 2.0
        self.feet = {"left": np.array([0.0, half_w, 0.0]), "right": np.array([0.0, -half_w, 0.0])}
        q0, base0, com0 = self._stand_pose()
        self.q0, self.base0 = q0, base0
        self.z_c = float(com0[2])
        self.omega = math.sqrt(GRAVITY / self.z_c)
        self.foot_mass = self.opt.foot_mass
        mb = self.geo.mass - 2.0 * self.foot_mass
        body0 = (self.geo.mass * com0 - self.foot_mass * (self.feet["left"] + self.feet["right"])) / mb
        self.z_body = float(body0[2])
        self.gains = preview_gains(self.dt, self.z_body, PREVIEW_HORIZON_S)
        self.preview = PreviewController(self.gains, body0[:2])
        self.com_offset = body0 - base0  # LIPM body mass minus pelvis
        self._rebuild_reference()
        self.k = 0
        self.steps_completed = 0
        self._phase_index = 0
        self._q_prev = q0.copy()
        self._com_cmd_prev = com0[:2].copy()
        self.done = False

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
        """ZMP references: the plan's (for the whole robot) and the body mass's (for the preview).

        Two-mass-per-leg model: each leg's lower part is lumped at its sole (``foot_mass``), the
        rest of the robot is the LIPM body. The body's ZMP reference is chosen so that the ZMP of
        body plus feet equals the plan's, which cancels the swing leg's share of the ZMP.
        """
        t_end = self.plan.end_time + PREVIEW_HORIZON_S + self.dt
        self.zmp_ref = self.plan.zmp_reference(self.dt, t_end)
        n = len(self.zmp_ref)
        self.foot_traj = self.plan.foot_trajectories(self.dt, n, self.gait.swing_height)
        mf, mb = self.foot_mass, self.geo.mass - 2.0 * self.foot_mass
        num = self.zmp_ref * self.geo.mass * GRAVITY
        den = np.full(n, mb * GRAVITY)
        for leg in robot.LEGS:
            x = self.foot_traj[leg]
            acc = np.zeros_like(x)
            acc[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / self.dt**2
            gz = GRAVITY + acc[:, 2]
            num -= mf * (x[:, :2] * gz[:, None] - x[:, 2:3] * acc[:, :2])
            num += self.zmp_ref * (mf * gz[:, None] - mf * GRAVITY)
        self.body_zmp_ref = num / den[:, None] if self.foot_mass > 0 else self.zmp_ref

    # -- kinematics ----------------------------------------------------------------------------
    def _ik(
        self,
        base: np.ndarray,
        left_sole: np.ndarray,
        right_sole: np.ndarray,
        trunk_rot: dict[str, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Joint angles for level soles at the given centres below a trunk at ``base``.

        ``trunk_rot`` gives, per leg, the trunk orientation to solve against (upright when
        absent): a swing leg solved against the measured trunk keeps its foot level in the world.
        """
        q = np.empty(robot.NUM_JOINTS)
        eye = np.eye(3)
        for leg, sole in (("left", left_sole), ("right", right_sole)):
            side = 1.0 if leg == "left" else -1.0
            rot = eye if trunk_rot is None else trunk_rot.get(leg, eye)
            hip = base + rot @ np.array([0.0, side * self.geo.hip_offset_y, 0.0])
            ankle = sole - self.sole_offset
            q[LEG_SLICE[leg]] = leg_ik(hip, rot, ankle, eye, self.geo.thigh, self.geo.shank, clamp=True)
        return q

    def _left_share(self, ph: Phase, t: float, support: str, zmp_ref: np.ndarray) -> float:
        """Fraction of the weight on the left sole: from the ZMP reference between the soles."""
        if support != "double":
            return 1.0 if support == "left" else 0.0
        a, b = self.feet["right"][:2], self.feet["left"][:2]
        ab = b - a
        s = float(np.dot(zmp_ref - a, ab) / max(float(np.dot(ab, ab)), 1e-9))
        return min(max(s, 0.0), 1.0)

    # -- the control tick ----------------------------------------------------------------------
    def step(self, state: RobotState) -> JointCommand:
        k = self.k
        t = k * self.dt
        n = self.gains.horizon
        last = len(self.zmp_ref) - 1
        body_ref = self.body_zmp_ref
        future = body_ref[min(k + 1, last) : min(k + 1 + n, last + 1)]
        if len(future) < n:
            future = np.vstack([future, np.repeat(body_ref[-1:], n - len(future), axis=0)])
        ref_now = self.zmp_ref[min(k, last)]
        c = self.preview.step(body_ref[min(k, last)], future)  # (2, 3) -> state at t + dt
        com_ref_xy = c[:, 0]
        com_vel_ref = c[:, 1]

        i = self.plan.phase_at(t)
        ph = self.plan.phases[i]
        if i != self._phase_index:
            prev = self.plan.phases[self._phase_index]
            if prev.kind == "single":
                self.steps_completed += 1
                self.feet[other_leg(prev.stance)][:2] = prev.swing_to
            self._phase_index = i
        left, right = self.feet["left"].copy(), self.feet["right"].copy()
        support = "double"
        if ph.kind == "single":
            support = ph.stance
            s = (t + self.dt - ph.t0) / ph.duration
            hor, height = swing_profile(s)
            pos = ph.swing_from + (ph.swing_to - ph.swing_from) * hor
            swing = np.array([pos[0], pos[1], self.gait.swing_height * height])
            if ph.stance == "left":
                right = swing
            else:
                left = swing

        share_left = self._left_share(ph, t, support, ref_now)
        fb = None
        if self.opt.stabilize:
            cop_ref = {leg: None for leg in robot.LEGS}
            for leg in robot.LEGS:
                if support == leg:
                    cop_ref[leg] = ref_now
                elif support == "double":
                    cop_ref[leg] = self.feet[leg][:2]
            fb = self.stab.update(state.foot_cop, state.foot_force, cop_ref, share_left, support == "double")
            left[2] += fb.foot_dz["left"]
            right[2] += fb.foot_dz["right"]

        if self.opt.com_adapt_s > 0.0:  # learn the trunk-to-COM offset from the measured COM
            err = np.asarray(state.com[:2]) - self._com_cmd_prev
            self.com_offset[:2] += (self.dt / self.opt.com_adapt_s) * err
        base = np.array(
            [com_ref_xy[0] - self.com_offset[0], com_ref_xy[1] - self.com_offset[1], self.gait.hip_height]
        )
        mf = self.foot_mass
        full_com_ref = ((self.geo.mass - 2.0 * mf) * com_ref_xy + mf * (left[:2] + right[:2])) / self.geo.mass
        self._com_cmd_prev = full_com_ref
        q_des = self._ik(base, left, right)
        if self.opt.track_full_com:
            self.com_offset = self.posture.com(base, q_des) - base
        if support in robot.LEGS and self.opt.swing_attitude:
            swing_leg = other_leg(support)
            rot = quat_to_mat(state.base_quat)
            q_sw = self._ik(base, left, right, {swing_leg: rot})
            q_des[LEG_SLICE[swing_leg]] = q_sw[LEG_SLICE[swing_leg]]
        if fb is not None:
            roll, pitch = trunk_roll_pitch(state.base_quat)
            for leg in robot.LEGS:
                sl = LEG_SLICE[leg]
                q_des[sl.start + 4] += fb.ankle_pitch[leg]
                q_des[sl.start + 5] += fb.ankle_roll[leg]
                if support in ("double", leg):
                    q_des[sl.start + 1] += self.opt.gains.trunk * roll
                    q_des[sl.start + 2] += self.opt.gains.trunk * pitch

        qd_des = (q_des - self._q_prev) / self.dt if k > 0 else np.zeros_like(q_des)
        self._q_prev = q_des
        self.k += 1
        self.done = t >= self.plan.end_time
        self.posture.com(base, q_des)  # the gravity torques below are for the commanded posture
        tau_ff = self.posture.gravity_torques(share_left)
        kp = np.concatenate([KP_LEG, KP_LEG])
        kd = np.concatenate([KD_LEG, KD_LEG])
        return JointCommand(
            seq=state.seq,
            q_des=q_des.tolist(),
            qd_des=qd_des.tolist(),
            kp=kp.tolist(),
            kd=kd.tolist(),
            tau_ff=tau_ff.tolist(),
            strategy="walk",
            zmp_ref=[float(v) for v in ref_now],
            com_ref=[float(full_com_ref[0]), float(full_com_ref[1]), self.z_c],
            support=support,
            steps_completed=self.steps_completed,
            done=self.done,
        )


def quat_to_mat(quat) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def trunk_roll_pitch(quat) -> tuple[float, float]:
    w, x, y, z = quat
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


def other_leg(leg: str) -> str:
    return "right" if leg == "left" else "left"


__all__ = ["FootstepPlan", "InitialPose", "Phase", "WalkingController", "WalkingOptions"]
