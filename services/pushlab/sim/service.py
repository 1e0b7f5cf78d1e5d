"""The sim worker's Zenoh edge: publish state and telemetry, await commands, serve control verbs.

One thread runs everything from one inbox (commands, controller liveliness, queries, signals).
Per tick (running): publish ``state``; publish ``joints`` / ``zmp`` / ``bodies`` while the
controller computes; await the command answering this ``seq``; step the plant. Lockstep waits
(resending the state every ``resend_s``) up to ``lockstep_timeout_s``; realtime waits until the
deadline inside the control period, then holds the previous command (a deadline miss).
"""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from typing import Any

import zenoh

from pushlab.robot import JOINT_NAMES, model_xml_path
from pushlab.sim.run import Run, Timing
from pushlab.state import JointCommand
from pushlab.transport import keys
from pushlab.transport.messages import (
    ENCODING,
    DecodeError,
    DropCounter,
    PushRequest,
    RequestError,
    StartRequest,
    decode_command,
    encode,
    encode_state,
    error_body,
    joints_body,
    parse_request,
    reply,
    zmp_body,
)
from pushlab.transport.zenoh_config import ZenohOptions, build_config
from pushlab.transport.zenoh_loop import STOP, Inbox, run_service

log = logging.getLogger("pushlab.sim")
JSON = zenoh.Encoding(ENCODING)
BLOCK = zenoh.CongestionControl.BLOCK
COMMAND_QUEUE = 4096
DROP = zenoh.CongestionControl.DROP


class SimService:
    """The sim worker of one robot on one zenoh session (``declare()``, then ``run(stop)``)."""

    def __init__(self, session: zenoh.Session, robot: str, timing: Timing | None = None,
                 bodies_hz: float = keys.BODIES_HZ, telemetry_drop: bool = False):
        self.session = session
        self.telemetry_drop = telemetry_drop  # joints / zmp / bodies: drop under congestion
        self.robot = keys.check_robot_id(robot)
        self.timing = timing or Timing()
        self.bodies_hz = bodies_hz
        self.inbox = Inbox()
        self.drops = DropCounter()
        self.run_: Run | None = None
        self.last_summary: dict | None = None
        self.episodes = 0
        self.controllers: set[str] = set()
        self.new_controller = False
        self.stopping = False
        self._last_status = 0.0
        self.idle_state = "idle"  # what status says between episodes: idle | finished
        self._ctrl_us: float | None = None
        self._last_run_status: dict | None = None
        self._decl: list[Any] = []

    # -- declarations -------------------------------------------------------------------------
    def declare(self) -> None:
        s, r = self.session, self.robot

        def pub(stream: str, cc=BLOCK, express: bool = False) -> zenoh.Publisher:
            p = s.declare_publisher(keys.robot_key(r, stream), encoding=JSON, congestion_control=cc,
                                    express=express)
            self._decl.append(p)
            return p

        self.p_state = pub(keys.STATE, express=True)
        tele = DROP if self.telemetry_drop else BLOCK
        self.p_joints = pub(keys.JOINTS, tele)
        self.p_zmp = pub(keys.ZMP, tele)
        self.p_bodies = pub(keys.BODIES, tele)
        self.p_push = pub(keys.PUSH)
        self.p_strategy = pub(keys.STRATEGY)
        self.p_episode = pub(keys.EPISODE)
        self.p_status = pub(keys.STATUS)
        ib = self.inbox
        commands = s.declare_subscriber(keys.command_key(r), zenoh.handlers.FifoChannel(COMMAND_QUEUE))
        ib.poll("cmd", commands)
        self._decl += [
            commands,
            s.declare_queryable(keys.control_key(r, "*"), ib.handler("query")),
            s.declare_queryable(keys.model_key(r), ib.handler("query")),
            s.liveliness().declare_subscriber(keys.controller_live_selector(), ib.handler("live"),
                                              history=True),
        ]
        self._decl.append(s.liveliness().declare_token(keys.sim_live_key(r)))
        log.info("sim %s ready", r)
        print(json.dumps({"service": "sim", "robot": r, "zid": str(s.info.zid())}), flush=True)

    def close(self) -> None:
        for d in reversed(self._decl):
            with contextlib.suppress(Exception):  # already gone with the session
                d.undeclare()
        self._decl.clear()

    # -- main loop ----------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> None:
        while not (stop.is_set() or self.stopping):
            r = self.run_
            if r is None:
                self._pump(0.1)
            else:
                self._tick(r)
            self._maybe_status()
        if self.run_ is not None:
            self._finish(self.run_, "interrupted")
        self._publish_status(state="stopped")

    def _pump(self, timeout: float, want: Run | None = None, spin: bool | None = None) -> JointCommand | None:
        """Handle events for up to ``timeout`` s; return a command answering ``want``'s seq
        (spinning for it by default: it is due within a round trip)."""
        deadline = time.perf_counter() + timeout
        run = self.run_
        if spin is None and want is not None:
            spin = True
        while True:
            ev = self.inbox.get(deadline - time.perf_counter(), spin=spin)
            if ev is None:
                return None
            cmd = self._handle(ev, want)
            if cmd is not None or self.stopping or self.run_ is not run:
                return cmd
            if want is not None and want.mode != "running":
                return None

    def _handle(self, ev: tuple[str, Any], want: Run | None) -> JointCommand | None:
        kind, item = ev
        if kind == "cmd":
            return self._on_command(item, want)
        if kind == "live":
            self._on_live(item)
        elif kind == "query":
            self._on_query(item)
        elif kind == STOP:
            self.stopping = True
        return None

    # -- one tick -----------------------------------------------------------------------------
    def _tick(self, r: Run) -> None:
        if r.mode == "waiting":
            if not self.controllers:
                self._pump(0.05)
                return
            r.mode = "running"
            r.wall_start = r.next_tick = r.plant.wall_start = time.perf_counter()
            self._publish_status()
        tick_start = time.perf_counter()
        cmd: JointCommand | None = None
        if r.mode == "running":
            self._send_state(r)
            t1 = time.perf_counter()
            self._publish_telemetry(r)
            t2 = time.perf_counter()
            cmd = self._await_command(r, tick_start)
            if r is not self.run_ or self.stopping:
                return
            t3 = time.perf_counter()
            r.phase_s[0] += t1 - tick_start
            r.phase_s[1] += t2 - t1
            r.phase_s[2] += t3 - t2
        else:
            self._publish_telemetry(r)
        if r.mode == "degraded":
            cmd = r.safe_command()
        elif cmd is None:  # realtime deadline miss
            cmd = r.miss()
            if r.consecutive_misses >= self.timing.degrade_after_misses:
                self._degrade(r, "deadline misses")
        t4 = time.perf_counter()
        self._apply(r, cmd)
        r.phase_s[3] += time.perf_counter() - t4
        r.ticks += 1
        if r is not self.run_:
            return
        if r.clock == "realtime" or r.mode == "degraded":
            self._pace(r)
        if r.mode == "degraded":
            self._maybe_resume(r)

    def _send_state(self, r: Run) -> None:
        r.sent_at = time.perf_counter()
        self.p_state.put(encode_state(self.robot, r.id, r.segment_config, r.state, r.segment, r.origin))

    def _publish_telemetry(self, r: Run) -> None:
        """joints / zmp / bodies of the current state; encoded only while someone subscribes."""
        st = r.state
        r.plant.flush()  # measure and log this state while the controller computes
        if self.p_joints.matching_status.matching:
            self.p_joints.put(encode("joints", {"episode": r.id, **joints_body(st, r.last_cmd)}, self.robot))
        if self.p_zmp.matching_status.matching:
            meas = r.plant.measurement().to_dict()
            self.p_zmp.put(encode("zmp", {"episode": r.id, **zmp_body(st.seq, st.t, meas)}, self.robot))
        every = max(1, round(r.plant.cfg.control_hz / self.bodies_hz)) if self.bodies_hz > 0 else 0
        if every and st.seq % every == 0 and self.p_bodies.matching_status.matching:
            body = {"episode": r.id, "seq": st.seq, "t": st.t, "bodies": r.plant.body_poses()}
            self.p_bodies.put(encode("bodies", body, self.robot))

    def _await_command(self, r: Run, tick_start: float) -> JointCommand | None:
        tm = self.timing
        if r.clock == "lockstep" or r.last_cmd_segment != r.segment:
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
                    self._record_rtt(r)
                    if r.clock == "realtime":
                        r.next_tick = time.perf_counter()
                    return r.adopt(cmd)
                if r is not self.run_ or self.stopping or r.mode != "running":
                    return None
                if time.perf_counter() < give_up:
                    r.resends += 1
                    self._send_state(r)
        deadline = tick_start + r.period * tm.deadline_fraction
        cmd = self._pump(deadline - time.perf_counter(), want=r)
        if cmd is None:
            return None
        self._record_rtt(r)
        return r.adopt(cmd)

    def _record_rtt(self, r: Run) -> None:
        rtt = time.perf_counter() - r.sent_at
        r.rtt_s.append(rtt)
        if self._ctrl_us is not None:
            r.transport_s.append(rtt - 1e-6 * self._ctrl_us)

    def _apply(self, r: Run, cmd: JointCommand) -> None:
        if cmd.strategy != r.strategy:
            body = {"episode": r.id, "seq": r.state.seq, "t": r.state.t, "strategy": cmd.strategy,
                    "previous": r.strategy}
            self.p_strategy.put(encode("strategy", body, self.robot))
            r.strategy = cmd.strategy
        r.plant.step(cmd)
        pushes = r.plant.pushes
        while r.pushes_published < len(pushes):
            rec = pushes[r.pushes_published].to_dict()
            self.p_push.put(encode("push", {"episode": r.id, "seq": r.state.seq, **rec}, self.robot))
            r.pushes_published += 1
        if r.plant.finished():
            self._finish(r, "fell" if r.plant.fell else "done")
        elif r.mode == "degraded" and r.degraded_since is not None and (
            time.perf_counter() - r.degraded_since > self.timing.give_up_s
        ):
            self._finish(r, "no controller")

    def _pace(self, r: Run) -> None:
        """Sleep (handling events) until the next tick of wall time."""
        r.next_tick += r.period
        if r.next_tick < time.perf_counter() - 10 * r.period:  # far behind: do not burst to catch up
            r.next_tick = time.perf_counter()
        while r is self.run_ and not self.stopping:
            remaining = r.next_tick - time.perf_counter()
            if remaining <= 0:
                break
            self._pump(remaining, spin=False)

    # -- faults -------------------------------------------------------------------------------
    def _degrade(self, r: Run, reason: str) -> None:
        if r.mode == "degraded":
            return
        r.degrade(reason, time.perf_counter())
        log.warning("sim %s degraded: %s (holding the stand posture)", self.robot, reason)
        self._publish_status()

    def _maybe_resume(self, r: Run) -> None:
        now = time.perf_counter()
        if not self.controllers or not r.settled():
            return
        if self.new_controller or now - r.last_attempt >= self.timing.retry_s:
            self.new_controller = False
            r.last_attempt = now
            r.resume(now)
            log.info("sim %s: controller back, segment %d from %s", self.robot, r.segment, r.origin)
            self._publish_status()

    def _on_live(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            _, robot = keys.parse_controller_live_key(key)
        except ValueError:
            return
        if robot is not None and robot != self.robot:
            return
        if sample.kind == zenoh.SampleKind.PUT:
            self.controllers.add(key)
            self.new_controller = True
        else:
            self.controllers.discard(key)
            r = self.run_
            if not self.controllers and r is not None and r.mode == "running":
                self._degrade(r, "controller lost (liveliness)")
        self._publish_status()

    def _on_command(self, sample: zenoh.Sample, want: Run | None) -> JointCommand | None:
        key = str(sample.key_expr)
        try:
            msg = decode_command(sample.payload)
        except DecodeError as exc:
            self.drops.add(key, exc.reason)
            return None
        if msg.robot != self.robot:
            self.drops.add(key, "wrong_robot")
            return None
        r = self.run_
        if r is None or msg.episode != r.id or msg.segment != r.segment:
            self.drops.add(key, "stale")
            return None
        if want is None or r.mode != "running" or msg.command.seq != r.state.seq:
            r.late_commands += 1
            return None
        self._ctrl_us = msg.ctrl_us
        return msg.command

    # -- control verbs ------------------------------------------------------------------------
    def _on_query(self, query: zenoh.Query) -> None:
        key = str(query.key_expr)
        try:
            _, rest = keys.parse_robot_key(key)
        except ValueError:
            rest = ""
        if rest == keys.MODEL:
            query.reply(key, encode("model", self._model(), self.robot), encoding=JSON)
            return
        verb = rest.split("/", 1)[1] if rest.startswith(keys.CONTROL + "/") else rest
        try:
            req = parse_request(verb, query.payload)
        except RequestError as exc:
            self.drops.add(key, "bad_request")
            query.reply_err(error_body(verb, self.robot, str(exc)), encoding=JSON)
            return
        try:
            body = getattr(self, f"_verb_{verb}")(req)
        except RequestError as exc:
            query.reply_err(error_body(verb, self.robot, str(exc)), encoding=JSON)
            return
        query.reply(key, reply(verb, self.robot, **body), encoding=JSON)

    def _verb_start(self, req: StartRequest) -> dict:
        from pushlab.episode.runner import EpisodeConfig, EpisodeSim

        r = self.run_
        if r is not None:
            raise RequestError(f"start: episode {r.id} is running; send stop or reset first")
        try:
            cfg = EpisodeConfig.from_dict(req.episode_dict())
            plant = EpisodeSim(cfg)
        except (ValueError, TypeError, KeyError) as exc:
            raise RequestError(f"start: {exc}") from None
        r = Run(self.robot, cfg.to_dict(), req.clock, plant)
        self.run_ = r
        self.episodes += 1
        log.info("sim %s: episode %s started (%s, %s)", self.robot, r.id, req.clock, r.config)
        self._publish_status()
        return {"episode": r.id, "clock": r.clock, "config": r.config}

    def _verb_push(self, req: PushRequest) -> dict:
        from pushlab.world.pushes import PushSpec

        r = self.run_
        if r is None:
            raise RequestError("push: no episode is running")
        now = r.state.t
        t = now if req.time_s is None else req.time_s
        if t < now:
            raise RequestError(f"push: time_s {t} is in the past (sim time {now})")
        spec = PushSpec(level=req.level, time_s=t, angle_deg=req.angle_deg)
        try:
            r.plant.world.schedule_push(spec)
        except ValueError as exc:
            raise RequestError(f"push: {exc}") from None
        return {"episode": r.id, "push": spec.to_dict()}

    def _verb_stop(self, req) -> dict:  # noqa: ARG002
        r = self.run_
        if r is None:
            return {"stopped": False}
        summary = self._finish(r, "stopped")
        return {"stopped": True, "episode": r.id, "summary": summary}

    def _verb_reset(self, req) -> dict:  # noqa: ARG002
        r = self.run_
        self.run_ = None
        self.idle_state = "idle"
        self._last_run_status = None
        self._publish_status()
        return {"reset": True, "episode": None if r is None else r.id}

    def _model(self) -> dict:
        with open(model_xml_path()) as f:
            xml = f.read()
        return {"format": "mjcf", "joint_names": list(JOINT_NAMES), "xml": xml}

    # -- end and status -----------------------------------------------------------------------
    def _finish(self, r: Run, reason: str) -> dict:
        r.close_degraded(time.perf_counter())
        if reason in ("done", "fell"):
            self._publish_telemetry(r)  # the final state, which no controller needs
        summary = r.plant.summary({**r.transport_summary(), "end_reason": reason})
        self.p_episode.put(encode("episode", summary, self.robot))
        self.last_summary = summary
        self._last_run_status = r.status()
        self.run_ = None
        self.idle_state = "finished"
        log.info("sim %s: episode %s ended (%s)", self.robot, r.id, reason)
        self._publish_status()
        return summary

    def _maybe_status(self) -> None:
        now = time.perf_counter()
        if now - self._last_status >= 1.0 / keys.STATUS_HZ:
            self._publish_status()

    def _publish_status(self, state: str | None = None) -> None:
        r = self.run_
        body: dict[str, Any] = {
            "role": "sim", "state": state or self.idle_state, "health": "ok", "degraded": False,
            "controller": bool(self.controllers), "controllers": len(self.controllers),
            "episodes": self.episodes, "dropped": self.drops.as_dict(),
        }
        if r is not None:
            body.update(r.status())
        elif self._last_run_status is not None:  # the counters of the episode that ended
            body.update({**self._last_run_status, "state": body["state"], "health": "ok", "degraded": False})
        else:
            body.update({"deadline_misses": 0, "late_commands": 0})
        self._last_status = time.perf_counter()
        self.p_status.put(encode("status", body, self.robot))


def serve(opts: ZenohOptions, robot: str, stop: threading.Event | None = None, timing: Timing | None = None,
          bodies_hz: float = keys.BODIES_HZ, telemetry_drop: bool = False) -> int:
    """Run the sim worker of ``robot`` until ``stop`` is set (default: until SIGTERM / SIGINT)."""
    run_service(build_config(opts), lambda session: SimService(session, robot, timing, bodies_hz, telemetry_drop), stop)
    log.info("sim %s stopped", robot)
    return 0
