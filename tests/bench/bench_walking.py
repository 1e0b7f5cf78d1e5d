"""In-process episode benchmark: real-time factor and the per-tick cost split (prints one JSON object).

Run: ``python -m tests.bench.bench_walking``. Splits a control tick into physics (``mj_step`` of
one control period, with the sensors' sampling at every physics step), control
(``WalkingController.step``, its estimator included) and measurement (the sensors' readings,
ground truth, ZMP, support polygon, region, log). No timing is asserted anywhere; this only measures.
"""

from __future__ import annotations

import json
import os
import platform
import time
from datetime import UTC, datetime

import mujoco
import numpy as np

from pushlab.episode.runner import Episode, EpisodeConfig, run_episode


def split(cfg: EpisodeConfig) -> dict:
    ep = Episode(cfg)
    w, c, logger, state = ep.world, ep.controller, ep.plant.logger, ep.state
    t_ctl = t_phys = t_meas = 0.0
    n = 0
    finished = False
    prev = None  # the command that produced ``state``
    while not finished:
        a = time.perf_counter()
        cmd = c.step(state)
        b = time.perf_counter()
        logger.record(w.truth(), state, prev, w.measure(), cmd)  # the row of the state ``cmd`` answers
        d = time.perf_counter()
        w.advance(cmd)
        e = time.perf_counter()
        state, prev = w.sense(), cmd
        f = time.perf_counter()
        t_ctl, t_phys, t_meas, n = t_ctl + b - a, t_phys + e - d, t_meas + (d - b) + (f - e), n + 1
        finished = w.fallen or cmd.done
    total = t_ctl + t_phys + t_meas
    return {
        "ticks": n,
        "per_tick_us": {"control": 1e6 * t_ctl / n, "physics": 1e6 * t_phys / n, "measurement": 1e6 * t_meas / n},
        "share": {"control": t_ctl / total, "physics": t_phys / total, "measurement": t_meas / total},
    }


def main() -> dict:
    cfg = EpisodeConfig(gait="normal", steps=30)
    rtf = []
    for _ in range(3):
        s = run_episode(cfg).summary()
        rtf.append(s["sim_time_s"] / s["wall_time_s"])
    out = {
        "bench": "walking",
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "mujoco": mujoco.__version__},
        "episode": {"gait": "normal", "steps": 30, "sim_time_s": s["sim_time_s"]},
        "real_time_factor": {"median": float(np.median(rtf)), "runs": rtf},
        "tick_split": split(cfg),
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
