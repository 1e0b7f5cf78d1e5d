"""What the sim worker listens to: commands, control queries, controllers' liveliness; and which
command answers the tick it waits for."""

from __future__ import annotations

from typing import Any

import zenoh

from pushlab.sim.run import EpisodeRun, RunMode
from pushlab.transport import keys
from pushlab.transport.messages import CommandMsg, DecodeError, DropCounter, decode_command
from pushlab.transport.zenoh_loop import Inbox

COMMAND_QUEUE = 4096


def declare_inputs(session: zenoh.Session, robot: str, inbox: Inbox) -> list[Any]:
    """Subscribers and queryables feeding ``inbox`` (``cmd``, ``query``, ``live``), then the
    sim's liveliness token (declared last: a client that sees it can rely on the rest)."""
    commands = session.declare_subscriber(keys.command_key(robot), zenoh.handlers.FifoChannel(COMMAND_QUEUE))
    inbox.poll("cmd", commands)
    return [
        commands,
        session.declare_queryable(keys.control_key(robot, "*"), inbox.handler("query")),
        session.declare_queryable(keys.model_key(robot), inbox.handler("query")),
        session.liveliness().declare_subscriber(keys.controller_live_selector(), inbox.handler("live"),
                                                history=True),
        session.liveliness().declare_token(keys.sim_live_key(robot)),
    ]


def accept_command(sample: zenoh.Sample, robot: str, r: EpisodeRun | None, waiting: bool,
                   drops: DropCounter) -> CommandMsg | None:
    """The command in ``sample`` if it answers the state ``r`` waits for (``waiting``); a bad,
    foreign or stale one is counted in ``drops``, a late one in ``r.late_commands``."""
    key = str(sample.key_expr)
    try:
        msg = decode_command(sample.payload)
    except DecodeError as exc:
        drops.add(key, exc.reason)
        return None
    if msg.robot != robot:
        drops.add(key, "wrong_robot")
        return None
    if r is None or msg.episode != r.id or msg.segment != r.segment:
        drops.add(key, "stale")
        return None
    if not waiting or r.mode != RunMode.RUNNING or msg.command.seq != r.state.seq:
        r.late_commands += 1
        return None
    return msg
