"""The plant: the MuJoCo world of the biped and the ball, its sensors and its measurements.

The world knows no control law. ``step(command)`` applies a joint command (servo targets,
stiffness, damping, feed-forward torque) for one control period of physics at ``PHYSICS_HZ``
and returns what the robot senses. Pushes are scheduled and delivered here: a rigid ball
launched at the trunk, or an exact impulse (a constant force over ``IMPULSE_WINDOW_S``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from pushlab import robot
from pushlab.config import (
    BALL_MASS_KG,
    BALL_PARK_AFTER_S,
    CONTACT_FRACTION,
    CONTROL_HZ,
    FALL_HEIGHT_M,
    GRAVITY,
    IMPULSE_WINDOW_S,
    PHYSICS_HZ,
    PUSH_LEVELS,
    SAFE_MARGIN_M,
)
from pushlab.state import JointCommand, RobotState
from pushlab.world.pushes import PushRecord, PushSpec
from pushlab.world.support import classify_region, signed_distance, support_polygon

BALL_PARK = np.array([0.0, 0.0, -5.0])
BALL_GAP_M = 0.03  # the ball starts this far from the trunk surface
BALL_HIT_HEIGHT_M = 0.25  # above the hip axis: middle of the torso box


@dataclass
class ZmpMeasurement:
    zmp: list[float] | None
    zmp_ref: list[float]
    support_polygon: list[list[float]]  # soles in contact (unshrunk)
    safe_polygon: list[list[float]]  # soles shrunk by SAFE_MARGIN_M
    region: str
    margin: float | None  # distance of the ZMP inside the soles' polygon (negative outside)
    safe_margin: float | None  # distance inside the safe polygon
    capture_point: list[float]
    cp_margin: float | None  # distance of the capture point inside the soles' polygon (negative outside)
    com: list[float]
    contact: list[bool]

    def to_dict(self) -> dict:
        return asdict(self)


class World:
    def __init__(self, control_hz: int = CONTROL_HZ):
        if PHYSICS_HZ % control_hz:
            raise ValueError(f"control rate {control_hz} Hz must divide the physics rate {PHYSICS_HZ} Hz")
        self.model = m = robot.load_model()
        self.data = mujoco.MjData(m)
        self.control_hz = control_hz
        self.nstep = PHYSICS_HZ // control_hz
        self.dt = 1.0 / control_hz
        self.geo = robot.geometry()
        self.qadr = np.array([m.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in robot.JOINT_NAMES])
        self.servo = np.array([m.actuator(n + robot.SERVO_SUFFIX).id for n in robot.JOINT_NAMES])
        self.servo_act = m.actuator_actadr[self.servo]
        self.ff = np.array([m.actuator(n + robot.FF_SUFFIX).id for n in robot.JOINT_NAMES])
        self.trunk = m.body(robot.ROOT_BODY).id
        self.ball = m.body(robot.BALL_BODY).id
        self.ball_qadr = m.joint(robot.BALL_BODY).qposadr[0]
        self.ball_vadr = m.joint(robot.BALL_BODY).dofadr[0]
        self.ball_geom = m.geom(robot.BALL_BODY).id
        self.floor = m.geom(robot.FLOOR_GEOM).id
        self.sole_geom = {leg: m.geom(g).id for leg, g in robot.SOLE_GEOMS.items()}
        self.geom_leg = {gid: leg for leg, gid in self.sole_geom.items()}
        self.sole_site = {leg: m.site(s).id for leg, s in robot.SOLE_SITES.items()}
        self.accel_adr = m.sensor_adr[m.sensor(robot.ACCEL_SENSOR).id]
        self.gyro_adr = m.sensor_adr[m.sensor(robot.GYRO_SENSOR).id]
        self.weight = self.geo.mass * GRAVITY
        self._force6 = np.zeros(6)
        self.seq = 0
        self.pending: list[PushSpec] = []
        self.pushes: list[PushRecord] = []
        self._active: dict | None = None
        self._zmp_ref = [0.0, 0.0]
        self._rng = np.random.default_rng(0)
        self._gains: tuple[np.ndarray, np.ndarray] | None = None

    # -- lifecycle -----------------------------------------------------------------------------
    def reset(self, initial, seed: int = 0) -> RobotState:
        """Place the robot in ``initial`` (an InitialPose) at rest; returns the first state."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._gains = None
        d.qpos[0:3] = initial.base_pos
        d.qpos[3:7] = initial.base_quat
        d.qpos[self.qadr] = initial.q
        d.act[self.servo_act] = initial.q
        self._park_ball()
        self.seq = 0
        self.pending, self.pushes, self._active = [], [], None
        self._rng = np.random.default_rng(seed)
        self._hold = np.asarray(initial.q, dtype=float)
        mujoco.mj_forward(m, d)
        return self.sense()

    @property
    def t(self) -> float:
        return float(self.data.time)

    @property
    def fallen(self) -> bool:
        d = self.data
        z_axis_up = d.xmat[self.trunk][8]  # cos of the trunk tilt
        return bool(d.xpos[self.trunk][2] < FALL_HEIGHT_M or z_axis_up < math.cos(math.radians(60)))

    # -- actuation -----------------------------------------------------------------------------
    def apply(self, cmd: JointCommand) -> None:
        m, d = self.model, self.data
        kp = np.asarray(cmd.kp, dtype=float)
        kd = np.asarray(cmd.kd, dtype=float)
        if self._gains is None or not (np.array_equal(kp, self._gains[0]) and np.array_equal(kd, self._gains[1])):
            m.actuator_gainprm[self.servo, 0] = kp  # servo gains change rarely: write them only then
            m.actuator_biasprm[self.servo, 1] = -kp
            m.actuator_biasprm[self.servo, 2] = -kd
            self._gains = (kp, kd)
        d.act[self.servo_act] = cmd.q_des  # set point now; it integrates qd_des until the next tick
        d.ctrl[self.servo] = cmd.qd_des
        d.ctrl[self.ff] = np.asarray(cmd.tau_ff) + kd * np.asarray(cmd.qd_des)
        self._zmp_ref = list(cmd.zmp_ref)

    def step(self, cmd: JointCommand) -> RobotState:
        """Apply ``cmd`` for one control period; returns the next state."""
        self.advance(cmd)
        return self.sense()

    def advance(self, cmd: JointCommand) -> None:
        """The physics of one control period under ``cmd`` (pushes included), without sensing."""
        self.apply(cmd)
        self._start_pushes()
        mujoco.mj_step(self.model, self.data, nstep=self.nstep)
        self._update_pushes()
        mujoco.mj_forward(self.model, self.data)
        self.seq += 1

    # -- pushes --------------------------------------------------------------------------------
    def schedule_push(self, spec: PushSpec) -> None:
        spec.validate()
        self.pending.append(spec)
        self.pending.sort(key=lambda p: p.time_s)

    def _heading(self) -> float:
        mat = self.data.xmat[self.trunk]
        return math.atan2(mat[3], mat[0])

    def _start_pushes(self) -> None:
        if self._active is not None or not self.pending or self.pending[0].time_s > self.t + 1e-9:
            return
        spec = self.pending.pop(0)
        d = self.data
        ang = self._heading() + math.radians(spec.angle_deg)
        direction = np.array([math.cos(ang), math.sin(ang), 0.0])
        mujoco.mj_subtreeVel(self.model, d)
        com_vel = d.subtree_linvel[self.trunk].copy()
        act = {"spec": spec, "dir": direction, "t0": self.t, "com_vel0": com_vel, "contact": False}
        if spec.impulse_ns is not None:
            act["mode"] = "impulse"
            act["force"] = direction * (spec.impulse_ns / IMPULSE_WINDOW_S)
            act["speed"] = 0.0
            d.xfrc_applied[self.trunk, 0:3] = act["force"]
        else:
            lvl = PUSH_LEVELS[spec.level]
            speed = (
                spec.speed_mps
                if spec.speed_mps is not None
                else self._rng.uniform(lvl.speed_min, lvl.speed_max)
            )
            act["mode"] = "ball"
            act["speed"] = float(speed)
            self._launch_ball(direction, float(speed))
            act["ball_v0"] = d.qvel[self.ball_vadr : self.ball_vadr + 3].copy()
        self._active = act

    def _launch_ball(self, direction: np.ndarray, speed: float) -> None:
        d = self.data
        rot = d.xmat[self.trunk].reshape(3, 3)
        target = d.xpos[self.trunk] + rot @ np.array([0.0, 0.0, BALL_HIT_HEIGHT_M])
        torso = self.model.geom("torso")
        local = rot.T @ direction
        hx, hy = torso.size[0], torso.size[1]
        to_surface = min(hx / max(abs(local[0]), 1e-9), hy / max(abs(local[1]), 1e-9))
        radius = self.model.geom_size[self.ball_geom][0]
        start = target - direction * (to_surface + radius + BALL_GAP_M)
        trunk_vel = d.qvel[0:3].copy()
        trunk_vel[2] = 0.0
        d.qpos[self.ball_qadr : self.ball_qadr + 3] = start
        d.qpos[self.ball_qadr + 3 : self.ball_qadr + 7] = [1.0, 0.0, 0.0, 0.0]
        d.qvel[self.ball_vadr : self.ball_vadr + 6] = 0.0
        d.qvel[self.ball_vadr : self.ball_vadr + 3] = trunk_vel + direction * speed

    def _park_ball(self) -> None:
        d = self.data
        d.qpos[self.ball_qadr : self.ball_qadr + 3] = BALL_PARK
        d.qpos[self.ball_qadr + 3 : self.ball_qadr + 7] = [1.0, 0.0, 0.0, 0.0]
        d.qvel[self.ball_vadr : self.ball_vadr + 6] = 0.0

    def _ball_touching(self) -> bool:
        d = self.data
        g1 = d.contact.geom1[: d.ncon]
        g2 = d.contact.geom2[: d.ncon]
        return bool(np.any((g1 == self.ball_geom) | (g2 == self.ball_geom)))

    def _update_pushes(self) -> None:
        act = self._active
        if act is None:
            return
        d = self.data
        elapsed = self.t - act["t0"]
        if act["mode"] == "impulse":
            if elapsed < IMPULSE_WINDOW_S - 1e-9:
                return
            d.xfrc_applied[self.trunk, 0:3] = 0.0
            impulse_vec = act["force"] * IMPULSE_WINDOW_S
        else:
            touching = self._ball_touching()
            act["contact"] |= touching
            if not (act["contact"] and not touching) and elapsed < BALL_PARK_AFTER_S:
                return
            v_now = d.qvel[self.ball_vadr : self.ball_vadr + 3].copy()
            impulse_vec = BALL_MASS_KG * (act["ball_v0"] - v_now)
            self._park_ball()
        mujoco.mj_forward(self.model, d)
        mujoco.mj_subtreeVel(self.model, d)
        com_vel = d.subtree_linvel[self.trunk].copy()
        spec: PushSpec = act["spec"]
        self.pushes.append(
            PushRecord(
                level=spec.level,
                time_s=float(act["t0"]),
                angle_deg=float(spec.angle_deg),
                mode=act["mode"],
                ball_speed_mps=act["speed"],
                impulse_ns=float(np.dot(impulse_vec, act["dir"])),
                impulse_vec=[float(v) for v in impulse_vec],
                delta_v_mps=float(np.dot(com_vel - act["com_vel0"], act["dir"])),
                com_vel_before=[float(v) for v in act["com_vel0"]],
                com_vel_after=[float(v) for v in com_vel],
            )
        )
        self._active = None

    # -- sensing and measuring -----------------------------------------------------------------
    def _contact_forces(self):
        """Per-leg normal force and the centre of pressure of all sole-floor contacts."""
        m, d = self.model, self.data
        force = {"left": 0.0, "right": 0.0}
        leg_moment = {"left": np.zeros(2), "right": np.zeros(2)}
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if g1 == self.floor:
                leg = self.geom_leg.get(g2)
            elif g2 == self.floor:
                leg = self.geom_leg.get(g1)
            else:
                continue
            if leg is None:
                continue
            mujoco.mj_contactForce(m, d, i, self._force6)
            fn = float(self._force6[0])
            if fn <= 0.0:
                continue
            force[leg] += fn
            leg_moment[leg] += fn * c.pos[:2]
        total = force["left"] + force["right"]
        zmp = (leg_moment["left"] + leg_moment["right"]) / total if total > 1e-6 else None
        cop = {leg: leg_moment[leg] / force[leg] if force[leg] > 1e-6 else None for leg in force}
        return force, zmp, cop

    def sense(self) -> RobotState:
        d = self.data
        mujoco.mj_subtreeVel(self.model, d)
        force, zmp, cop = self._contact_forces()
        self._last_force, self._last_zmp = force, zmp
        feet_pos = [d.site_xpos[self.sole_site[leg]].tolist() for leg in robot.LEGS]
        feet_yaw = [
            math.atan2(d.site_xmat[self.sole_site[leg]][3], d.site_xmat[self.sole_site[leg]][0])
            for leg in robot.LEGS
        ]
        return RobotState(
            seq=self.seq,
            t=float(d.time),
            q=d.qpos[self.qadr].tolist(),
            qd=d.qvel[self.vadr].tolist(),
            base_pos=d.qpos[0:3].tolist(),
            base_quat=d.qpos[3:7].tolist(),
            base_linvel=d.qvel[0:3].tolist(),
            base_angvel=d.qvel[3:6].tolist(),
            accel=d.sensordata[self.accel_adr : self.accel_adr + 3].tolist(),
            gyro=d.sensordata[self.gyro_adr : self.gyro_adr + 3].tolist(),
            com=d.subtree_com[self.trunk].tolist(),
            com_vel=d.subtree_linvel[self.trunk].tolist(),
            foot_force=[force["left"], force["right"]],
            foot_pos=feet_pos,
            foot_yaw=feet_yaw,
            zmp=None if zmp is None else zmp.tolist(),
            foot_cop=[None if cop[leg] is None else cop[leg].tolist() for leg in robot.LEGS],
        )

    def soles_in_contact(self) -> list[tuple[np.ndarray, float]]:
        d = self.data
        out = []
        for leg in robot.LEGS:
            if self._last_force[leg] > CONTACT_FRACTION * self.weight:
                sid = self.sole_site[leg]
                out.append((d.site_xpos[sid].copy(), math.atan2(d.site_xmat[sid][3], d.site_xmat[sid][0])))
        return out

    def measure(self) -> ZmpMeasurement:
        """Support polygon, region and margins of the last sensed state."""
        g = self.geo
        soles = self.soles_in_contact()
        zmp = None if self._last_zmp is None else (float(self._last_zmp[0]), float(self._last_zmp[1]))
        poly = support_polygon(soles, g.sole_half_length, g.sole_half_width)
        safe = support_polygon(soles, g.sole_half_length, g.sole_half_width, SAFE_MARGIN_M)
        d = self.data
        com = d.subtree_com[self.trunk]
        vel = d.subtree_linvel[self.trunk]
        omega = math.sqrt(GRAVITY / max(float(com[2]), 1e-3))
        has = zmp is not None and poly is not None
        safe_margin = signed_distance(safe, zmp) if has else None
        cp = (float(com[0] + vel[0] / omega), float(com[1] + vel[1] / omega))
        return ZmpMeasurement(
            zmp=None if zmp is None else list(zmp),
            zmp_ref=list(self._zmp_ref),
            support_polygon=[] if poly is None else [list(p) for p in poly],
            safe_polygon=[] if safe is None else [list(p) for p in safe],
            region=classify_region(zmp, soles, safe, safe_margin=safe_margin) if has else "outside",
            margin=signed_distance(poly, zmp) if has else None,
            safe_margin=safe_margin,
            capture_point=list(cp),
            cp_margin=signed_distance(poly, cp) if poly is not None else None,
            com=com.tolist(),
            contact=[bool(self._last_force[leg] > CONTACT_FRACTION * self.weight) for leg in robot.LEGS],
        )

    def body_poses(self) -> dict[str, tuple[list[float], list[float]]]:
        d = self.data
        return {
            self.model.body(i).name: (d.xpos[i].tolist(), d.xquat[i].tolist())
            for i in range(1, self.model.nbody)
        }
