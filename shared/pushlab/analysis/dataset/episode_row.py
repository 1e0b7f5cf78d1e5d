"""One trial -> one dataset row, by running the in-process episode (``pushlab.episode.runner``)."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from pushlab.analysis.dataset.conditions import Trial
from pushlab.analysis.dataset.labels import region_label
from pushlab.analysis.dataset.schema import config_json, tick_columns_from_log
from pushlab.config import GAITS, PUSH_LEVELS

RECOVERY_STRATEGIES: tuple[str, ...] = ("ankle", "hip", "step")


def push_time(trial: Trial) -> float:
    """Sim time of the push: ``phase`` of the way through step ``push_step`` of the plan."""
    from pushlab.control.footsteps import FIRST_SHIFT_S, SETTLE_S

    period = GAITS[trial.gait].step_period
    return round(SETTLE_S + FIRST_SHIFT_S + (trial.push_step + trial.phase) * period, 4)


def episode_config(trial: Trial):
    from pushlab.episode.runner import EpisodeConfig, PushSpec

    pushes = []
    if trial.kind == "push":
        pushes = [_push_spec(PushSpec, trial)]
    return EpisodeConfig(
        gait=trial.gait, steps=trial.steps, speed=trial.speed, seed=trial.seed, pushes=pushes
    )


def _push_spec(PushSpec, trial: Trial):
    lvl = PUSH_LEVELS[trial.push_level]
    ball_speed = lvl.speed_min + trial.jitter * (lvl.speed_max - lvl.speed_min)
    kw: dict[str, Any] = {"level": trial.push_level, "time_s": push_time(trial), "angle_deg": trial.direction}
    fields = getattr(PushSpec, "__dataclass_fields__", {})
    if "speed_mps" in fields:
        kw["speed_mps"] = round(ball_speed, 4)
    return PushSpec(**kw)


def run_trial(trial: Trial) -> dict[str, Any]:
    """Run the trial's episode and build its row (tick arrays, conditions, labels)."""
    from pushlab.episode.runner import run_episode

    cfg = episode_config(trial)
    res = run_episode(cfg)
    log = res.log
    summary = res.summary()
    row: dict[str, Any] = tick_columns_from_log(log)
    pushes = summary.get("pushes") or []
    p = pushes[0] if pushes else {}
    t_push = p.get("time_s", p.get("t")) if p else None
    strategies = Counter(s for s in row["strategy_ticks"] if s in RECOVERY_STRATEGIES)
    fallen = bool(summary.get("fell", summary.get("fallen", False)))
    row.update(
        trial=trial.index,
        seed=trial.seed,
        kind=trial.kind,
        gait=trial.gait,
        speed=trial.speed,
        steps=trial.steps,
        control_hz=int(cfg.control_hz),
        config=config_json(cfg.to_dict()),
        push_level=trial.push_level or "none",
        region=region_label(log["t"], row["region_ticks"], t_push, fallen) if trial.kind == "push" else "none",
        impulse=_num(p.get("impulse_ns", p.get("impulse"))),
        push_time=_num(t_push),
        phase=trial.phase,
        direction=trial.direction,
        strategy=_dominant(strategies) if trial.kind == "push" else "none",
        recovered=(not fallen) if trial.kind == "push" else None,
        fallen=fallen,
        n_ticks=int(len(row["t"])),
    )
    return row


def _dominant(c: Counter) -> str:
    """The strongest recovery strategy used (step > hip > ankle), or ``none``."""
    for s in reversed(RECOVERY_STRATEGIES):
        if c.get(s):
            return s
    return "none"


def _num(x) -> float | None:
    if x is None:
        return None
    x = np.asarray(x, dtype=float)
    return float(np.linalg.norm(x)) if x.ndim else float(x)
