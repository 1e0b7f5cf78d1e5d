"""The controller service's logic without Zenoh: sealed sensor readings in, sealed commands out.

A state is read only when it is sealed with the key of the control lease this controller holds
for its robot (``leases``; ``pushlab.transport.auth``): an oversized or unsealed state (forged,
another episode's, a robot whose lease it does not hold) is dropped and counted before any JSON
is parsed or any core is built, and the robot is noted in ``want_lease`` (the service asks the
sim for the lease again). One controller core per (robot, episode, segment), built by
``factory(config_dict)``; a few recent ones per robot are kept. A repeated state (same seq) gets
the cached command again without stepping the core, so a sim that resends after a timeout stays
deterministic.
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
from pushlab.transport.auth import seal, unseal
from pushlab.transport.codec import as_bytes
from pushlab.transport.limits import too_large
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


def with_strategies(factory: Factory, strategies: str) -> Factory:
    """``factory`` building every core with the strategy set ``strategies``, whatever the episode's
    config says (``pushlab serve controller --strategies``: e.g. a deliberately weaker controller)."""

    def build(config: dict) -> Any:
        return factory({**config, "strategies": strategies})

    return build


@dataclass
class CoreSlot:
    core: Any  # None when building it failed
    origin: list[float]
    last_seq: int = -1
    last_reply: bytes | None = None  # the command's JSON, unsealed


@dataclass
class HeldLease:
    """The control lease of one robot this controller holds: its epoch and key."""

    epoch: int
    key: bytes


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
    def __init__(self, robots: set[str] | None, factory: Factory = default_factory, instance: str = "local"):
        self.robots = robots  # None: every robot
        self.factory = factory
        self.instance = instance
        self.leases: dict[str, HeldLease] = {}
        self.want_lease: set[str] = set()  # robots whose states this controller could not read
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
        if too_large(payload):
            self.drops.add(key, "too_large")
            return None
        lease = self.leases.get(robot)
        body = unseal(None if lease is None else lease.key, as_bytes(payload))
        if body is None:
            self.drops.add(key, "no_lease" if lease is None else "bad_mac")
            self.want_lease.add(robot)
            return None
        try:
            msg = decode_state(body)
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
            return robot, seal(lease.key, slot.last_reply)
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
        reply = encode_command(robot, msg.episode, cmd, msg.segment, ctrl_us=round((t1 - t_in) * 1e6, 1),
                               lease=lease.epoch, instance=self.instance)
        slot.last_seq, slot.last_reply = seq, reply
        stats.commands += 1
        return robot, seal(lease.key, reply)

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
        lease = self.leases.get(robot)
        return {**stats.as_dict(), "cores": len(self.cores.get(robot, ())), "dropped": self.drops.as_dict(),
                "lease": None if lease is None else {"epoch": lease.epoch}}
