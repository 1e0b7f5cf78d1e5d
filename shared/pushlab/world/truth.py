"""Simulator ground truth of one tick: for the logs, the recorder and the evaluation only.

The controller never sees this record (an import-linter contract keeps ``pushlab.control`` away
from ``pushlab.world``); over Zenoh it travels on ``pushlab/<robot>/truth``, apart from the sensor
readings on ``pushlab/<robot>/state``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from pushlab.state import from_fields


@dataclass
class GroundTruth:
    """The plant's exact state at one control tick (MuJoCo's own values)."""

    seq: int
    t: float  # sim time, s
    q: list[float]  # joint angles, rad, JOINT_NAMES order
    qd: list[float]  # joint velocities, rad/s
    base_pos: list[float]  # trunk position, world, m
    base_quat: list[float]  # trunk orientation (w, x, y, z)
    base_linvel: list[float]  # trunk linear velocity, world, m/s
    base_angvel: list[float]  # trunk angular velocity, trunk frame (MuJoCo's free joint), rad/s
    com: list[float]  # robot centre of mass, world, m
    com_vel: list[float]  # m/s
    foot_force: list[float]  # normal contact force [left, right], N
    foot_pos: list[list[float]]  # sole centres [left, right], world, m
    foot_yaw: list[float]  # [left, right], rad
    zmp: list[float] | None  # centre of pressure of all sole contacts (x, y), None without contact
    foot_cop: list[list[float] | None]  # centre of pressure of each sole [left, right], None if unloaded

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> GroundTruth:
        return from_fields(cls, d)
