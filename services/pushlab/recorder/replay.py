"""The messages an in-process episode would publish, as ``(key, payload)`` pairs (no Zenoh).

Built with the same message helpers as the sim worker (``pushlab.transport.messages``), in the same
order per tick (truth, joints, zmp, bodies every ``control_hz / bodies_hz`` ticks; strategy on
change; push once measured; the summary at the end). The sensor readings (``state``) and the
commands are the control loop's own and are not among them. With ``status`` the sim's status is
among them too, as the recorder sees it from a running sim: ``running`` with the first tick,
``finished`` after the summary. Tests, the bench and ``pushlab walk --record`` feed these to the
recorder core.
"""

from __future__ import annotations

from collections.abc import Iterator

from pushlab.transport import keys
from pushlab.transport.messages import (
    EndReason,
    bodies_body,
    encode,
    joints_body,
    strategy_body,
    truth_body,
    zmp_body,
)
from pushlab.vocabulary import Strategy

SIM_RUNNING, SIM_FINISHED = "running", "finished"  # the sim's ``status.state`` during and after an episode


def sim_status(robot: str, episode: str, state: str, seq: int, t: float) -> bytes:
    """A healthy sim's ``status`` message for ``episode``."""
    body = {"role": keys.ROLE_SIM, "state": state, "health": "ok", "degraded": False, "episode": episode,
            "seq": seq, "t": t}
    return encode("status", body, robot)


def episode_events(cfg, robot: str = "walker", episode: str = "replay0000001",
                   bodies_hz: float = keys.BODIES_HZ, status: bool = False,
                   push_level_policy=None) -> Iterator[tuple[str, bytes]]:
    """Run ``cfg`` (an ``EpisodeConfig``) in-process and yield its stream messages (with the sim's
    status if ``status``; ``push_level_policy`` as for ``run_episode``)."""
    from pushlab.episode.runner import Episode

    ep = Episode(cfg, push_level_policy)
    plant = ep.plant  # the core's tick order: measure and log each state once, step per command
    every = max(1, round(cfg.control_hz / bodies_hz)) if bodies_hz > 0 else 0
    cmd = None
    strategy: Strategy | None = None
    pushes_sent = 0
    announced = False
    while True:
        st, truth = plant.state, plant.truth  # the readings go to the controller, the truth to the streams
        meas = plant.measurement().to_dict()
        yield keys.truth_key(robot), encode("truth", {"episode": episode, **truth_body(truth)}, robot)
        yield keys.joints_key(robot), encode("joints", {"episode": episode, **joints_body(truth, cmd)}, robot)
        yield keys.zmp_key(robot), encode("zmp", {"episode": episode, **zmp_body(st.seq, st.t, meas)}, robot)
        if every and st.seq % every == 0:
            body = bodies_body(st.seq, st.t, plant.body_poses())
            yield keys.bodies_key(robot), encode("bodies", {"episode": episode, **body}, robot)
        if status and not announced:  # after the first tick's messages, which open the recording
            yield keys.status_key(robot), sim_status(robot, episode, SIM_RUNNING, st.seq, st.t)
            announced = True
        if plant.finished():
            break
        cmd = ep.controller.step(st)
        if cmd.strategy != strategy:
            body = {"episode": episode, **strategy_body(st.seq, st.t, cmd.strategy, strategy)}
            yield keys.strategy_key(robot), encode("strategy", body, robot)
            strategy = cmd.strategy
        plant.step(cmd)
        for p in plant.pushes[pushes_sent:]:
            body = {"episode": episode, "seq": plant.state.seq, **p.to_dict()}
            yield keys.push_key(robot), encode("push", body, robot)
            pushes_sent += 1
    extra = {"episode_id": episode, "end_reason": EndReason.FELL if plant.fell else EndReason.DONE}
    summary = plant.summary(extra)
    yield keys.episode_key(robot), encode("episode", summary, robot)
    if status:
        st = plant.state
        yield keys.status_key(robot), sim_status(robot, episode, SIM_FINISHED, st.seq, st.t)
