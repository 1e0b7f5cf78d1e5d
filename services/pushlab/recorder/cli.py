"""``pushlab serve recorder --out DIR [--serve-grpc [PORT]] [--subscribe logged|all]``."""

from __future__ import annotations

import argparse

from pushlab.transport.zenoh_config import add_zenoh_args

DEFAULT_OUT = "recordings"
DEFAULT_GRPC_PORT = 9876


def register(sub, serve_sub) -> None:  # noqa: ARG001
    p = serve_sub.add_parser("recorder", help="record pushlab/** into one Rerun .rrd per episode")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"recordings folder (default {DEFAULT_OUT})")
    p.add_argument("--serve-grpc", nargs="?", type=int, const=DEFAULT_GRPC_PORT, default=None, metavar="PORT",
                   help=f"also stream live to a viewer: gRPC server on 127.0.0.1:PORT (default {DEFAULT_GRPC_PORT}); "
                        "open with `rerun rerun+http://127.0.0.1:PORT/proxy`")
    p.add_argument("--linger", type=float, default=3.0, metavar="S",
                   help="keep a recording open this long after its episode ends, for predictions (default 3)")
    p.add_argument("--flush-rows", type=int, default=2000, metavar="N",
                   help="send buffered columns after this many messages (default 2000; also every 0.5 s)")
    p.add_argument("--subscribe", choices=("logged", "all"), default="logged",
                   help="logged: pushlab/*/<stream> for each stream it records (default; keeps state and "
                        "command off its link); all: one subscriber on pushlab/**")
    add_zenoh_args(p)
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    import logging
    from pathlib import Path

    from pushlab.recorder.service import serve
    from pushlab.transport.zenoh_config import ZenohOptions
    from pushlab.transport.zenoh_loop import stop_on_signals

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    return serve(ZenohOptions.from_args(args), Path(args.out), stop_on_signals(), args.serve_grpc,
                 args.linger, args.flush_rows, args.subscribe)
