"""The controller service's Zenoh edge: subscribe to the sensor readings (``state``; never to
``truth``, the plant's ground truth), publish commands and status."""

from __future__ import annotations

import json
import logging
import threading
import time
import uuid

import zenoh

from pushlab.controller.dispatch import Dispatcher, Factory, default_factory
from pushlab.transport import keys
from pushlab.transport.messages import ENCODING, encode
from pushlab.transport.zenoh_config import ZenohOptions, build_config
from pushlab.transport.zenoh_loop import STOP, Inbox, run_service

log = logging.getLogger("pushlab.controller")
JSON = zenoh.Encoding(ENCODING)
STATE_QUEUE = 4096
ACTIVE_S = 5.0  # a robot counts as served while its states arrived this recently


class ControllerService:
    """Serves ``robots`` (``None``: every robot on the network) from one zenoh session."""

    def __init__(self, session: zenoh.Session, robots: list[str] | None, factory: Factory = default_factory):
        self.session = session
        self.instance = uuid.uuid4().hex[:12]
        self.robots = None if robots is None else {keys.check_robot_id(r) for r in robots}
        self.dispatch = Dispatcher(self.robots, factory)
        self.inbox = Inbox()
        self._pubs: dict[tuple[str, str], zenoh.Publisher] = {}
        self._subs = []
        self._tokens = []
        self._last_status = 0.0

    def _pub(self, robot: str, stream: str) -> zenoh.Publisher:
        pub = self._pubs.get((robot, stream))
        if pub is None:
            pub = self.session.declare_publisher(
                keys.robot_key(robot, stream), encoding=JSON,
                congestion_control=zenoh.CongestionControl.BLOCK, express=stream == keys.COMMAND,
            )
            self._pubs[(robot, stream)] = pub
        return pub

    def declare(self) -> None:
        selectors = [keys.state_key("*")] if self.robots is None else [keys.state_key(r) for r in self.robots]
        self._subs = [self.session.declare_subscriber(k, zenoh.handlers.FifoChannel(STATE_QUEUE)) for k in selectors]
        for sub in self._subs:
            self.inbox.poll("state", sub)
        for robot in sorted(self.robots) if self.robots else []:
            self._pub(robot, keys.COMMAND)
        live = self.session.liveliness()
        targets = [None] if self.robots is None else sorted(self.robots)
        # Subscribers are declared before the tokens: a sim that sees a token can rely on them.
        self._tokens = [live.declare_token(keys.controller_live_key(self.instance, r)) for r in targets]
        log.info("controller %s serving %s", self.instance, "every robot" if self.robots is None else targets)
        print(json.dumps({"service": "controller", "instance": self.instance,
                          "robots": None if self.robots is None else targets}), flush=True)

    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            ev = self.inbox.get(0.1)
            if ev is not None:
                kind, item = ev
                if kind == STOP:
                    break
                if kind == "state":
                    self._on_state(item)
            now = time.monotonic()
            if now - self._last_status >= 1.0 / keys.STATUS_HZ:
                self._last_status = now
                self._publish_status(now)

    def _on_state(self, sample: zenoh.Sample) -> None:
        out = self.dispatch.on_state(str(sample.key_expr), sample.payload)
        if out is not None:
            robot, payload = out
            self._pub(robot, keys.COMMAND).put(payload)

    def _publish_status(self, now: float) -> None:
        for robot, stats in list(self.dispatch.stats.items()):
            if now - stats.last_seen > ACTIVE_S:
                continue
            body = {"role": keys.ROLE_CONTROLLER, "instance": self.instance, "health": "ok",
                    **self.dispatch.status(robot)}
            self._pub(robot, keys.STATUS).put(encode("status", body, robot))

    def close(self) -> None:
        for t in self._tokens:
            t.undeclare()
        for s in self._subs:
            s.undeclare()
        for p in self._pubs.values():
            p.undeclare()


def serve(opts: ZenohOptions, robots: list[str] | None, stop: threading.Event | None = None,
          factory: Factory = default_factory) -> int:
    """Serve ``robots`` (None: all) until ``stop`` is set (default: until SIGTERM / SIGINT)."""
    run_service(build_config(opts), lambda session: ControllerService(session, robots, factory), stop)
    log.info("controller stopped")
    return 0
