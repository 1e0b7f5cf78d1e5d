"""One trial -> one dataset row, by running the in-process episode (``pushlab.episode.runner``)."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from pushlab.analysis.dataset.conditions import Trial
from pushlab.analysis.dataset.labels import region_label, strategy_need
from pushlab.analysis.dataset.schema import config_json, tick_columns_from_log
from pushlab.config import GAITS, PUSH_LEVELS
from pushlab.episode.config import EpisodeConfig
from pushlab.vocabulary import RECOVERY_STRATEGIES, StrategySet
from pushlab.world.pushes import PushSpec

#: The push_level, region and strategy of a row without a push (the strategy also when walking alone met it).
NO_LABEL: str = StrategySet.NONE.value


def push_time(trial: Trial) -> float:
    """Sim time of the push: ``phase`` steps after the start of step ``push_step`` of the plan."""
    from pushlab.control.footsteps import FIRST_SHIFT_S, SETTLE_S

    period = GAITS[trial.gait].step_period
    return round(SETTLE_S + FIRST_SHIFT_S + (trial.push_step + trial.phase) * period, 4)


def episode_config(trial: Trial) -> EpisodeConfig:
    """The in-process episode of a trial (a push trial: one ball push of its level)."""
    pushes = [_push_spec(trial)] if trial.kind == "push" else []
    return EpisodeConfig(
        gait=trial.gait, steps=trial.steps, speed=trial.speed, seed=trial.seed, pushes=pushes, sensors=trial.sensors
    )


def _push_spec(trial: Trial) -> PushSpec:
    """The ball push of a trial: its speed ``jitter`` of the way through the level's range."""
    return PushSpec(trial.push_level, push_time(trial), trial.direction, speed_mps=ball_speed(trial))


def ball_speed(trial: Trial) -> float:
    """The ball's speed: the trial's own (contiguous protocol), else ``jitter`` through its level's range."""
    if trial.ball_speed is not None:
        return float(trial.ball_speed)
    lvl = PUSH_LEVELS[trial.push_level]
    return round(lvl.speed_min + trial.jitter * (lvl.speed_max - lvl.speed_min), 4)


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
    strongest = _dominant(strategies)
    row.update(
        trial=trial.index,
        seed=trial.seed,
        kind=trial.kind,
        gait=trial.gait,
        speed=trial.speed,
        steps=trial.steps,
        control_hz=int(cfg.control_hz),
        config=config_json(cfg.to_dict()),
        push_level=trial.push_level or NO_LABEL,
        region=_region(row, log, fallen) if trial.kind == "push" else NO_LABEL,
        impulse=_num(p.get("impulse_ns", p.get("impulse"))),
        push_time=_num(t_push),
        phase=trial.phase,
        direction=trial.direction,
        strategy=strongest if trial.kind == "push" else NO_LABEL,
        strategy_need=strategy_need(fallen, strongest) if trial.kind == "push" else NO_LABEL,
        ball_speed=ball_speed(trial) if trial.kind == "push" else None,
        recovered=(not fallen) if trial.kind == "push" else None,
        fallen=fallen,
        n_ticks=int(len(row["t"])),
    )
    return row


def _region(row: dict[str, Any], log: dict[str, np.ndarray], fallen: bool) -> str:
    """The region label counted after the push the robot detects (``labels.region_label``)."""
    from pushlab.analysis.features import detect_push, parse_episode

    ep = parse_episode(row)
    t_detect = float(ep.t[detect_push(ep)])
    margin = np.asarray(log["margin"], dtype=float)[: len(row["t"])]
    return region_label(row["t"], row["region_ticks"], t_detect, fallen, margin)


def _dominant(c: Counter) -> str:
    """The strongest recovery strategy used (step > hip > ankle), or ``NO_LABEL``."""
    for s in reversed(RECOVERY_STRATEGIES):
        if c.get(s):
            return s
    return NO_LABEL


def _num(x) -> float | None:
    if x is None:
        return None
    x = np.asarray(x, dtype=float)
    return float(np.linalg.norm(x)) if x.ndim else float(x)
