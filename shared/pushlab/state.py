"""The two messages of the control loop: what the plant senses and what the controller commands.

Both are plain dataclasses of floats, ints, strings and lists so that ``from_dict(to_dict(x))``
is exact (JSON keeps every float64 bit): a controller fed over Zenoh sees exactly what it sees
in-process, which is what makes lockstep episodes bit-identical.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import numpy as np

from pushlab.robot import NUM_JOINTS


def _floats(x) -> list[float]:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


@dataclass
class RobotState:
    """What the sim worker senses at one control tick (published on ``pushlab/<robot>/state``)."""

    seq: int
    t: float  # sim time, s
    q: list[float]  # joint angles, rad, JOINT_NAMES order
    qd: list[float]  # joint velocities, rad/s
    base_pos: list[float]  # trunk position, world, m
    base_quat: list[float]  # trunk orientation (w, x, y, z)
    base_linvel: list[float]  # trunk linear velocity, world, m/s
    base_angvel: list[float]  # trunk angular velocity, world, rad/s
    accel: list[float]  # pelvis accelerometer, sensor frame, m/s^2
    gyro: list[float]  # pelvis gyro, sensor frame, rad/s
    com: list[float]  # robot centre of mass, world, m
    com_vel: list[float]  # m/s
    foot_force: list[float]  # normal contact force [left, right], N
    foot_pos: list[list[float]]  # sole centres [left, right], world, m
    foot_yaw: list[float]  # [left, right], rad
    zmp: list[float] | None  # measured centre of pressure (x, y), None without contact
    foot_cop: list[list[float] | None]  # centre of pressure of each sole [left, right], None if unloaded

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> RobotState:
        return _from_dict(cls, d)


@dataclass
class JointCommand:
    """The controller's answer to the state with the same ``seq`` (``pushlab/<robot>/command``).

    The sim worker's joint servos apply ``kp (q_des - q) + kd (qd_des - qd) + tau_ff`` at the
    physics rate, clamped to each joint's torque limit.
    """

    seq: int
    q_des: list[float]
    qd_des: list[float]
    kp: list[float]
    kd: list[float]
    tau_ff: list[float]
    strategy: str = "walk"  # walk | ankle | hip | step | hold
    zmp_ref: list[float] = field(default_factory=lambda: [0.0, 0.0])
    com_ref: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    support: str = "double"  # double | left | right (planned)
    steps_completed: int = 0
    recovery_steps: int = 0  # capture steps inserted so far
    done: bool = False  # the walk plan is finished and the robot stands

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> JointCommand:
        return _from_dict(cls, d)

    def validate(self) -> None:
        for name in ("q_des", "qd_des", "kp", "kd", "tau_ff"):
            v = getattr(self, name)
            if len(v) != NUM_JOINTS or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be {NUM_JOINTS} finite numbers")


def _from_dict(cls, d: dict):
    names = {f.name for f in fields(cls)}
    unknown = set(d) - names
    if unknown:
        raise ValueError(f"unknown fields for {cls.__name__}: {sorted(unknown)}")
    return cls(**d)
