"""The shipped biped: names of its joints, bodies, sites and sensors, and its geometry.

Every fact about the robot is written once, here or in ``biped.xml``; the geometry constants
below are read from the compiled model so the two cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources

import mujoco
import numpy as np

from pushlab.vocabulary import Support

MODEL_FILE = "biped.xml"
#: The legs, left first: the order of every per-leg list (and the names of the single supports).
LEGS: tuple[str, str] = (Support.LEFT.value, Support.RIGHT.value)
LEG_JOINTS: tuple[str, ...] = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS)
NUM_JOINTS = len(JOINT_NAMES)
#: The joints the paper classifies on (sagittal hip, knee and ankle of both legs).
CLASSIFIED_JOINTS: tuple[str, ...] = tuple(
    f"{leg}_{j}" for leg in LEGS for j in ("hip_pitch", "knee", "ankle_pitch")
)
ROOT_BODY = "trunk"
TRUNK_GEOMS: tuple[str, ...] = ("pelvis", "torso", "head")
#: The massless cylinder around the torso that the ball hits (its round section makes the contact
#: normal lie along the push at every angle).
BUMPER_GEOM = "bumper"
BALL_BODY = "ball"
FLOOR_GEOM = "floor"
SOLE_GEOMS: dict[str, str] = {leg: f"{leg}_sole" for leg in LEGS}
SOLE_SITES: dict[str, str] = {leg: f"{leg}_sole" for leg in LEGS}
ANKLE_SITES: dict[str, str] = {leg: f"{leg}_ankle" for leg in LEGS}
FOOT_BODIES: dict[str, str] = {leg: f"{leg}_foot" for leg in LEGS}
ACCEL_SENSOR = "pelvis_accel"
GYRO_SENSOR = "pelvis_gyro"
ANKLE_FORCE_SENSORS: dict[str, str] = {leg: f"{leg}_ankle_force" for leg in LEGS}
ANKLE_TORQUE_SENSORS: dict[str, str] = {leg: f"{leg}_ankle_torque" for leg in LEGS}
IMU_SITE = "imu"
SERVO_SUFFIX = "_servo"
FF_SUFFIX = "_ff"


def joint_index(name: str) -> int:
    """Index of a joint in ``JOINT_NAMES`` (and in every 12-vector of the project)."""
    return JOINT_NAMES.index(name)


def model_xml_path() -> str:
    return str(resources.files(__package__).joinpath(MODEL_FILE))


def load_model() -> mujoco.MjModel:
    """A fresh compiled model (each world owns one: it changes servo gains in place)."""
    return mujoco.MjModel.from_xml_path(model_xml_path())


@dataclass(frozen=True)
class Geometry:
    """Dimensions of the robot, read from the compiled model."""

    mass: float  # robot without the ball, kg
    hip_offset_y: float  # lateral distance pelvis centre -> hip joint, m
    thigh: float  # hip -> knee, m
    shank: float  # knee -> ankle, m
    ankle_height: float  # ankle -> sole, m
    sole_center_x: float  # sole centre ahead of the ankle, m
    sole_half_length: float
    sole_half_width: float
    toe: float  # ankle -> toe edge, m
    heel: float  # ankle -> heel edge, m
    torque_limits: tuple[float, ...]  # per joint, N m, in JOINT_NAMES order
    joint_ranges: tuple[tuple[float, float], ...]  # rad
    trunk_mass: float
    trunk_inertia_pitch: float  # about the hip axis, kg m^2 (for the hip strategy)
    trunk_com_height: float  # trunk COM above the hip axis, m
    height: float  # standing height with straight legs, m


@cache
def geometry() -> Geometry:
    m = load_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    body = lambda n: m.body(n).id  # noqa: E731
    knee = m.body("left_shank").pos
    ankle = m.body("left_ankle_link").pos
    sole = m.geom(SOLE_GEOMS[LEGS[0]])
    trunk = body(ROOT_BODY)
    robot_mass = float(m.body_subtreemass[trunk])
    jids = [m.joint(n).id for n in JOINT_NAMES]
    trunk_com = m.body_ipos[trunk]
    trunk_mass = float(m.body_mass[trunk])
    i_pitch = float(m.body_inertia[trunk][1] + trunk_mass * (trunk_com[0] ** 2 + trunk_com[2] ** 2))
    ankle_height = float(-(sole.pos[2] - sole.size[2]))
    top = max(float(d.geom_xpos[g][2] + m.geom_size[g][0]) for g in [m.geom("head").id])
    hip_z = float(d.xpos[trunk][2])
    straight_leg = float(-knee[2] - ankle[2]) + ankle_height
    return Geometry(
        mass=robot_mass,
        hip_offset_y=float(m.body("left_hip_yaw_link").pos[1]),
        thigh=float(-knee[2]),
        shank=float(-ankle[2]),
        ankle_height=ankle_height,
        sole_center_x=float(sole.pos[0]),
        sole_half_length=float(sole.size[0]),
        sole_half_width=float(sole.size[1]),
        toe=float(sole.pos[0] + sole.size[0]),
        heel=float(sole.size[0] - sole.pos[0]),
        torque_limits=tuple(float(m.jnt_actfrcrange[j][1]) for j in jids),
        joint_ranges=tuple((float(m.jnt_range[j][0]), float(m.jnt_range[j][1])) for j in jids),
        trunk_mass=trunk_mass,
        trunk_inertia_pitch=i_pitch,
        trunk_com_height=float(trunk_com[2]),
        height=top - hip_z + straight_leg,
    )


def torque_limits() -> np.ndarray:
    return np.asarray(geometry().torque_limits)
