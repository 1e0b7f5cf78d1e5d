"""The router: a zenoh session in mode ``router`` that routes between client sessions."""

from __future__ import annotations

import json
import logging
import threading

import zenoh

from pushlab.transport import keys
from pushlab.transport.zenoh_config import ZenohOptions, build_config

log = logging.getLogger("pushlab.router")


def serve(opts: ZenohOptions, stop: threading.Event) -> int:
    """Route until ``stop`` is set; declares the liveliness token ``pushlab/@live/router/<zid>``."""
    opts.mode = "router"
    conf = build_config(opts)
    with zenoh.open(conf) as session:
        zid = str(session.info.zid())
        token = session.liveliness().declare_token(keys.live_key(keys.ROLE_ROUTER, zid))
        endpoints = json.loads(conf.get_json("listen/endpoints"))
        log.info("router %s listening on %s", zid, endpoints)
        print(json.dumps({"service": "router", "zid": zid, "listen": endpoints}), flush=True)
        while not stop.wait(0.2):
            pass
        token.undeclare()
    log.info("router %s stopped", zid)
    return 0
