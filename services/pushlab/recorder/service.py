"""The recorder's Zenoh edge: ``FifoChannel`` subscribers under ``pushlab/**``, drained by one loop.

Zenoh's threads only enqueue samples (the channels' capacity is large, so the sim is never held
back by a full queue); this loop takes them in batches with ``try_recv`` and hands them to
:class:`~pushlab.recorder.core.RecorderCore`, and between batches does the periodic work
(timed flushes, closing finished recordings). Model descriptions are fetched with ``get`` on
``pushlab/<robot>/model`` from this loop, never from a callback.

Subscriptions (``--subscribe``): ``logged`` (default) declares ``pushlab/*/<stream>`` for each
stream the recorder logs, so the control loop's own state and command messages (half of all
samples) never travel to it; ``all`` is one subscriber on ``pushlab/**``. Within one channel
samples keep their order; across channels the loop drains tick streams first and the episode
summary last, and a recording stays open ``linger_s`` after its summary, so nothing is lost to
the interleaving.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from pathlib import Path

import zenoh

from pushlab.recorder import model as robot_model
from pushlab.recorder.core import LOGGED, Closed, RecorderCore
from pushlab.transport import keys
from pushlab.transport.messages import loads
from pushlab.transport.zenoh_config import LOOPBACK, ZenohOptions, build_config

log = logging.getLogger("pushlab.recorder")
ROLE = keys.ROLE_RECORDER
SUBSCRIPTION = f"{keys.PREFIX}/**"
SUBSCRIBE_MODES = ("logged", "all")
CHANNEL_CAPACITY = 1 << 18  # samples per channel; a full channel would push back on the publishers
BATCH = 4096  # samples handled between two looks at the clock
IDLE_SLEEP_S = 0.02  # wake 50 times a second: fewer, larger batches (measured: -25 % CPU vs 2 ms)
MODEL_TIMEOUT_S = 2.0


def fetch_model(session: zenoh.Session, robot: str) -> robot_model.RobotModel:
    """The robot's shapes from its sim's ``model`` queryable (the shipped model if none answers)."""
    try:
        for reply in session.get(keys.model_key(robot), timeout=MODEL_TIMEOUT_S):
            if reply.ok is not None:
                return robot_model.from_reply(loads(reply.ok.payload))
    except (ValueError, zenoh.ZError) as exc:
        log.warning("recorder: model of %s unusable (%s); using the shipped model", robot, exc)
    log.warning("recorder: no model reply from %s; using the shipped model", robot)
    return robot_model.shipped()


def subscription_keys(mode: str) -> list[str]:
    """Key expressions to subscribe to: one per logged stream (tick streams first), or ``pushlab/**``."""
    if mode == "all":
        return [SUBSCRIPTION]
    if mode != "logged":
        raise ValueError(f"unknown subscribe mode {mode!r}; one of {SUBSCRIBE_MODES}")
    return [f"{keys.PREFIX}/*/{stream}" for stream in LOGGED]


def grpc_hub(port: int):
    """A gRPC server on 127.0.0.1 that every episode's recording also streams to (live viewing)."""
    import rerun as rr

    hub = rr.RecordingStream("pushlab", recording_id="pushlab-recorder-hub")
    sink = rr.GrpcServerSink(LOOPBACK, port)
    hub.set_sinks(sink)
    return hub, sink.uri


def serve(opts: ZenohOptions, out: Path, stop: threading.Event, grpc_port: int | None = None,
          linger_s: float = 3.0, flush_rows: int = 2000, subscribe: str = "logged") -> int:
    hub, url = grpc_hub(grpc_port) if grpc_port else (None, None)

    def on_closed(c: Closed) -> None:
        print(json.dumps({"event": "recording", **c.to_dict()}), flush=True)

    with zenoh.open(build_config(opts)) as session:
        core = RecorderCore(out, models=lambda robot: fetch_model(session, robot), flush_rows=flush_rows,
                            linger_s=linger_s, grpc_url=url, on_closed=on_closed)
        exprs = subscription_keys(subscribe)
        subs = [session.declare_subscriber(k, zenoh.handlers.FifoChannel(CHANNEL_CAPACITY)) for k in exprs]
        zid = str(session.info.zid())
        token = session.liveliness().declare_token(keys.live_key(ROLE, zid))
        ready = {"service": ROLE, "zid": zid, "out": str(out), "subscriptions": exprs, "grpc": url}
        print(json.dumps(ready), flush=True)
        log.info("recorder %s writing %s", zid, out)
        try:
            run_loop(subs, core, stop)
        finally:
            drain(subs, core)
            core.close_all()
            token.undeclare()
            for sub in subs:
                sub.undeclare()
        print(json.dumps({"event": "stopped", **core.stats()}), flush=True)
    del hub
    return 0


def _take(sub, handle, limit: int) -> int:
    recv = sub.try_recv
    n = 0
    while n < limit:
        s = recv()
        if s is None:
            break
        handle(str(s.key_expr), s.payload)
        n += 1
    return n


def run_loop(subs: list, core: RecorderCore, stop: threading.Event) -> None:
    """Handle samples until ``stop`` is set (each channel in turn, up to ``BATCH`` at a time)."""
    handle = core.handle
    while not stop.is_set():
        n = sum(_take(sub, handle, BATCH) for sub in subs)
        core.poll()
        if n == 0:
            time.sleep(IDLE_SLEEP_S)


def drain(subs: list, core: RecorderCore) -> int:
    """Handle what is still queued (after a stop), so nothing received is lost."""
    total = 0
    while n := sum(_take(sub, core.handle, BATCH) for sub in subs):
        total += n
    return total
