"""``pushlab serve router [--listen ENDPOINT]``."""

from __future__ import annotations

import argparse

from pushlab.transport.scheduling import add_scheduling_args, apply_from_args
from pushlab.transport.zenoh_config import add_zenoh_args, loopback_endpoint

DEFAULT_PORT = 7447


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = serve_sub.add_parser("router", help="run a Zenoh router (mode router) in Python")
    add_zenoh_args(p, default_mode="router")
    add_scheduling_args(p)
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    import logging

    from pushlab.router.service import serve
    from pushlab.transport.zenoh_config import ZenohOptions
    from pushlab.transport.zenoh_loop import stop_on_signals

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    apply_from_args(args, "router")  # before the session opens: its threads inherit it
    opts = ZenohOptions.from_args(args)
    if not opts.listen and not opts.config:
        opts.listen = [loopback_endpoint(DEFAULT_PORT)]
    return serve(opts, stop_on_signals())
