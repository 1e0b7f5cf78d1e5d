"""What the sim worker listens to: commands, control and lease queries, controllers' liveliness;
and which command answers the tick it waits for."""

from __future__ import annotations

from typing import Any

import zenoh

from pushlab.sim.run import EpisodeRun, RunMode
from pushlab.transport import keys
from pushlab.transport.auth import unseal
from pushlab.transport.codec import as_bytes
from pushlab.transport.limits import HOT_QUEUE, too_large
from pushlab.transport.messages import CommandMsg, DecodeError, DropCounter, decode_command
from pushlab.transport.zenoh_loop import Inbox


def declare_inputs(session: zenoh.Session, robot: str, inbox: Inbox) -> list[Any]:
    """Subscribers and queryables feeding ``inbox`` (``cmd``, ``query``, ``live``), then the
    sim's liveliness token (declared last: a client that sees it can rely on the rest).

    Commands arrive in a ring of ``HOT_QUEUE`` samples: a flood drops its oldest samples instead
    of blocking Zenoh's reader or growing the sim (a lost command is answered again on resend)."""
    commands = session.declare_subscriber(keys.command_key(robot), zenoh.handlers.RingChannel(HOT_QUEUE))
    inbox.poll("cmd", commands)
    return [
        commands,
        session.declare_queryable(keys.control_key(robot, "*"), inbox.handler("query")),
        session.declare_queryable(keys.model_key(robot), inbox.handler("query")),
        session.declare_queryable(keys.lease_key(robot), inbox.handler("query")),
        session.liveliness().declare_subscriber(keys.controller_live_selector(), inbox.handler("live"),
                                                history=True),
        session.liveliness().declare_token(keys.sim_live_key(robot)),
    ]


def accept_command(sample: zenoh.Sample, robot: str, r: EpisodeRun | None, waiting: bool,
                   drops: DropCounter, lease_key: bytes | None) -> CommandMsg | None:
    """The command in ``sample`` if it is sealed by the lease holder and answers the state ``r``
    waits for (``waiting``); an oversized, unsealed, bad, foreign or stale one is counted in
    ``drops`` (before any JSON is read when it is oversized or unsealed), a late one in
    ``r.late_commands``."""
    key = str(sample.key_expr)
    if too_large(sample.payload):
        drops.add(key, "too_large")
        return None
    body = unseal(lease_key, as_bytes(sample.payload))
    if body is None:
        drops.add(key, "no_lease" if lease_key is None else "bad_mac")
        return None
    try:
        msg = decode_command(body)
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
