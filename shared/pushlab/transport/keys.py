"""Every Zenoh key expression of pushlab, and the rate of each stream, defined once.

Layout (``<robot>`` is one key chunk, see :func:`check_robot_id`)::

    pushlab/<robot>/state            sim -> controller, every control tick: the sensors' readings only
    pushlab/<robot>/truth            sim, every control tick: ground truth (recorder, evaluation; never the controller)
    pushlab/<robot>/joints           sim, every control tick
    pushlab/<robot>/zmp              sim, every control tick
    pushlab/<robot>/push             sim, one per push
    pushlab/<robot>/command          controller -> sim, one per state
    pushlab/<robot>/strategy         sim, on each change of the active strategy
    pushlab/<robot>/episode          sim, once at the end of an episode
    pushlab/<robot>/status           sim, STATUS_HZ and on every health change
    pushlab/<robot>/bodies           sim, BODIES_HZ of sim time
    pushlab/<robot>/model            queryable on the sim: the robot's MJCF
    pushlab/<robot>/control/<verb>   queryable on the sim: start | push | stop | reset
    pushlab/<robot>/lease            queryable on the sim: the control lease (its key to its holder only)
    pushlab/classifier/<task>        queryable on the classifier
    pushlab/@live/<role>/<id>[/...]  liveliness tokens (``**`` never matches ``@live``)
"""

from __future__ import annotations

import re

PREFIX = "pushlab"
LIVE = "@live"

STATE = "state"
TRUTH = "truth"
JOINTS = "joints"
ZMP = "zmp"
PUSH = "push"
COMMAND = "command"
STRATEGY = "strategy"
EPISODE = "episode"
STATUS = "status"
BODIES = "bodies"
MODEL = "model"
CONTROL = "control"
LEASE = "lease"
PREDICTION = "prediction"  # classifier answers, published by whoever asked (the recorder logs them)

#: Streams published under ``pushlab/<robot>/``.
STREAMS: tuple[str, ...] = (STATE, TRUTH, JOINTS, ZMP, PUSH, COMMAND, STRATEGY, EPISODE, STATUS, BODIES, PREDICTION)
#: Verbs of the sim worker's control queryables.
CONTROL_VERBS: tuple[str, ...] = ("start", "push", "stop", "reset")

#: Liveliness roles.
ROLE_SIM = "sim"
ROLE_CONTROLLER = "controller"
ROLE_ROUTER = "router"
ROLE_RECORDER = "recorder"
#: The robot chunk of a controller token that serves every robot (not a valid robot id).
ALL_ROBOTS = "_all"

#: Rates (Hz). "tick" streams follow the episode's control rate (``pushlab.config.CONTROL_HZ``
#: by default); in lockstep they run as fast as the loop, in sim time they are exact.
STATUS_HZ = 2.0  # wall clock, plus one message on every change of health
BODIES_HZ = 50.0  # sim time (every ``control_hz / BODIES_HZ`` ticks)

_ROBOT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def check_robot_id(robot: str) -> str:
    """Return ``robot`` if it is a valid robot id (one key chunk, no wildcards), else raise."""
    if not isinstance(robot, str) or not _ROBOT_ID.match(robot):
        raise ValueError(
            f"invalid robot id {robot!r}: 1-64 characters of letters, digits, '_', '.', '-', "
            "starting with a letter or digit"
        )
    return robot


def robot_key(robot: str, stream: str) -> str:
    """``pushlab/<robot>/<stream>`` (also accepts ``*`` for any robot)."""
    if robot != "*":
        check_robot_id(robot)
    if stream not in STREAMS and stream not in (MODEL, LEASE):
        raise ValueError(f"unknown stream {stream!r}")
    return f"{PREFIX}/{robot}/{stream}"


def state_key(robot: str) -> str:
    return robot_key(robot, STATE)


def truth_key(robot: str) -> str:
    return robot_key(robot, TRUTH)


def joints_key(robot: str) -> str:
    return robot_key(robot, JOINTS)


def zmp_key(robot: str) -> str:
    return robot_key(robot, ZMP)


def push_key(robot: str) -> str:
    return robot_key(robot, PUSH)


def command_key(robot: str) -> str:
    return robot_key(robot, COMMAND)


def strategy_key(robot: str) -> str:
    return robot_key(robot, STRATEGY)


def episode_key(robot: str) -> str:
    return robot_key(robot, EPISODE)


def status_key(robot: str) -> str:
    return robot_key(robot, STATUS)


def bodies_key(robot: str) -> str:
    return robot_key(robot, BODIES)


def model_key(robot: str) -> str:
    return robot_key(robot, MODEL)


def lease_key(robot: str) -> str:
    """``pushlab/<robot>/lease``: the sim's queryable of the robot's control lease."""
    return robot_key(robot, LEASE)


def sim_live_selector() -> str:
    """Liveliness selector for every sim worker's token."""
    return f"{PREFIX}/{LIVE}/{ROLE_SIM}/*"


def parse_sim_live_key(key: str) -> str:
    """``pushlab/@live/sim/<robot>`` -> ``robot``."""
    parts = str(key).split("/")
    if len(parts) != 4 or parts[:3] != [PREFIX, LIVE, ROLE_SIM]:
        raise ValueError(f"not a sim liveliness key: {key!r}")
    return check_robot_id(parts[3])


def prediction_key(robot: str) -> str:
    """``pushlab/<robot>/prediction`` (``*`` for every robot)."""
    return robot_key(robot, PREDICTION)


def control_key(robot: str, verb: str) -> str:
    """``pushlab/<robot>/control/<verb>``; ``verb="*"`` for the queryable of every verb."""
    if robot != "*":
        check_robot_id(robot)
    if verb not in CONTROL_VERBS and verb != "*":
        raise ValueError(f"unknown control verb {verb!r}; one of {CONTROL_VERBS}")
    return f"{PREFIX}/{robot}/{CONTROL}/{verb}"


def robot_all_key(robot: str) -> str:
    """``pushlab/<robot>/**``: every stream of one robot (what a client subscribes to)."""
    check_robot_id(robot)
    return f"{PREFIX}/{robot}/**"


def classifier_key(task: str) -> str:
    """``pushlab/classifier/<task>`` (``task`` e.g. ``push_level``, ``gait``, ``region``)."""
    if not _ROBOT_ID.match(task):
        raise ValueError(f"invalid classifier task {task!r}")
    return f"{PREFIX}/classifier/{task}"


def live_key(role: str, ident: str, *extra: str) -> str:
    """Liveliness token key ``pushlab/@live/<role>/<ident>[/<extra>...]``."""
    chunks = (role, ident, *extra)
    for c in chunks:
        if not c or any(ch in c for ch in "/*?#$@ "):
            raise ValueError(f"invalid liveliness key chunk {c!r}")
    return "/".join((PREFIX, LIVE, *chunks))


def controller_live_key(instance: str, robot: str | None) -> str:
    """Token of a controller instance serving ``robot`` (``None``: every robot)."""
    return live_key(ROLE_CONTROLLER, instance, ALL_ROBOTS if robot is None else check_robot_id(robot))


def controller_live_selector() -> str:
    """Liveliness selector for every controller token."""
    return f"{PREFIX}/{LIVE}/{ROLE_CONTROLLER}/**"


def sim_live_key(robot: str) -> str:
    return live_key(ROLE_SIM, check_robot_id(robot))


def parse_robot_key(key: str) -> tuple[str, str]:
    """Split ``pushlab/<robot>/<stream>[/...]`` into ``(robot, rest)``; raise on other keys."""
    parts = str(key).split("/")
    if len(parts) < 3 or parts[0] != PREFIX:
        raise ValueError(f"not a pushlab robot key: {key!r}")
    return check_robot_id(parts[1]), "/".join(parts[2:])


def parse_controller_live_key(key: str) -> tuple[str, str | None]:
    """``pushlab/@live/controller/<instance>/<robot|_all>`` -> ``(instance, robot or None)``."""
    parts = str(key).split("/")
    if len(parts) != 5 or parts[:3] != [PREFIX, LIVE, ROLE_CONTROLLER]:
        raise ValueError(f"not a controller liveliness key: {key!r}")
    return parts[3], None if parts[4] == ALL_ROBOTS else parts[4]
