"""The sim worker's control verbs (``pushlab/<robot>/control/<verb>``), its model queryable and
its lease queryable (``pushlab/<robot>/lease``, see ``lease.py``).

Requests are parsed and validated by ``pushlab.transport.requests`` (pushes by ``PushSpec``,
episodes by ``EpisodeConfig``); this module turns an accepted request into a change of the
worker (:class:`~pushlab.sim.service.SimService`) and a reply body.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import zenoh

from pushlab.episode.runner import EarlyStop, EpisodeSim, StopWatch
from pushlab.robot import JOINT_NAMES, model_xml_path
from pushlab.sim.publish import JSON
from pushlab.sim.run import EpisodeRun
from pushlab.transport import auth, keys
from pushlab.transport.limits import too_large
from pushlab.transport.messages import encode
from pushlab.transport.requests import (
    ControlRequestError,
    EmptyRequest,
    LeaseRequest,
    PushRequest,
    StartRequest,
    error_body,
    parse_request,
    reply,
)

if TYPE_CHECKING:
    from pushlab.sim.service import SimService

log = logging.getLogger("pushlab.sim")
IDLE = "idle"  # status.state between episodes, before the first one ends (then "finished")


def model_body() -> dict:
    """The ``model`` reply: the robot's MJCF and joint names."""
    with open(model_xml_path()) as f:
        xml = f.read()
    return {"format": "mjcf", "joint_names": list(JOINT_NAMES), "xml": xml}


class ControlVerbs:
    """Serves the queries of one sim worker."""

    def __init__(self, svc: SimService):
        self.svc = svc

    def on_query(self, query: zenoh.Query) -> None:
        svc = self.svc
        key = str(query.key_expr)
        try:
            _, rest = keys.parse_robot_key(key)
        except ValueError:
            rest = ""
        if rest == keys.MODEL:
            query.reply(key, encode("model", model_body(), svc.robot), encoding=JSON)
            return
        verb = rest.split("/", 1)[1] if rest.startswith(keys.CONTROL + "/") else rest
        if too_large(query.payload):
            svc.drops.add(key, "too_large")
            query.reply_err(error_body(verb, svc.robot, f"{verb}: request too large"), encoding=JSON)
            return
        if rest != keys.LEASE and verb not in keys.CONTROL_VERBS:
            verb = f"{keys.CONTROL}/{verb}"  # e.g. control/lease: not a control verb
        try:
            req = parse_request(verb, query.payload)
        except ControlRequestError as exc:
            svc.drops.add(key, "bad_request")
            query.reply_err(error_body(verb, svc.robot, str(exc)), encoding=JSON)
            return
        try:
            body = getattr(self, verb)(req)
        except ControlRequestError as exc:
            query.reply_err(error_body(verb, svc.robot, str(exc)), encoding=JSON)
            return
        query.reply(key, reply(verb, svc.robot, **body), encoding=JSON)

    def lease(self, req: LeaseRequest) -> dict:
        """Grant (or give away) the control lease; the key only to its proven holder."""
        svc = self.svc
        if not auth.proves(req.instance, req.secret):
            svc.drops.add(keys.lease_key(svc.robot), "bad_secret")
            raise ControlRequestError("lease: the secret does not match the instance")
        lease = svc.lease
        if req.op == "release":
            svc.on_lease_change(lease.release(req.instance, req.to))
            return {"released": lease.holder() != req.instance, **lease.status()}
        grant = lease.claim(req.instance)
        svc.on_lease_change(False)
        if grant is None:
            return {"holder": False, "lease": lease.epoch, "holder_instance": lease.holder()}
        return {"holder": True, "lease": grant.epoch, "holder_instance": grant.holder, "key": grant.key.hex()}

    def start(self, req: StartRequest) -> dict:
        svc = self.svc
        r = svc.active_run
        if r is not None:
            raise ControlRequestError(f"start: episode {r.id} is running; send stop or reset first")
        try:
            cfg = req.episode_config(svc.sensors)
            plant = EpisodeSim(cfg)
        except (ValueError, TypeError, KeyError) as exc:
            raise ControlRequestError(f"start: {exc}") from None
        stop = None if req.stop_steps is None else StopWatch(EarlyStop(req.stop_steps), len(cfg.pushes))
        r = EpisodeRun(svc.robot, cfg.to_dict(), req.clock, plant, stop)
        r.drops_at_start = svc.drops.snapshot()
        svc.active_run = r
        svc.episodes += 1
        log.info("sim %s: episode %s started (%s, %s)", svc.robot, r.id, req.clock, r.config)
        svc.publish_status()
        return {"episode": r.id, "clock": r.clock, "config": r.config, "stop_steps": req.stop_steps}

    def push(self, req: PushRequest) -> dict:
        r = self.svc.active_run
        if r is None:
            raise ControlRequestError("push: no episode is running")
        now = r.state.t
        t = now if req.time_s is None else req.time_s
        if t < now:
            raise ControlRequestError(f"push: time_s {t} is in the past (sim time {now})")
        try:
            spec = req.spec(t)
            r.plant.world.schedule_push(spec)
        except ValueError as exc:
            raise ControlRequestError(f"push: {exc}") from None
        return {"episode": r.id, "push": spec.to_dict()}

    def stop(self, req: EmptyRequest) -> dict:  # noqa: ARG002
        r = self.svc.active_run
        if r is None:
            return {"stopped": False}
        summary = self.svc.finish(r, "stopped")
        return {"stopped": True, "episode": r.id, "summary": summary}

    def reset(self, req: EmptyRequest) -> dict:  # noqa: ARG002
        svc = self.svc
        r = svc.active_run
        svc.active_run = None
        svc.idle_state = IDLE
        svc.last_run_status = None
        svc.publish_status()
        return {"reset": True, "episode": None if r is None else r.id}
