"""In-process episode benchmark: the episode against a physics-only replay of its own commands,
and the per-tick cost split (prints one JSON object).

Run: ``python -m tests.bench.bench_walking``. One episode (``normal``, 30 steps, realistic
sensing) runs with its commands recorded; a fresh ``World`` then replays them with nothing but
the actuation writes and ``mj_step(m, d, nstep)`` per tick: the limit an episode approaches when
control, estimation, sensing, measurement and logging cost nothing. ``ratio`` is replay time over
episode time, both measured in this run (wall and this thread's CPU, which a shared machine's
other processes disturb less); ``replay_matches`` says the replay reached the episode's final
state bit for bit (it must: it is the same physics).

The split is each stage's exclusive time per tick (a stage's callees in other stages excluded):
``controller`` (``WalkingController.step`` without its estimator), ``estimator``
(``StateEstimator.update``), ``sensors`` (capture, noise, readings), ``physics`` (``World.advance``:
actuation, pushes, ``mj_step``, the closing ``mj_forward``), ``measurement`` (ground truth, ZMP,
support polygon, region, margins), ``log`` (log row, trajectory hash, estimation score), ``end``
(the summary and the log's arrays, once per episode, spread over its ticks) and ``other`` (the
episode loop's own glue and the timers). No timing is asserted anywhere; this only measures.
"""

from __future__ import annotations

import json
import os
import time
from datetime import UTC, datetime

import mujoco
import numpy as np

from pushlab.episode.runner import Episode, EpisodeConfig
from tests.bench.machine import machine

CFG = dict(gait="normal", steps=30)
ROUNDS = int(os.environ.get("BENCH_ROUNDS", "3"))
#: stage -> (object path from the ``Episode``, method names)
STAGES: dict[str, list[tuple[str, tuple[str, ...]]]] = {
    "controller": [("controller", ("step",))],
    "estimator": [("controller.estimator", ("update",))],
    "sensors": [("world.sensors", ("capture", "capture_joints", "capture_step", "end_tick", "readings"))],
    "physics": [("world", ("advance",))],
    "measurement": [("world", ("truth", "measure"))],
    "log": [("plant.logger", ("record",)), ("plant.estimation", ("add",))],
    "end": [("plant", ("summary",)), ("plant.logger", ("log",))],
}


class _Split:
    """Exclusive time per stage: each wrapped call's time minus its wrapped callees'."""

    def __init__(self, clock):
        self.clock = clock
        self.total = dict.fromkeys(STAGES, 0.0)
        self._child = [0.0]

    def wrap(self, stage: str, fn):
        def timed(*args, **kwargs):
            self._child.append(0.0)
            t0 = self.clock()
            try:
                return fn(*args, **kwargs)
            finally:
                dt = self.clock() - t0
                self.total[stage] += dt - self._child.pop()
                self._child[-1] += dt
        return timed


def _resolve(ep: Episode, path: str):
    obj = ep
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _episode(cfg: EpisodeConfig, clock, split: bool) -> tuple[float, list, Episode, _Split | None]:
    """Run one episode (wrapped for the split when ``split``): its time, its commands, the episode
    and the split's timer."""
    ep = Episode(cfg)
    cmds = []
    step = ep.controller.step
    def record(readings):
        cmd = step(readings)
        cmds.append(cmd)
        return cmd
    ep.controller.step = record
    timer = None
    if split:
        timer = _Split(clock)
        for stage, targets in STAGES.items():
            for path, names in targets:
                obj = _resolve(ep, path)
                for name in names:
                    setattr(obj, name, timer.wrap(stage, getattr(obj, name)))
    t0 = clock()
    ep.run()
    elapsed = clock() - t0
    return elapsed, cmds, ep, timer


def _replay(cfg: EpisodeConfig, cmds: list, clock) -> tuple[float, np.ndarray]:
    """The commands into a fresh world, physics only: actuation by slicing and ``mj_step`` per tick."""
    ep = Episode(cfg)  # the same initial pose and seed; only its world is used
    w = ep.world
    m, d, nstep = w.model, w.data, w.nstep
    servo, act, ff = w.servo, w.servo_act, w.ff
    rows = [(np.asarray(c.kp), np.asarray(c.kd), np.asarray(c.q_des), np.asarray(c.qd_des),
             np.asarray(c.tau_ff) + np.asarray(c.kd) * np.asarray(c.qd_des)) for c in cmds]
    gains = None
    t0 = clock()
    for kp, kd, q_des, qd_des, tau in rows:
        if gains is None or not (np.array_equal(kp, gains[0]) and np.array_equal(kd, gains[1])):
            m.actuator_gainprm[servo, 0] = kp
            m.actuator_biasprm[servo, 1] = -kp
            m.actuator_biasprm[servo, 2] = -kd
            gains = (kp, kd)
        d.act[act] = q_des
        d.ctrl[servo] = qd_des
        d.ctrl[ff] = tau
        mujoco.mj_step(m, d, nstep)
    return clock() - t0, d.qpos.copy()


def _per_tick_us(t: float, ticks: int) -> float:
    return round(1e6 * t / ticks, 2)


def run(cfg: EpisodeConfig | None = None, rounds: int = ROUNDS) -> dict:
    cfg = cfg or EpisodeConfig(**CFG)
    clocks = {"wall": time.perf_counter, "cpu": time.thread_time}
    times: dict[str, dict[str, list[float]]] = {k: {"episode": [], "replay": []} for k in clocks}
    matches = True
    ticks = sim_time = 0
    for _ in range(rounds):
        for name, clock in clocks.items():
            t_ep, cmds, ep, _ = _episode(cfg, clock, split=False)
            t_rep, qpos = _replay(cfg, cmds, clock)
            matches &= bool(np.array_equal(qpos, ep.world.data.qpos))
            times[name]["episode"].append(t_ep)
            times[name]["replay"].append(t_rep)
            ticks, sim_time = len(cmds), float(ep.world.data.time)
    out: dict = {"ticks": ticks, "sim_time_s": sim_time, "replay_matches": matches}
    for name in clocks:
        ep_t, rep_t = float(np.median(times[name]["episode"])), float(np.median(times[name]["replay"]))
        out[name] = {
            "episode_us_per_tick": _per_tick_us(ep_t, ticks), "replay_us_per_tick": _per_tick_us(rep_t, ticks),
            "ratio": round(rep_t / ep_t, 3), "real_time_factor": round(sim_time / ep_t, 2),
            "physics_only_real_time_factor": round(sim_time / rep_t, 2),
        }
    t_split, _, _, timer = _episode(cfg, time.thread_time, split=True)
    split = {k: _per_tick_us(v, ticks) for k, v in timer.total.items()}
    split["other"] = _per_tick_us(t_split - sum(timer.total.values()), ticks)
    out["split_cpu_us_per_tick"] = split
    out["split_total_cpu_us_per_tick"] = _per_tick_us(t_split, ticks)
    return out


def main() -> dict:
    out = {
        "bench": "walking",
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "episode": {**CFG, "sensors": "realistic"},
        **run(),
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
