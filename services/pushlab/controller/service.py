"""The controller service's Zenoh edge: subscribe to the sensor readings (``state``; never to
``truth``, the plant's ground truth), hold the robots' control leases, publish commands and status.

Leases: the controller learns its robots from the sims' liveliness tokens and asks each sim for
its lease (``pushlab/<robot>/lease``, a ``get`` whose reply only this controller receives),
proving its instance id with its secret (``pushlab.transport.auth``). The reply names the holder
and, to the holder only, the lease's key. A state it cannot unseal makes it ask again (at most
every ``LEASE_RETRY_S`` per robot), and it asks every ``LEASE_POLL_S`` for a present sim whose
lease it lacks, so a lease granted later (a hand-over) is picked up.
"""

from __future__ import annotations

import json
import logging
import threading
import time

import zenoh

from pushlab.controller.dispatch import Dispatcher, Factory, HeldLease, default_factory
from pushlab.transport import auth, keys
from pushlab.transport.codec import dumps, loads
from pushlab.transport.limits import HOT_QUEUE, too_large
from pushlab.transport.messages import ENCODING, encode
from pushlab.transport.zenoh_config import ZenohOptions, build_config
from pushlab.transport.zenoh_loop import STOP, Inbox, run_service

log = logging.getLogger("pushlab.controller")
JSON = zenoh.Encoding(ENCODING)
ACTIVE_S = 5.0  # a robot counts as served while its states arrived this recently
LEASE_RETRY_S = 0.2  # ask a robot's sim for its lease at most this often
LEASE_TIMEOUT_S = 2.0
LEASE_POLL_S = 1.0  # ask again this often for the lease of a present sim (e.g. while standing by)
MAX_ROBOTS = 256  # sims tracked (a flood of fake sim tokens cannot grow the controller)


class ControllerService:
    """Serves ``robots`` (``None``: every robot on the network) from one zenoh session."""

    def __init__(self, session: zenoh.Session, robots: list[str] | None, factory: Factory = default_factory):
        self.session = session
        self.instance, self._secret = auth.new_identity()
        self.robots = None if robots is None else {keys.check_robot_id(r) for r in robots}
        self.dispatch = Dispatcher(self.robots, factory, self.instance)
        self.inbox = Inbox()
        self.sims: set[str] = set()  # robots whose sim token is present
        self._asked: dict[str, float] = {}  # robot -> when its lease was last asked for
        self._polled = 0.0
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
        self._subs = [self.session.declare_subscriber(k, zenoh.handlers.RingChannel(HOT_QUEUE)) for k in selectors]
        for sub in self._subs:
            self.inbox.poll("state", sub)
        for robot in sorted(self.robots) if self.robots else []:
            self._pub(robot, keys.COMMAND)
        live = self.session.liveliness()
        self._subs.append(live.declare_subscriber(keys.sim_live_selector(), self.inbox.handler("sim"), history=True))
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
                elif kind == "sim":
                    self._on_sim(item)
                elif kind == "lease":
                    self._on_lease(*item)
            self._ask_leases()
            now = time.monotonic()
            if now - self._last_status >= 1.0 / keys.STATUS_HZ:
                self._last_status = now
                self._publish_status(now)

    def _on_state(self, sample: zenoh.Sample) -> None:
        out = self.dispatch.on_state(str(sample.key_expr), sample.payload)
        if out is not None:
            robot, payload = out
            self._pub(robot, keys.COMMAND).put(payload)

    # -- leases -------------------------------------------------------------------------------
    def _serves(self, robot: str) -> bool:
        return self.robots is None or robot in self.robots

    def _on_sim(self, sample: zenoh.Sample) -> None:
        try:
            robot = keys.parse_sim_live_key(str(sample.key_expr))
        except ValueError:
            return
        if not self._serves(robot):
            return
        if sample.kind == zenoh.SampleKind.PUT:
            if len(self.sims) < MAX_ROBOTS:
                self.sims.add(robot)
                self.dispatch.want_lease.add(robot)
        else:
            self.sims.discard(robot)
            self.dispatch.leases.pop(robot, None)
            self._asked.pop(robot, None)

    def _ask_leases(self) -> None:
        want = self.dispatch.want_lease
        now = time.monotonic()
        if now - self._polled >= LEASE_POLL_S:  # a present sim whose lease this controller lacks
            self._polled = now
            want.update(r for r in self.sims if r not in self.dispatch.leases)
        if not want:
            return
        for robot in list(want):
            if robot not in self.sims:
                want.discard(robot)  # no such sim (yet): its token's arrival asks
                continue
            if now - self._asked.get(robot, -1e9) < LEASE_RETRY_S:
                continue
            want.discard(robot)
            self._asked[robot] = now
            self.request_lease(robot)

    def request_lease(self, robot: str, op: str = "acquire", to: str | None = None) -> None:
        """Ask the sim of ``robot`` for its lease (or give it away); the reply comes to the inbox."""
        body = {"instance": self.instance, "secret": self._secret, "op": op, **({"to": to} if to else {})}
        put = self.inbox.put

        def on_reply(rep: zenoh.Reply) -> None:
            put("lease", (robot, rep))

        self.session.get(keys.lease_key(robot), on_reply, payload=dumps(body), encoding=JSON,
                         timeout=LEASE_TIMEOUT_S)

    def _on_lease(self, robot: str, rep: zenoh.Reply) -> None:
        ok = rep.ok
        if ok is None or too_large(ok.payload):
            return
        try:
            body = loads(ok.payload)
            holder = body.get("holder") is True and body.get("holder_instance") == self.instance
            held = HeldLease(int(body["lease"]), bytes.fromhex(body["key"])) if holder else None
        except (ValueError, TypeError, KeyError, AttributeError):
            self.dispatch.drops.add(keys.lease_key(robot), "bad_reply")
            return
        if held is None:
            self.dispatch.leases.pop(robot, None)
            return
        if self.dispatch.leases.get(robot) != held:
            log.info("controller %s holds the lease of %s (epoch %d)", self.instance, robot, held.epoch)
        self.dispatch.leases[robot] = held

    # -- status -------------------------------------------------------------------------------
    def _publish_status(self, now: float) -> None:
        """The status of each robot served lately or whose sim is present (so the drops of a robot
        whose states this controller cannot read, e.g. it stands by without the lease, show too)."""
        active = {r for r, st in self.dispatch.stats.items() if now - st.last_seen <= ACTIVE_S}
        for robot in sorted(active | self.sims):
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
