"""The sim worker's Zenoh edge: publish state and telemetry, await commands, serve control verbs.

One thread runs everything from one inbox (commands, controller liveliness, queries, signals).
Per tick (running): publish ``state`` (the sensors' readings); publish ``truth`` / ``joints`` /
``zmp`` / ``bodies`` while the controller computes; await the command answering this ``seq``;
step the plant. Lockstep waits (resending the state every ``resend_s``) up to
``lockstep_timeout_s``; realtime waits until the deadline inside the control period, then holds
the previous command (a deadline miss).
What is published is in ``publish.py``, the control verbs in ``verbs.py``, the episode's own
bookkeeping (segments, the safe posture, counters) in ``run.py``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from typing import Any

import zenoh

from pushlab.sim.inputs import accept_command, declare_inputs
from pushlab.sim.lease import ControlLease
from pushlab.sim.presence import ControllerPresence
from pushlab.sim.publish import SimPublishers, sim_status
from pushlab.sim.run import EpisodeRun, RunMode
from pushlab.sim.timing import Timing
from pushlab.sim.verbs import IDLE, ControlVerbs
from pushlab.state import JointCommand
from pushlab.transport import keys
from pushlab.transport.messages import DropCounter, EndReason
from pushlab.transport.zenoh_config import ZenohOptions, build_config
from pushlab.transport.zenoh_loop import STOP, Inbox, run_service
from pushlab.vocabulary import Clock, SensorProfile

log = logging.getLogger("pushlab.sim")
FINISHED = "finished"  # status.state after an episode ended
STOPPED = "stopped"  # status.state of a worker shutting down


class SimService:
    """The sim worker of one robot on one zenoh session (``declare()``, then ``run(stop)``)."""

    def __init__(self, session: zenoh.Session, robot: str, timing: Timing | None = None,
                 bodies_hz: float = keys.BODIES_HZ, telemetry_drop: bool = False,
                 sensors: SensorProfile = SensorProfile.REALISTIC):
        self.session = session
        self.sensors = sensors  # the profile of a start request that names none
        self.telemetry_drop = telemetry_drop  # joints / zmp / bodies: drop under congestion
        self.robot = keys.check_robot_id(robot)
        self.timing = timing or Timing()
        self.bodies_hz = bodies_hz
        self.inbox = Inbox()
        self.drops = DropCounter()
        self.verbs = ControlVerbs(self)
        self.active_run: EpisodeRun | None = None  # the episode being run, if any
        self.episodes = 0
        self.controllers = ControllerPresence(self.robot)
        self.lease = ControlLease(self.controllers)
        self.stopping = False
        self._last_status = 0.0
        self.idle_state = IDLE  # what status says between episodes: idle | finished
        self._ctrl_us: float | None = None
        self.last_run_status: dict | None = None
        self.pub: SimPublishers | None = None
        self._decl: list[Any] = []

    # -- declarations -------------------------------------------------------------------------
    def declare(self) -> None:
        s, r = self.session, self.robot
        self.pub = SimPublishers(s, r, self.bodies_hz, self.telemetry_drop)
        self._decl = declare_inputs(s, r, self.inbox)
        log.info("sim %s ready", r)
        print(json.dumps({"service": keys.ROLE_SIM, "robot": r, "zid": str(s.info.zid())}), flush=True)

    def close(self) -> None:
        for d in reversed(self._decl):
            with contextlib.suppress(Exception):  # already gone with the session
                d.undeclare()
        self._decl.clear()
        if self.pub is not None:
            self.pub.close()

    # -- main loop ----------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> None:
        while not (stop.is_set() or self.stopping):
            r = self.active_run
            if r is None:
                self._pump(0.1)
            else:
                self._tick(r)
            self._maybe_status()
        if self.active_run is not None:
            self.finish(self.active_run, EndReason.INTERRUPTED)
        self.publish_status(state=STOPPED)

    def _pump(self, timeout: float, want: EpisodeRun | None = None, spin: bool | None = None) -> JointCommand | None:
        """Handle events for up to ``timeout`` s; return a command answering ``want``'s seq
        (spinning for it by default: it is due within a round trip)."""
        deadline = time.perf_counter() + timeout
        run = self.active_run
        if spin is None and want is not None:
            spin = True
        while True:
            ev = self.inbox.get(deadline - time.perf_counter(), spin=spin)
            if ev is None:
                return None
            cmd = self._handle(ev, want)
            if cmd is not None or self.stopping or self.active_run is not run:
                return cmd
            if want is not None and want.mode != RunMode.RUNNING:
                return None

    def _handle(self, ev: tuple[str, Any], want: EpisodeRun | None) -> JointCommand | None:
        kind, item = ev
        if kind == "cmd":
            return self._on_command(item, want)
        if kind == "live":  # a controller token came or went: the lease may move
            if self.controllers.on_live(item) is not None:
                self.on_lease_change(self.lease.update())
        elif kind == "query":
            self.verbs.on_query(item)
        elif kind == STOP:
            self.stopping = True
        return None

    # -- one tick -----------------------------------------------------------------------------
    def _tick(self, r: EpisodeRun) -> None:
        if r.mode == RunMode.WAITING:
            if self.lease.grant is None:
                self._pump(0.05)
                return
            r.mode = RunMode.RUNNING
            r.lease = self.lease.binding()
            r.wall_start = r.next_tick = r.plant.wall_start = time.perf_counter()
            self.publish_status()
        running = r.mode == RunMode.RUNNING
        cmd = self._exchange(r)
        if running and (r is not self.active_run or self.stopping):
            return
        if r.mode == RunMode.DEGRADED:
            cmd = r.safe_command()
        elif cmd is None:  # realtime deadline miss
            cmd = r.miss()
            if r.consecutive_misses >= self.timing.degrade_after_misses:
                self._degrade(r, "deadline misses")
        t4 = time.perf_counter()
        self._apply(r, cmd)
        r.phase_s[3] += time.perf_counter() - t4
        r.ticks += 1
        if r is not self.active_run:
            return
        if r.clock == Clock.REALTIME or r.mode == RunMode.DEGRADED:
            self._pace(r)
        if r.mode == RunMode.DEGRADED:
            self._maybe_resume(r)

    def _exchange(self, r: EpisodeRun) -> JointCommand | None:
        """Send the state and telemetry, and await the controller's command (while running)."""
        pub = self.pub
        if r.mode != RunMode.RUNNING:
            pub.telemetry(r)
            return None
        tick_start = time.perf_counter()
        self._send_state(r)
        t1 = time.perf_counter()
        pub.telemetry(r)
        t2 = time.perf_counter()
        cmd = self._await_command(r, tick_start)
        t3 = time.perf_counter()
        r.phase_s[0] += t1 - tick_start
        r.phase_s[1] += t2 - t1
        r.phase_s[2] += t3 - t2
        return cmd

    def _send_state(self, r: EpisodeRun) -> None:
        r.sent_at = time.perf_counter()
        self.pub.send_state(r, self.lease.grant)

    def _await_command(self, r: EpisodeRun, tick_start: float) -> JointCommand | None:
        tm = self.timing
        if r.clock == Clock.LOCKSTEP or r.last_cmd_segment != r.segment:
            # lockstep, or the first command of a realtime segment (the controller builds its core
            # on the first state; the realtime clock starts when that first command arrives)
            give_up = r.sent_at + tm.lockstep_timeout_s
            while True:
                now = time.perf_counter()
                if now >= give_up:
                    self._degrade(r, "no command (timeout)")
                    return None
                cmd = self._pump(min(tm.resend_s, give_up - now), want=r)
                if cmd is not None:
                    r.record_rtt(time.perf_counter(), self._ctrl_us)
                    if r.clock == Clock.REALTIME:
                        r.next_tick = time.perf_counter()
                    return r.adopt(cmd)
                if r is not self.active_run or self.stopping or r.mode != RunMode.RUNNING:
                    return None
                if time.perf_counter() < give_up:
                    r.resends += 1
                    self._send_state(r)
        deadline = tick_start + r.period * tm.deadline_fraction
        cmd = self._pump(deadline - time.perf_counter(), want=r)
        if cmd is None:
            return None
        r.record_rtt(time.perf_counter(), self._ctrl_us)
        return r.adopt(cmd)

    def _apply(self, r: EpisodeRun, cmd: JointCommand) -> None:
        self.pub.strategy_change(r, cmd)
        r.plant.step(cmd)
        self.pub.new_pushes(r)
        if (end := r.end_reason()) is not None:
            self.finish(r, end)
        elif r.mode == RunMode.DEGRADED and r.degraded_since is not None and (
            time.perf_counter() - r.degraded_since > self.timing.give_up_s
        ):
            self.finish(r, EndReason.NO_CONTROLLER)

    def _pace(self, r: EpisodeRun) -> None:
        """Sleep (handling events) until the next tick of wall time."""
        r.next_tick += r.period
        if r.next_tick < time.perf_counter() - 10 * r.period:  # far behind: do not burst to catch up
            r.next_tick = time.perf_counter()
        while r is self.active_run and not self.stopping:
            remaining = r.next_tick - time.perf_counter()
            if remaining <= 0:
                break
            self._pump(remaining, spin=False)

    # -- faults -------------------------------------------------------------------------------
    def _degrade(self, r: EpisodeRun, reason: str) -> None:
        if r.mode == RunMode.DEGRADED:
            return
        r.degrade(reason, time.perf_counter())
        log.warning("sim %s degraded: %s (holding the stand posture)", self.robot, reason)
        self.publish_status()

    def _maybe_resume(self, r: EpisodeRun) -> None:
        now = time.perf_counter()
        if self.lease.grant is None or not r.settled():
            return
        if self.controllers.new_controller or now - r.last_attempt >= self.timing.retry_s:
            self.controllers.new_controller = False
            r.last_attempt = now
            r.resume(now)
            r.lease = self.lease.binding()
            log.info("sim %s: controller back, segment %d from %s", self.robot, r.segment, r.origin)
            self.publish_status()

    def on_lease_change(self, moved: bool) -> None:
        """After the lease may have moved: a running episode whose holder changed degrades (the
        new holder takes over in a new segment, once the robot stands still)."""
        r = self.active_run
        if moved and r is not None and r.mode == RunMode.RUNNING and (why := self.lease.lost(*r.lease)):
            self._degrade(r, why)
        self.publish_status()

    def _on_command(self, sample: zenoh.Sample, want: EpisodeRun | None) -> JointCommand | None:
        msg = accept_command(sample, self.robot, self.active_run, want is not None, self.drops, self.lease.key)
        if msg is None:
            return None
        self._ctrl_us = msg.ctrl_us
        return msg.command

    # -- end and status -----------------------------------------------------------------------
    def finish(self, r: EpisodeRun, reason: EndReason) -> dict:
        """End ``r``: publish its summary (returned) and the status that follows."""
        r.close_degraded(time.perf_counter())
        if reason in (EndReason.DONE, EndReason.FELL):
            self.pub.telemetry(r)  # the final state, which no controller needs
        summary = r.summary({**r.transport_summary(self.drops, self.lease.status()), "end_reason": reason})
        self.pub.summary(summary)
        self.last_run_status = r.status()
        self.active_run = None
        self.idle_state = FINISHED
        log.info("sim %s: episode %s ended (%s)", self.robot, r.id, reason)
        self.publish_status()
        return summary

    def _maybe_status(self) -> None:
        if time.perf_counter() - self._last_status >= 1.0 / keys.STATUS_HZ:
            self.publish_status()

    def publish_status(self, state: str | None = None) -> None:
        last = self.last_run_status if self.active_run is None else None
        body = sim_status(state or self.idle_state, self.active_run, last, len(self.controllers), self.episodes,
                          self.drops, self.lease.status())
        self._last_status = time.perf_counter()
        self.pub.status_body(body)

def serve(opts: ZenohOptions, robot: str, stop: threading.Event | None = None, timing: Timing | None = None,
          bodies_hz: float = keys.BODIES_HZ, telemetry_drop: bool = False,
          sensors: SensorProfile = SensorProfile.REALISTIC) -> int:
    """Run the sim worker of ``robot`` until ``stop`` is set (default: until SIGTERM / SIGINT)."""
    run_service(build_config(opts),
                lambda session: SimService(session, robot, timing, bodies_hz, telemetry_drop, sensors), stop)
    log.info("sim %s stopped", robot)
    return 0
