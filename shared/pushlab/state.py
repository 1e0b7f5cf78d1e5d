"""The two messages of the control loop: what the robot's sensors read and what the controller commands.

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
class SensorReadings:
    """What the robot's own sensors report at one control tick: the controller's only input
    (published on ``pushlab/<robot>/state``). Simulator ground truth is not here: it is the
    plant's ``pushlab.world.truth.GroundTruth``, which the controller cannot import.

    The IMU samples at the physics rate, so a tick carries every sample since the previous one
    (oldest first); encoders and the ankle force/torque sensors give their latest reading. Each
    channel arrives with its own latency (``pushlab.world.sensors``).
    """

    seq: int
    t: float  # sim time of the tick, s (the readings are older by their latency)
    q: list[float]  # joint encoders, rad, JOINT_NAMES order
    qd: list[float]  # joint velocities from the drives (differentiated, filtered encoders), rad/s
    accel: list[list[float]]  # pelvis accelerometer samples (specific force), IMU frame, m/s^2
    gyro: list[list[float]]  # pelvis gyro samples, IMU frame, rad/s
    ankle_force: list[list[float]]  # [left, right] force the ankle exerts on the foot, foot frame, N
    ankle_torque: list[list[float]]  # [left, right] torque about the ankle point, foot frame, N m

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> SensorReadings:
        return from_fields(cls, d)


@dataclass
class JointCommand:
    """The controller's answer to the readings with the same ``seq`` (``pushlab/<robot>/command``).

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
    # the controller's state estimate for this tick (telemetry: the sim scores it against truth)
    est_base_pos: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    est_base_quat: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    est_base_linvel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    est_com: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    est_com_vel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    est_zmp: list[float] | None = None  # centre of pressure from the ankle F/T sensors
    est_foot_force: list[float] = field(default_factory=lambda: [0.0, 0.0])  # normal force [left, right], N

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> JointCommand:
        return from_fields(cls, d)

    def validate(self) -> None:
        for name in ("q_des", "qd_des", "kp", "kd", "tau_ff"):
            v = getattr(self, name)
            if len(v) != NUM_JOINTS or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be {NUM_JOINTS} finite numbers")


def from_fields(cls, d: dict):
    """``cls(**d)`` for a dataclass, refusing fields it does not have (with their names)."""
    names = {f.name for f in fields(cls)}
    unknown = set(d) - names
    if unknown:
        raise ValueError(f"unknown fields for {cls.__name__}: {sorted(unknown)}")
    return cls(**d)
