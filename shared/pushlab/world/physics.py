"""The plant: the MuJoCo world of the biped and the ball, and what the robot senses.

The world knows no control law. ``step(command)`` applies a joint command (servo targets,
stiffness, damping, feed-forward torque) for one control period of physics at ``PHYSICS_HZ``
and returns what the robot's sensors read (``SensorReadings``, through ``pushlab.world.sensors``);
``truth()`` gives the simulator's exact state (``GroundTruth``) for logs and evaluation. Pushes
are scheduled here and delivered by ``pushlab.world.push_delivery``; ``measure()`` gives the
support polygon, region and margins (``pushlab.world.measurement``) of the plant's state.

Hot path (every control tick): ``apply`` (slices into MuJoCo's arrays), ``advance`` (``mj_step``
per physics step, the first without the position and velocity stages the last ``mj_forward``
left: the state is checked unmoved by comparing its bytes, which costs 1 us where
``np.array_equal`` costs 10-40), ``truth`` (contact forces summed from ``efc_force``) and ``sense``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from pushlab import robot
from pushlab.config import CONTACT_FRACTION, CONTROL_HZ, FALL_HEIGHT_M, GRAVITY, PHYSICS_HZ
from pushlab.state import JointCommand, SensorReadings
from pushlab.vocabulary import SensorProfile
from pushlab.world.measurement import DeferredMeasurement
from pushlab.world.push_delivery import PushDelivery
from pushlab.world.pushes import PushRecord, PushSpec
from pushlab.world.sensors import SensorSuite, index_span
from pushlab.world.truth import GroundTruth

#: Integrators whose step is ``mj_forward`` then ``mj_implicit`` (``World._step_skip``).
_SKIP_INTEGRATORS = (mujoco.mjtIntegrator.mjINT_IMPLICIT, mujoco.mjtIntegrator.mjINT_IMPLICITFAST)


class World:
    """The biped and the ball in MuJoCo: actuation, physics, pushes and sensing."""

    def __init__(self, control_hz: int = CONTROL_HZ, sensors: SensorProfile = SensorProfile.REALISTIC):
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
        # the same indices as slices where they are contiguous (views: no gather, no scatter)
        self._q, self._v = index_span(self.qadr), index_span(self.vadr)
        self._servo, self._act, self._ff = index_span(self.servo), index_span(self.servo_act), index_span(self.ff)
        self._pyramidal = m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
        self._first_step = self._step_skip if m.opt.integrator in _SKIP_INTEGRATORS else self._step_full
        self.trunk = m.body(robot.ROOT_BODY).id
        self.floor = m.geom(robot.FLOOR_GEOM).id
        self.sole_geom = {leg: m.geom(g).id for leg, g in robot.SOLE_GEOMS.items()}
        self.geom_leg = {gid: leg for leg, gid in self.sole_geom.items()}
        self.sole_site = {leg: m.site(s).id for leg, s in robot.SOLE_SITES.items()}
        self._sole_sites = [self.sole_site[leg] for leg in robot.LEGS]
        self.sensors = SensorSuite(m, self.nstep, sensors)
        self.weight = self.geo.mass * GRAVITY
        self.seq = 0
        self.delivery = PushDelivery(m, self.data)
        self._zmp_ref = [0.0, 0.0]
        self._gains: tuple[list[float], list[float]] | None = None
        self._truth: GroundTruth | None = None
        self._forwarded: tuple[bytes, bytes] | None = None  # qpos, qvel of the last mj_forward (their bytes)

    # -- lifecycle -----------------------------------------------------------------------------
    def reset(self, initial, seed: int = 0) -> SensorReadings:
        """Place the robot in ``initial`` (an InitialPose) at rest; returns the first readings.

        ``seed`` draws the ball speeds of level pushes and, in its own stream, the sensor noise."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._gains = None
        d.qpos[0:3] = initial.base_pos
        d.qpos[3:7] = initial.base_quat
        d.qpos[self.qadr] = initial.q
        d.act[self.servo_act] = initial.q
        self.delivery.reset(seed)
        self.seq = 0
        mujoco.mj_forward(m, d)
        self._forwarded = (d.qpos.tobytes(), d.qvel.tobytes())
        self._truth = None
        self.sensors.reset(d, seed)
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
        kp, kd = cmd.kp, cmd.kd
        if self._gains is None or kp != self._gains[0] or kd != self._gains[1]:
            kp_a = np.asarray(kp, dtype=float)  # servo gains change rarely: write them only then
            m.actuator_gainprm[self.servo, 0] = kp_a
            m.actuator_biasprm[self.servo, 1] = -kp_a
            m.actuator_biasprm[self.servo, 2] = -np.asarray(kd, dtype=float)
            self._gains = (list(kp), list(kd))
        d.act[self._act] = cmd.q_des  # set point now; it integrates qd_des until the next tick
        d.ctrl[self._servo] = cmd.qd_des
        d.ctrl[self._ff] = [t + k * v for t, k, v in zip(cmd.tau_ff, kd, cmd.qd_des, strict=True)]
        self._zmp_ref = list(cmd.zmp_ref)

    def step(self, cmd: JointCommand) -> SensorReadings:
        """Apply ``cmd`` for one control period; returns the sensors' next readings."""
        self.advance(cmd)
        return self.sense()

    def advance(self, cmd: JointCommand) -> None:
        """The physics of one control period under ``cmd`` (pushes included).

        The sensors sample every physics step: ``mj_step`` leaves the sensor values of the state
        it started from (and qpos / qvel of the next one), so each sample takes its joints after
        the step before it and its sensor values after the step from it (``capture_step`` does
        both), and the final ``mj_forward`` gives the last one's sensor values: the states at
        t0 + 1 .. t0 + n physics steps (t0's own sample closed the previous tick)."""
        m, d = self.model, self.data
        self.apply(cmd)
        self.delivery.start()
        fwd = self._forwarded
        if fwd is not None and d.qpos.tobytes() == fwd[0] and d.qvel.tobytes() == fwd[1]:
            self._first_step()  # nothing (a launched ball, a caller) moved the state since mj_forward
        else:
            mujoco.mj_step(m, d)
        sensors = self.sensors
        sensors.capture_joints(d)
        for _ in range(1, self.nstep):
            mujoco.mj_step(m, d)
            sensors.capture_step(d)
        self.delivery.update()
        mujoco.mj_forward(m, d)
        self._forwarded = (d.qpos.tobytes(), d.qvel.tobytes())
        sensors.capture(d, joints=False)  # the last sample's joints came with the last mj_step
        sensors.end_tick()
        self.seq += 1
        self._truth = None

    def _step_full(self) -> None:
        mujoco.mj_step(self.model, self.data)

    def _step_skip(self) -> None:
        """``mj_step`` after an ``mj_forward`` of the same qpos and qvel: the position and velocity
        stages (and their sensors) are still valid, so only actuation onwards is computed (the
        command changed it); the same numbers as ``mj_step``, bit for bit."""
        m, d = self.model, self.data
        mujoco.mj_checkPos(m, d)
        mujoco.mj_checkVel(m, d)
        mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
        mujoco.mj_checkAcc(m, d)
        mujoco.mj_implicit(m, d)

    # -- pushes --------------------------------------------------------------------------------
    def schedule_push(self, spec: PushSpec) -> None:
        self.delivery.schedule(spec)

    @property
    def pending(self) -> list[PushSpec]:
        """Pushes scheduled and not yet started, earliest first."""
        return self.delivery.pending

    @property
    def pushes(self) -> list[PushRecord]:
        """Pushes delivered so far, as measured."""
        return self.delivery.delivered

    # -- sensing and measuring -----------------------------------------------------------------
    def _contact_forces(self):
        """Per-leg normal force and the centre of pressure of all sole-floor contacts."""
        return sole_contact_forces(self.data, self.floor, self.geom_leg, self._pyramidal)

    def sense(self) -> SensorReadings:
        """What the robot's sensors have delivered by now (each channel with its latency)."""
        return self.sensors.readings(self.seq, float(self.data.time))

    def truth(self) -> GroundTruth:
        """The simulator's exact state now (for logs and evaluation, never for the controller)."""
        if self._truth is None:
            self._truth = self._ground_truth()
        return self._truth

    def _ground_truth(self) -> GroundTruth:
        """Hot path (every tick): MuJoCo's arrays read by one ``tolist`` each, sliced as lists."""
        d = self.data
        mujoco.mj_subtreeVel(self.model, d)
        force, zmp, cop = self._contact_forces()
        self._last_force, self._last_zmp = force, zmp
        qpos, qvel = d.qpos.tolist(), d.qvel.tolist()
        q = qpos[self._q] if isinstance(self._q, slice) else [qpos[i] for i in self.qadr]
        qd = qvel[self._v] if isinstance(self._v, slice) else [qvel[i] for i in self.vadr]
        xpos, xmat = d.site_xpos, d.site_xmat
        soles = [(xpos[i].tolist(), xmat[i].tolist()) for i in self._sole_sites]  # ints: no fancy indexing
        return GroundTruth(
            seq=self.seq,
            t=float(d.time),
            q=q,
            qd=qd,
            base_pos=qpos[0:3],
            base_quat=qpos[3:7],
            base_linvel=qvel[0:3],
            base_angvel=qvel[3:6],
            com=d.subtree_com[self.trunk].tolist(),
            com_vel=d.subtree_linvel[self.trunk].tolist(),
            foot_force=[force[leg] for leg in robot.LEGS],
            foot_pos=[p for p, _ in soles],
            foot_yaw=[math.atan2(r[3], r[0]) for _, r in soles],
            zmp=zmp,
            foot_cop=[cop[leg] for leg in robot.LEGS],
        )

    def soles_in_contact(self) -> list[tuple[np.ndarray, float]]:
        self.truth()
        d = self.data
        out = []
        for leg in robot.LEGS:
            if self._last_force[leg] > CONTACT_FRACTION * self.weight:
                sid = self.sole_site[leg]
                out.append((d.site_xpos[sid].copy(), math.atan2(d.site_xmat[sid][3], d.site_xmat[sid][0])))
        return out

    def measure(self) -> DeferredMeasurement:
        """Support polygon, region and margins of the plant's current state (a ``ZmpMeasurement``
        computed when first read). Hot path (every tick): its inputs are the ground truth's lists
        (the soles in contact as ``soles_in_contact`` gives them, the same numbers)."""
        tr = self.truth()
        g = self.geo
        limit = CONTACT_FRACTION * self.weight
        contact = [f > limit for f in tr.foot_force]
        soles = [(tr.foot_pos[i], tr.foot_yaw[i]) for i in range(len(contact)) if contact[i]]
        zmp = None if tr.zmp is None else (float(tr.zmp[0]), float(tr.zmp[1]))
        return DeferredMeasurement(
            soles,
            zmp,
            self._zmp_ref,
            tr.com,
            tr.com_vel,
            contact,
            g.sole_half_length,
            g.sole_half_width,
        )

    def body_poses(self) -> dict[str, tuple[list[float], list[float]]]:
        d = self.data
        return {
            self.model.body(i).name: (d.xpos[i].tolist(), d.xquat[i].tolist())
            for i in range(1, self.model.nbody)
        }


def sole_contact_forces(d: mujoco.MjData, floor: int, geom_leg: dict[int, str], pyramidal: bool):
    """(normal force per leg, ZMP [x, y] or None, each leg's CoP or None) of the sole-floor contacts.

    Hot path (every tick). A contact's normal force is what ``mj_contactForce`` gives, summed the
    same way from ``efc_force`` (a pyramidal cone's edges in order), for all contacts in one pass."""
    left, right = robot.LEGS
    force = {left: 0.0, right: 0.0}
    moment = {left: [0.0, 0.0], right: [0.0, 0.0]}
    n = d.ncon
    if n:
        con = d.contact
        efc = d.efc_force.tolist()
        rows = zip(con.geom[:n].tolist(), con.efc_address[:n].tolist(), con.dim[:n].tolist(), con.pos[:n].tolist(),
                   strict=True)
        for (g1, g2), adr, dim, pos in rows:
            leg = geom_leg.get(g2) if g1 == floor else geom_leg.get(g1) if g2 == floor else None
            if leg is None or adr < 0:
                continue
            if pyramidal and dim > 1:
                fn = 0.0
                for i in range(adr, adr + 2 * (dim - 1)):
                    fn += efc[i]
            else:
                fn = efc[adr]
            if fn <= 0.0:
                continue
            force[leg] += fn
            mo = moment[leg]
            mo[0] += fn * pos[0]
            mo[1] += fn * pos[1]
    total = force[left] + force[right]
    ml, mr = moment[left], moment[right]
    zmp = [(ml[0] + mr[0]) / total, (ml[1] + mr[1]) / total] if total > 1e-6 else None
    cop = {leg: [moment[leg][0] / f, moment[leg][1] / f] if f > 1e-6 else None for leg, f in force.items()}
    return force, zmp, cop
