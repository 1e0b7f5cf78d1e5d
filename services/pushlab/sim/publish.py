"""What the sim worker publishes: one Zenoh publisher per stream, and the messages of a tick."""

from __future__ import annotations

import contextlib
from typing import Any

import zenoh

from pushlab.sim.lease import Grant
from pushlab.sim.run import HEALTH_OK, EpisodeRun
from pushlab.state import JointCommand
from pushlab.transport import keys
from pushlab.transport.auth import seal
from pushlab.transport.messages import (
    ENCODING,
    DropCounter,
    bodies_body,
    encode,
    encode_state,
    joints_body,
    strategy_body,
    truth_body,
    zmp_body,
)

JSON = zenoh.Encoding(ENCODING)
BLOCK = zenoh.CongestionControl.BLOCK
DROP = zenoh.CongestionControl.DROP


class SimPublishers:
    """The publishers of one robot's streams; telemetry (truth / joints / zmp / bodies) is encoded
    only while someone subscribes, and may be dropped under congestion (``telemetry_drop``)."""

    def __init__(self, session: zenoh.Session, robot: str, bodies_hz: float, telemetry_drop: bool):
        self.robot = robot
        self.bodies_hz = bodies_hz
        self._decl: list[Any] = []

        def pub(stream: str, cc=BLOCK, express: bool = False) -> zenoh.Publisher:
            p = session.declare_publisher(keys.robot_key(robot, stream), encoding=JSON, congestion_control=cc,
                                          express=express)
            self._decl.append(p)
            return p

        self.state = pub(keys.STATE, express=True)
        tele = DROP if telemetry_drop else BLOCK
        self.truth = pub(keys.TRUTH, tele)
        self.joints = pub(keys.JOINTS, tele)
        self.zmp = pub(keys.ZMP, tele)
        self.bodies = pub(keys.BODIES, tele)
        self.push = pub(keys.PUSH)
        self.strategy = pub(keys.STRATEGY)
        self.episode = pub(keys.EPISODE)
        self.status = pub(keys.STATUS)

    def close(self) -> None:
        for d in reversed(self._decl):
            with contextlib.suppress(Exception):  # already gone with the session
                d.undeclare()
        self._decl.clear()

    def send_state(self, r: EpisodeRun, grant: Grant | None) -> None:
        """The readings of the tick, sealed with the lease's key (only its holder can read them
        as the sim's: ``pushlab.transport.auth``); none without a holder (nobody could read them:
        the wait for a command degrades)."""
        if grant is None:
            return
        body = encode_state(self.robot, r.id, r.segment_config, r.state, r.segment, r.origin, lease=grant.epoch)
        self.state.put(seal(grant.key, body))

    def telemetry(self, r: EpisodeRun) -> None:
        """truth / joints / zmp / bodies of the current tick. Its log row waits for the answer to
        the readings (``EpisodeSim.flush`` logs the estimate that answer carries)."""
        st = r.state
        if self.truth.matching_status.matching:
            self.truth.put(encode("truth", {"episode": r.id, **truth_body(r.truth)}, self.robot))
        if self.joints.matching_status.matching:
            self.joints.put(encode("joints", {"episode": r.id, **joints_body(r.truth, r.last_cmd)}, self.robot))
        if self.zmp.matching_status.matching:
            meas = r.plant.measurement().to_dict()
            self.zmp.put(encode("zmp", {"episode": r.id, **zmp_body(st.seq, st.t, meas)}, self.robot))
        every = max(1, round(r.plant.cfg.control_hz / self.bodies_hz)) if self.bodies_hz > 0 else 0
        if every and st.seq % every == 0 and self.bodies.matching_status.matching:
            body = bodies_body(st.seq, st.t, r.plant.body_poses())
            self.bodies.put(encode("bodies", {"episode": r.id, **body}, self.robot))

    def strategy_change(self, r: EpisodeRun, cmd: JointCommand) -> None:
        """Publish ``strategy`` when ``cmd`` changes the active strategy."""
        if cmd.strategy != r.strategy:
            body = strategy_body(r.state.seq, r.state.t, cmd.strategy, r.strategy)
            self.strategy.put(encode("strategy", {"episode": r.id, **body}, self.robot))
            r.strategy = cmd.strategy

    def new_pushes(self, r: EpisodeRun) -> None:
        """Publish each push the plant measured since the last call."""
        pushes = r.plant.pushes
        while r.pushes_published < len(pushes):
            rec = pushes[r.pushes_published].to_dict()
            self.push.put(encode("push", {"episode": r.id, "seq": r.state.seq, **rec}, self.robot))
            r.pushes_published += 1

    def summary(self, summary: dict) -> None:
        self.episode.put(encode("episode", summary, self.robot))

    def status_body(self, body: dict) -> None:
        self.status.put(encode("status", body, self.robot))


def sim_status(state: str, r: EpisodeRun | None, last_run: dict | None, controllers: int, episodes: int,
               drops: DropCounter, lease: dict | None = None) -> dict:
    """The body of the sim's ``status``: the worker (its drops, its control ``lease``), and the
    running episode's counters (or, between episodes, those of the episode that ended)."""
    body: dict[str, Any] = {
        "role": keys.ROLE_SIM, "state": state, "health": HEALTH_OK, "degraded": False,
        "controller": controllers > 0, "controllers": controllers, "episodes": episodes, "dropped": drops.as_dict(),
        "lease": lease,
    }
    if r is not None:
        body.update(r.status())
    elif last_run is not None:
        body.update({**last_run, "state": body["state"], "health": HEALTH_OK, "degraded": False})
    else:
        body.update({"deadline_misses": 0, "late_commands": 0})
    return body
