"""One set of Zenoh endpoint options for every pushlab service (as the zenoh-python examples do).

``--config FILE`` (or ``ZENOH_CONFIG``) is read first; ``--mode``, ``--listen`` and ``--connect``
override it. Multicast scouting is off unless ``--multicast-scouting`` is given, and with no
endpoints at all a service opens no listener on a public interface: defaults are loopback only.
Links take messages up to ``limits.ZENOH_MAX_MESSAGE_BYTES`` unless the config file sets its own
``transport/link/rx/max_message_size``.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
from collections.abc import Sequence
from dataclasses import dataclass, field

from pushlab.transport.limits import ZENOH_MAX_MESSAGE_BYTES

MODES = ("peer", "client", "router")
LOOPBACK = "127.0.0.1"
_MAX_MESSAGE = "transport/link/rx/max_message_size"
ZENOH_DEFAULT_MAX_MESSAGE = 1 << 30  # zenoh 1.x's own default (1 GiB)


@dataclass
class ZenohOptions:
    mode: str | None = None
    listen: list[str] = field(default_factory=list)
    connect: list[str] = field(default_factory=list)
    config: str | None = None
    multicast_scouting: bool = False

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ZenohOptions:
        return cls(
            mode=getattr(args, "mode", None),
            listen=list(getattr(args, "listen", None) or []),
            connect=list(getattr(args, "connect", None) or []),
            config=getattr(args, "config", None),
            multicast_scouting=bool(getattr(args, "multicast_scouting", False)),
        )

    def to_argv(self) -> list[str]:
        """The same options as command-line arguments (to start a child service)."""
        argv: list[str] = []
        if self.mode:
            argv += ["--mode", self.mode]
        for e in self.listen:
            argv += ["--listen", e]
        for e in self.connect:
            argv += ["--connect", e]
        if self.config:
            argv += ["--config", self.config]
        if self.multicast_scouting:
            argv.append("--multicast-scouting")
        return argv


def add_zenoh_args(parser: argparse.ArgumentParser, default_mode: str | None = None) -> None:
    """Add ``--mode --listen --connect --config --multicast-scouting`` to a service's parser."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--mode", choices=MODES, default=default_mode, help="zenoh session mode")
    g.add_argument("--listen", action="append", metavar="ENDPOINT", help="e.g. tcp/127.0.0.1:7447")
    g.add_argument("--connect", action="append", metavar="ENDPOINT", help="e.g. tcp/127.0.0.1:7447")
    g.add_argument("--config", metavar="FILE", help="zenoh JSON5 config (default: $ZENOH_CONFIG)")
    g.add_argument(
        "--multicast-scouting", action="store_true", help="enable multicast scouting (off by default)"
    )


def robot_id(text: str) -> str:
    """argparse type for ``--robot``: a valid robot id (one key chunk)."""
    from pushlab.transport.keys import check_robot_id

    try:
        return check_robot_id(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_config(opts: ZenohOptions | None = None, env: dict[str, str] | None = None):
    """A ``zenoh.Config`` from the options; multicast scouting off unless asked for."""
    import zenoh

    opts = opts or ZenohOptions()
    env = os.environ if env is None else env
    path = opts.config or env.get("ZENOH_CONFIG")
    conf = zenoh.Config.from_file(path) if path else zenoh.Config()
    if opts.mode:
        conf.insert_json5("mode", json.dumps(opts.mode))
    if opts.listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(opts.listen)))
    elif not path:
        # zenoh's router default listens on tcp/[::]:7447; a peer default listens on every
        # interface. Without explicit endpoints, listen on loopback only.
        conf.insert_json5("listen/endpoints", json.dumps([f"tcp/{LOOPBACK}:0"]))
    if opts.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(opts.connect)))
    if json.loads(conf.get_json(_MAX_MESSAGE)) == ZENOH_DEFAULT_MAX_MESSAGE:  # a config file's own limit stays
        conf.insert_json5(_MAX_MESSAGE, str(ZENOH_MAX_MESSAGE_BYTES))
    conf.insert_json5("scouting/multicast/enabled", "true" if opts.multicast_scouting else "false")
    if not opts.multicast_scouting:
        conf.insert_json5("scouting/gossip/enabled", "true")  # peers learn each other via links
    return conf


def loopback_endpoint(port: int) -> str:
    return f"tcp/{LOOPBACK}:{int(port)}"


def free_port() -> int:
    """A currently free TCP port on 127.0.0.1 (for tests and local stacks)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return int(s.getsockname()[1])


def check_loopback(endpoints: Sequence[str]) -> None:
    """Raise if an endpoint is not on 127.0.0.1 (used by the local stack and tests)."""
    for e in endpoints:
        if not e.startswith(f"tcp/{LOOPBACK}:"):
            raise ValueError(f"not a loopback endpoint: {e!r}")
