"""The controller service's logic without Zenoh: sensor readings in, encoded commands out.

One controller core per (robot, episode, segment), built by ``factory(config_dict)``; a few
recent ones per robot are kept so a stray state of another episode cannot evict the live one.
A repeated state (same seq) gets the cached command again without stepping the core, so a sim
that resends after a timeout stays deterministic.
"""

from __future__ import annotations

import logging
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pushlab.controller.frames import is_zero, unshift_command
from pushlab.transport import keys
from pushlab.transport.messages import DecodeError, DropCounter, decode_state, encode_command
from pushlab.vocabulary import Strategy

log = logging.getLogger("pushlab.controller")

CORES_PER_ROBOT = 4

Factory = Callable[[dict], Any]


def default_factory(config: dict) -> Any:
    """``pushlab.episode.runner.make_controller(EpisodeConfig.from_dict(config))``."""
    from pushlab.episode.config import EpisodeConfig
    from pushlab.episode.runner import make_controller

    return make_controller(EpisodeConfig.from_dict(config))


class EchoCore:
    """A null controller core (holds the encoders' joint angles): for transport benchmarks only."""

    def __init__(self, config: dict):  # noqa: ARG002
        pass

    def step(self, state) -> Any:
        from pushlab.state import JointCommand

        n = len(state.q)
        return JointCommand(seq=state.seq, q_des=list(state.q), qd_des=[0.0] * n, kp=[100.0] * n,
                            kd=[1.0] * n, tau_ff=[0.0] * n, strategy=Strategy.HOLD)


FACTORIES: dict[str, Factory] = {"walking": default_factory, "echo": EchoCore}


@dataclass
class CoreSlot:
    core: Any  # None when building it failed
    origin: list[float]
    last_seq: int = -1
    last_reply: bytes | None = None


@dataclass
class RobotStats:
    states: int = 0
    commands: int = 0
    resent: int = 0
    cores_built: int = 0
    step_s_total: float = 0.0
    last_seen: float = field(default_factory=time.monotonic)

    def as_dict(self) -> dict:
        mean_us = 1e6 * self.step_s_total / self.commands if self.commands else None
        return {
            "states": self.states, "commands": self.commands, "resent": self.resent,
            "cores_built": self.cores_built, "step_us_mean": mean_us,
        }


class Dispatcher:
    def __init__(self, robots: set[str] | None, factory: Factory = default_factory):
        self.robots = robots  # None: every robot
        self.factory = factory
        self.drops = DropCounter()
        self.cores: dict[str, OrderedDict[tuple[str, int], CoreSlot]] = {}
        self.stats: dict[str, RobotStats] = {}

    def on_state(self, key: str, payload: Any) -> tuple[str, bytes] | None:
        """Handle one sample of ``pushlab/<robot>/state``; return ``(robot, command bytes)`` to publish."""
        t_in = time.perf_counter()
        try:
            robot, _ = keys.parse_robot_key(key)
        except ValueError:
            self.drops.add(key, "bad_key")
            return None
        if self.robots is not None and robot not in self.robots:
            return None
        try:
            msg = decode_state(payload)
        except DecodeError as exc:
            self.drops.add(key, exc.reason)
            return None
        if msg.robot != robot:
            self.drops.add(key, "wrong_robot")
            return None
        stats = self.stats.setdefault(robot, RobotStats())
        stats.states += 1
        stats.last_seen = time.monotonic()
        slot = self._slot(robot, msg.episode, msg.segment, msg.config, msg.origin, stats, key)
        if slot is None:
            return None
        seq = msg.state.seq
        if seq == slot.last_seq and slot.last_reply is not None:
            stats.resent += 1
            return robot, slot.last_reply
        if seq <= slot.last_seq:
            self.drops.add(key, "stale")
            return None
        t0 = time.perf_counter()
        try:
            cmd = slot.core.step(msg.state)  # body-frame readings: the same in every segment frame
        except Exception as exc:  # a bad state must not take the service down
            log.warning("core of %s failed at seq %s: %s", robot, seq, exc)
            self.drops.add(key, "core_error")
            return None
        t1 = time.perf_counter()
        stats.step_s_total += t1 - t0
        if not is_zero(msg.origin):
            cmd = unshift_command(cmd, msg.origin)
        reply = encode_command(robot, msg.episode, cmd, msg.segment, ctrl_us=round((t1 - t_in) * 1e6, 1))
        slot.last_seq, slot.last_reply = seq, reply
        stats.commands += 1
        return robot, reply

    def _slot(self, robot, episode, segment, config, origin, stats, key) -> CoreSlot | None:
        cores = self.cores.setdefault(robot, OrderedDict())
        ident = (episode, segment)
        slot = cores.get(ident)
        if slot is None:
            if any(e == episode and s > segment for e, s in cores):
                self.drops.add(key, "stale")  # an older segment of an episode already handed on
                return None
            try:
                core = self.factory(config)
            except Exception as exc:
                log.warning("cannot build a controller for %s %s/%s: %s", robot, episode, segment, exc)
                core = None
            slot = CoreSlot(core, list(origin))
            cores[ident] = slot
            stats.cores_built += core is not None
            while len(cores) > CORES_PER_ROBOT:
                cores.popitem(last=False)
        cores.move_to_end(ident)
        if slot.core is None:
            self.drops.add(key, "bad_config")
            return None
        return slot

    def status(self, robot: str) -> dict:
        stats = self.stats.get(robot, RobotStats())
        return {**stats.as_dict(), "cores": len(self.cores.get(robot, ())), "dropped": self.drops.as_dict()}
