"""The controller's picture of the robot, from the sensor readings alone.

``StateEstimator.update(readings)`` runs once per control tick:

1. orientation from the IMU samples (``attitude``), starting upright;
2. the legs at the measured joints (``body``): soles, ankles and COM relative to the trunk;
3. the ground's push on each foot from its ankle F/T sensor (``wrench``) and contact from its
   normal force (``contact``);
4. base position and velocity from the IMU and the loaded legs (``odometry``);
5. COM, COM velocity, soles, centres of pressure and ZMP in the estimator's world frame.

The world frame is the estimator's own: it starts with the feet's midpoint at the origin and
zero yaw, and position and yaw drift in it as they do on a real robot (neither is observable from
these sensors). The walk is planned in that frame and re-anchored where the feet land.

Hot path (every control tick): 3-vectors and 3x3 rotations in plain floats (``control.vec3``),
the odometry as three per-axis filters in floats; the ``Estimate`` holds float tuples.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pushlab import robot
from pushlab.config import GRAVITY, PHYSICS_HZ
from pushlab.control.estimation.attitude import AttitudeFilter
from pushlab.control.estimation.body import BodyKinematics
from pushlab.control.estimation.contact import BREAK_N, ContactDetector
from pushlab.control.estimation.odometry import LegOdometry
from pushlab.control.estimation.wrench import foot_model, ground_reaction
from pushlab.control.vec3 import Mat3, Quat, Vec3, add, cross, mat_mul, mat_vec
from pushlab.state import SensorReadings

#: The specific force handed on (push detection) is the mean over this many of the latest IMU
#: samples (10 ms at 1 kHz): a push acts for 10 ms or more, a touchdown's impact spike for less.
ACCEL_WINDOW_SAMPLES = 10
#: A loaded foot's kinematics are fully trusted from this normal force up (N).
FULL_TRUST_N = 150.0
_GRAVITY = (0.0, 0.0, -GRAVITY)


@dataclass
class Estimate:
    """The estimated state of one tick (estimator's world frame), in float tuples (the controller
    makes arrays of what it computes with: ``np.asarray(state.com[:2])``)."""

    t: float
    q: list[float]  # the encoders, as read
    base_pos: Vec3
    base_quat: Quat  # (w, x, y, z)
    base_linvel: Vec3
    base_angvel: Vec3  # world frame
    accel: Vec3  # specific force, IMU frame: the mean of the last ACCEL_WINDOW_SAMPLES samples
    com: Vec3
    com_vel: Vec3
    foot_force: list[float]  # normal force [left, right], N
    foot_pos: list[Vec3]  # sole centres
    foot_yaw: list[float]
    foot_cop: list[tuple[float, float] | None]  # (x, y) of each sole's centre of pressure
    zmp: tuple[float, float] | None  # (x, y) of the whole robot's
    contact: list[bool]


def _weighted_mean(weights: list[float], points: list[Sequence[float] | None]) -> tuple[float, float] | None:
    """``sum(w p) / sum(w)`` over the points that are not None (the ZMP of the loaded soles'
    centres of pressure), in floats."""
    zx = zy = total = 0.0
    loaded = False
    for w, p in zip(weights, points, strict=True):
        if p is not None:
            zx, zy, total, loaded = zx + w * p[0], zy + w * p[1], total + w, True
    return (zx / total, zy / total) if loaded else None


class StateEstimator:
    """Floating-base estimation for one walk, from an upright start on flat ground."""

    def __init__(self, control_dt: float):
        self.dt = control_dt
        self.kin = BodyKinematics()
        self.foot = foot_model()
        self.contacts = [ContactDetector(control_dt) for _ in robot.LEGS]
        self.attitude = AttitudeFilter(np.array([1.0, 0.0, 0.0, 0.0]), 1.0 / PHYSICS_HZ)
        self.odometry: LegOdometry | None = None
        self._recent_accel: deque = deque(maxlen=ACCEL_WINDOW_SAMPLES)  # the latest samples, oldest first

    def update(self, r: SensorReadings) -> Estimate:
        self.kin.update(r.q, r.qd)
        acc_world = (0.0, 0.0, 0.0)
        first = self.odometry is None
        att = self.attitude
        if not first:  # the first readings are the initial pose itself
            n = len(r.accel)
            sx, sy, sz = att.update_all(r.gyro, r.accel)
            acc_world = (sx / n + _GRAVITY[0], sy / n + _GRAVITY[1], sz / n + _GRAVITY[2])
        rot = att.rotation9
        forces, cops, feet_rot = self._feet(r, rot)
        normal = [max(f[2], 0.0) for f in forces]
        contact = [c.update(fz) for c, fz in zip(self.contacts, normal, strict=True)]
        trust = [min(max((fz - BREAK_N) / (FULL_TRUST_N - BREAK_N), 0.0), 1.0) if c else 0.0
                 for fz, c in zip(normal, contact, strict=True)]
        rel_pos, rel_vel = self._legs_world(rot)
        odo = self._odometry(rel_pos)
        if not first:
            odo.predict(acc_world, self.dt, trust)
        odo.correct(rel_pos, rel_vel, trust)
        self._recent_accel.extend(r.accel)
        return self._estimate(r, rot, normal, cops, feet_rot, contact, rel_pos)

    def _mean_accel(self) -> Vec3:
        """The mean specific force of the latest ``ACCEL_WINDOW_SAMPLES`` IMU samples (IMU frame)."""
        window = self._recent_accel
        n = len(window)
        sx = sy = sz = 0.0
        for x, y, z in window:
            sx, sy, sz = sx + x, sy + y, sz + z
        return (sx / n, sy / n, sz / n)

    def _feet(self, r: SensorReadings, rot: Mat3):
        forces, cops, feet_rot = [], [], []
        for i, leg in enumerate(robot.LEGS):
            foot_rot = mat_mul(rot, self.kin.legs[leg].foot_rot)
            force, cop = ground_reaction(self.foot, r.ankle_force[i], r.ankle_torque[i], foot_rot)
            forces.append(force)
            cops.append(cop)
            feet_rot.append(foot_rot)
        return forces, cops, feet_rot

    def _legs_world(self, rot: Mat3) -> tuple[list[Vec3], list[Vec3]]:
        """Each sole from the trunk, and its velocity relative to the trunk, in world axes."""
        omega = self.attitude.omega_xyz
        rel_pos, rel_vel = [], []
        for leg in robot.LEGS:
            k = self.kin.legs[leg]
            rel_pos.append(mat_vec(rot, k.sole))
            rel_vel.append(mat_vec(rot, add(cross(omega, k.sole), k.sole_vel)))
        return rel_pos, rel_vel

    def _odometry(self, rel_pos: list[Vec3]) -> LegOdometry:
        """The filter, started on the first tick with the feet's midpoint at the origin, soles on z = 0."""
        if self.odometry is None:
            feet = [np.array(p) for p in rel_pos]
            base = -(feet[0] + feet[1]) / 2.0
            self.odometry = LegOdometry(base, [base + p for p in feet])
        return self.odometry

    def _estimate(self, r, rot, normal, cops, feet_rot, contact, rel_pos) -> Estimate:
        pos, vel = self.odometry.pos_vel()
        att, kin = self.attitude, self.kin
        com = add(pos, mat_vec(rot, kin.com))
        com_vel = add(vel, mat_vec(rot, add(cross(att.omega_xyz, kin.com), kin.com_vel)))
        foot_pos, foot_cop = [], []
        for i, leg in enumerate(robot.LEGS):
            foot_pos.append(add(pos, rel_pos[i]))  # rel_pos[i] is rot @ k.sole
            cop = cops[i]
            if cop is None:
                foot_cop.append(None)
            else:
                cx, cy, _ = add(add(pos, mat_vec(rot, kin.legs[leg].ankle)), mat_vec(feet_rot[i], cop))
                foot_cop.append((cx, cy))
        zmp = _weighted_mean(normal, foot_cop)
        return Estimate(
            t=r.t, q=r.q, base_pos=tuple(pos), base_quat=att.quat_wxyz, base_linvel=tuple(vel),
            base_angvel=mat_vec(rot, att.omega_xyz), accel=self._mean_accel(), com=com,
            com_vel=com_vel, foot_force=normal, foot_pos=foot_pos,
            foot_yaw=[math.atan2(fr[3], fr[0]) for fr in feet_rot], foot_cop=foot_cop, zmp=zmp, contact=contact,
        )
