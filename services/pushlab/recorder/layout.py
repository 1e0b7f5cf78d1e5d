"""Every entity path and timeline of a pushlab recording, defined once.

One recording holds one episode of one robot. Layout (``<robot>`` is the robot id)::

    world/<robot>/bodies/<body>            Transform3D per bodies message (world pose; bodies with shapes)
    world/<robot>/bodies/<body>/geoms/{box,capsule,sphere}  static Boxes3D / Capsules3D / Ellipsoids3D
    world/<robot>/bodies/ball              the pushing ball (a body like the others; parked under the floor)
    world/<robot>/push                     Arrows3D, one row per push (impulse at the trunk)
    world/<robot>/com                      Points3D, COM every tick
    world/<robot>/com_path/<k>             LineStrips3D, one row per second of sim time (the trail)
    world/<robot>/ground/zmp/{measured,reference}  Points3D on the floor, every tick
    world/<robot>/ground/capture_point     Points3D on the floor, every tick
    world/<robot>/ground/support_polygon   LineStrips3D on the floor, when it changes
    joints/<joint>                         Scalars [q, q_des], rad, every tick (``<joint>`` from JOINT_NAMES)
    plots/zmp/{x,y}/{measured,reference}   Scalars, m, every tick
    plots/capture_point/{x,y}              Scalars, m, every tick
    events/strategy                        TextLog on each change of the active strategy
    events/push                            TextLog per push
    events/classifier                      TextLog per classifier prediction
    events/status                          TextLog on each change of the sim's health
    episode/summary                        TextDocument (the episode summary, markdown)

Timelines: ``sim_time`` (duration, s) and ``step`` (sequence: the control tick ``seq``).
"""

from __future__ import annotations

from pushlab.robot import BALL_BODY, JOINT_NAMES, LEGS

APP_ID = "pushlab"
SIM_TIME = "sim_time"
STEP = "step"

#: The sagittal joints the joint plots show, grouped as the paper does (hip, knee, ankle).
JOINT_GROUPS: dict[str, tuple[str, ...]] = {
    "hip": tuple(f"{leg}_hip_pitch" for leg in LEGS),
    "knee": tuple(f"{leg}_knee" for leg in LEGS),
    "ankle": tuple(f"{leg}_ankle_pitch" for leg in LEGS),
}
JOINT_SERIES: tuple[str, str] = ("q", "q_des")  # the two series of each joint entity
COM_PATH_SEGMENT_S = 1.0
MEASURED, REFERENCE = "measured", "reference"

JOINTS = "joints"
PLOTS = "plots"
EVENTS = "events"
STRATEGY_LOG = f"{EVENTS}/strategy"
PUSH_LOG = f"{EVENTS}/push"
CLASSIFIER_LOG = f"{EVENTS}/classifier"
STATUS_LOG = f"{EVENTS}/status"
SUMMARY = "episode/summary"


def world(robot: str) -> str:
    return f"world/{robot}"


def body(robot: str, name: str) -> str:
    return f"{world(robot)}/bodies/{name}"


def body_geoms(robot: str, name: str) -> str:
    return f"{body(robot, name)}/geoms"


def ball(robot: str) -> str:
    return body(robot, BALL_BODY)


def push_arrow(robot: str) -> str:
    return f"{world(robot)}/push"


def com(robot: str) -> str:
    return f"{world(robot)}/com"


def com_path(robot: str, k: int) -> str:
    return f"{world(robot)}/com_path/{k:04d}"


def ground(robot: str) -> str:
    """Quantities drawn on the floor (what the top-down view shows, with the feet and the COM)."""
    return f"{world(robot)}/ground"


def zmp(robot: str, which: str) -> str:
    return f"{ground(robot)}/zmp/{which}"


def capture_point(robot: str) -> str:
    return f"{ground(robot)}/capture_point"


def support_polygon(robot: str) -> str:
    return f"{ground(robot)}/support_polygon"


def top_down(robot: str) -> list[str]:
    """Contents of the top-down view: the ground quantities, the feet, the COM and its trail, the push."""
    feet = [f"{body(robot, f'{leg}_foot')}/**" for leg in LEGS]
    return [f"{ground(robot)}/**", com(robot), f"{world(robot)}/com_path/**", push_arrow(robot), *feet]


def joint(name: str) -> str:
    """``joints/<joint>``: measured and commanded angle of one joint (two series)."""
    if name not in JOINT_NAMES:
        raise ValueError(f"unknown joint {name!r}")
    return f"{JOINTS}/{name}"


def zmp_plot(axis: str, which: str) -> str:
    return f"{PLOTS}/zmp/{axis}/{which}"


def capture_point_plot(axis: str) -> str:
    return f"{PLOTS}/capture_point/{axis}"
