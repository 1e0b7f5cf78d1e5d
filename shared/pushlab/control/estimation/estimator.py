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

Hot path (every control tick): element-wise work on 3-vectors in floats, rotations and the
filter's matrices in numpy (the same numpy calls as ever, so the same bits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pushlab import robot
from pushlab.config import GRAVITY, PHYSICS_HZ
from pushlab.control.estimation.attitude import AttitudeFilter
from pushlab.control.estimation.body import BodyKinematics
from pushlab.control.estimation.contact import BREAK_N, ContactDetector
from pushlab.control.estimation.odometry import LegOdometry
from pushlab.control.estimation.wrench import foot_model, ground_reaction
from pushlab.state import SensorReadings

#: The specific force handed on (push detection) is the mean over this many of the latest IMU
#: samples (10 ms at 1 kHz): a push acts for 10 ms or more, a touchdown's impact spike for less.
ACCEL_WINDOW_SAMPLES = 10
#: A loaded foot's kinematics are fully trusted from this normal force up (N).
FULL_TRUST_N = 150.0
_GRAVITY = (0.0, 0.0, -GRAVITY)


@dataclass
class Estimate:
    """The estimated state of one tick (estimator's world frame)."""

    t: float
    q: list[float]  # the encoders, as read
    base_pos: np.ndarray
    base_quat: np.ndarray  # (w, x, y, z)
    base_linvel: np.ndarray
    base_angvel: np.ndarray  # world frame
    accel: np.ndarray  # specific force, IMU frame: the mean of the last ACCEL_WINDOW_SAMPLES samples
    com: np.ndarray
    com_vel: np.ndarray
    foot_force: list[float]  # normal force [left, right], N
    foot_pos: list[np.ndarray]  # sole centres
    foot_yaw: list[float]
    foot_cop: list[np.ndarray | None]  # (x, y) of each sole's centre of pressure
    zmp: np.ndarray | None  # (x, y) of the whole robot's
    contact: list[bool]


def cross(a, b) -> np.ndarray:
    """``np.cross`` of two 3-vectors in plain floats (numpy's costs 20 us)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


def _weighted_mean(weights: list[float], points: list[np.ndarray | None]) -> np.ndarray | None:
    """``sum(w p) / sum(w)`` over the points that are not None (the ZMP of the loaded soles'
    centres of pressure): in floats, added from 0 in the same order as ``sum`` adds the arrays."""
    loaded = [(w, p.tolist()) for w, p in zip(weights, points, strict=True) if p is not None]
    if not loaded:
        return None
    zx = zy = total = 0
    for w, (x, y) in loaded:
        zx, zy, total = zx + w * x, zy + w * y, total + w
    return np.array((zx / total, zy / total))


def _yaw(rot: np.ndarray) -> float:
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


class StateEstimator:
    """Floating-base estimation for one walk, from an upright start on flat ground."""

    def __init__(self, control_dt: float):
        self.dt = control_dt
        self.kin = BodyKinematics()
        self.foot = foot_model()
        self.contacts = [ContactDetector(control_dt) for _ in robot.LEGS]
        self.attitude = AttitudeFilter(np.array([1.0, 0.0, 0.0, 0.0]), 1.0 / PHYSICS_HZ)
        self.odometry: LegOdometry | None = None
        self._recent_accel = np.empty((0, 3))  # the latest ACCEL_WINDOW_SAMPLES samples, oldest first

    def update(self, r: SensorReadings) -> Estimate:
        accel = np.asarray(r.accel, dtype=float)
        self.kin.update(r.q, r.qd)
        acc_world = np.zeros(3)
        first = self.odometry is None
        if not first:  # the first readings are the initial pose itself
            n = len(accel)
            sx, sy, sz = self.attitude.update_all(r.gyro, r.accel)
            acc_world = np.array((sx / n + _GRAVITY[0], sy / n + _GRAVITY[1], sz / n + _GRAVITY[2]))
        rot = self.attitude.rotation
        omega_world = rot @ self.attitude.omega
        forces, cops, feet_rot = self._feet(r, rot)
        normal = [max(float(f[2]), 0.0) for f in forces]
        contact = [c.update(fz) for c, fz in zip(self.contacts, normal, strict=True)]
        trust = [min(max((fz - BREAK_N) / (FULL_TRUST_N - BREAK_N), 0.0), 1.0) if c else 0.0
                 for fz, c in zip(normal, contact, strict=True)]
        rel_pos, rel_vel = self._legs_world(rot)
        odo = self._odometry(rel_pos)
        if not first:
            odo.predict(acc_world, self.dt, trust)
        odo.correct(rel_pos, rel_vel, trust)
        self._recent_accel = np.concatenate((self._recent_accel, accel))[-ACCEL_WINDOW_SAMPLES:]
        mean_accel = np.add.reduce(self._recent_accel, axis=0) / len(self._recent_accel)  # np.mean's own steps
        return self._estimate(r, rot, omega_world, mean_accel, normal, cops, feet_rot, contact, rel_pos)

    def _feet(self, r: SensorReadings, rot: np.ndarray):
        forces, cops, feet_rot = [], [], []
        for i, leg in enumerate(robot.LEGS):
            foot_rot = rot @ self.kin.legs[leg].foot_rot
            force, cop = ground_reaction(self.foot, r.ankle_force[i], r.ankle_torque[i], foot_rot)
            forces.append(force)
            cops.append(cop)
            feet_rot.append(foot_rot)
        return forces, cops, feet_rot

    def _legs_world(self, rot: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Each sole from the trunk, and its velocity relative to the trunk, in world axes."""
        omega = self.attitude.omega_xyz
        rel_pos, rel_vel = [], []
        for leg in robot.LEGS:
            k = self.kin.legs[leg]
            rel_pos.append(rot @ k.sole)
            rel_vel.append(rot @ (cross(omega, k.sole) + k.sole_vel))
        return rel_pos, rel_vel

    def _odometry(self, rel_pos: list[np.ndarray]) -> LegOdometry:
        """The filter, started on the first tick with the feet's midpoint at the origin, soles on z = 0."""
        if self.odometry is None:
            mid = (rel_pos[0] + rel_pos[1]) / 2.0
            base = -mid
            self.odometry = LegOdometry(base, [base + p for p in rel_pos])
        return self.odometry

    def _estimate(self, r, rot, omega_world, accel, normal, cops, feet_rot, contact, rel_pos) -> Estimate:
        p, v = self.odometry.pos.copy(), self.odometry.vel.copy()
        att = self.attitude
        com = p + rot @ self.kin.com
        com_vel = v + rot @ (cross(att.omega_xyz, self.kin.com) + self.kin.com_vel)
        foot_pos, foot_cop = [], []
        for i, leg in enumerate(robot.LEGS):
            k = self.kin.legs[leg]
            foot_pos.append(p + rel_pos[i])  # rel_pos[i] is rot @ k.sole
            cop = cops[i]
            foot_cop.append(None if cop is None else (p + rot @ k.ankle + feet_rot[i] @ cop)[:2])
        zmp = _weighted_mean(normal, foot_cop)
        return Estimate(
            t=r.t, q=r.q, base_pos=p, base_quat=att.quat.copy(), base_linvel=v, base_angvel=omega_world,
            accel=accel, com=com, com_vel=com_vel, foot_force=normal, foot_pos=foot_pos,
            foot_yaw=[_yaw(fr) for fr in feet_rot], foot_cop=foot_cop, zmp=zmp, contact=contact,
        )
