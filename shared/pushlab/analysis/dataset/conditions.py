"""The trials of a dataset: every condition is drawn from ``(seed, trial index)``.

Classes are balanced by the trial index (gait data cycles through the five gaits, push data
through the four levels); everything else (gait of a push trial, speed, push step and phase,
direction spread, level jitter, the episode seed) comes from a per-trial RNG, so two dataset
seeds give different episodes and any trial can be re-drawn alone (resume, dask).

Two protocols (``TrialSpace.protocol``):

- ``paper``: the four ball presets of ``pushlab.config.PUSH_LEVELS`` (gaps between them), pushes
  in steps 2-3 within +-20 deg of from-behind, gait data at 0.2-0.3 m/s;
- ``contiguous``: the ball speed covers the whole span ``BALL_SPEED_SPAN`` without gaps and the
  level is the bin of four abutting equal-width bins it falls in (the trial index picks the bin,
  the speed is uniform inside it: uniform over the span, balanced classes); the push lands at a
  uniformly random instant of a whole gait cycle (two steps, double support included) within
  +-45 deg of from-behind; gait data walks at 0.1-0.45 m/s for six steps.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pushlab.config import GAIT_NAMES, PUSH_LEVEL_NAMES, PUSH_LEVELS
from pushlab.vocabulary import SensorProfile

KINDS: tuple[str, ...] = ("gait", "push")
PROTOCOLS: tuple[str, ...] = ("paper", "contiguous")
#: The ball speeds of the contiguous protocol (m/s): the paper presets' lowest to highest speed.
BALL_SPEED_SPAN: tuple[float, float] = (
    min(lv.speed_min for lv in PUSH_LEVELS.values()),
    max(lv.speed_max for lv in PUSH_LEVELS.values()),
)


def level_bins(span: tuple[float, float] = BALL_SPEED_SPAN) -> np.ndarray:
    """The five edges of the four abutting, equal-width level bins of the contiguous protocol."""
    return np.linspace(span[0], span[1], len(PUSH_LEVEL_NAMES) + 1)


def level_of_speed(speed: float, span: tuple[float, float] = BALL_SPEED_SPAN) -> str:
    """The contiguous protocol's level of a ball speed (its bin; the top edge is in the last bin)."""
    i = int(np.searchsorted(level_bins(span), speed, side="right")) - 1
    return PUSH_LEVEL_NAMES[min(max(i, 0), len(PUSH_LEVEL_NAMES) - 1)]


@dataclass(frozen=True)
class TrialSpace:
    """Ranges the conditions are drawn from (defaults: the issue's sweep)."""

    speed_range: tuple[float, float] = (0.2, 0.3)  # m/s
    gait_steps: int = 4
    push_steps: int = 5
    push_step_range: tuple[int, int] = (2, 3)  # the push lands during one of these steps (inclusive)
    direction_spread_deg: float = 20.0  # +- around "from behind"
    level_jitter: tuple[float, float] = (0.0, 1.0)  # fraction within the level's speed range
    sensors: str = SensorProfile.REALISTIC  # the sensor profile of every episode
    protocol: str = "paper"
    ball_speed_span: tuple[float, float] = BALL_SPEED_SPAN  # contiguous protocol only

    @classmethod
    def for_protocol(cls, protocol: str = "paper", sensors: str = SensorProfile.REALISTIC) -> TrialSpace:
        """The ranges of a protocol (see the module docstring)."""
        if protocol not in PROTOCOLS:
            raise ValueError(f"unknown protocol {protocol!r}; one of {PROTOCOLS}")
        if protocol == "paper":
            return cls(sensors=sensors)
        return cls(speed_range=(0.1, 0.45), gait_steps=6, push_step_range=(2, 2), direction_spread_deg=45.0,
                   sensors=sensors, protocol=protocol)


@dataclass(frozen=True)
class Trial:
    """One episode to run: its conditions and (for push data) the push."""

    index: int
    kind: str
    seed: int  # the episode seed
    gait: str
    speed: float
    steps: int
    push_level: str | None = None
    push_step: int | None = None
    phase: float | None = None  # steps after the start of ``push_step`` at which the ball hits
    direction: float | None = None  # deg; 0 = from behind
    jitter: float | None = None  # where in the level's speed range
    sensors: str = SensorProfile.REALISTIC
    ball_speed: float | None = None  # m/s (contiguous protocol; paper: from the level and jitter)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Trial:
        return cls(**d)


def trial_seed(dataset_seed: int, index: int) -> int:
    """The episode seed of trial ``index`` (a 31-bit integer from a SeedSequence)."""
    return int(np.random.SeedSequence([int(dataset_seed), int(index)]).generate_state(1)[0] >> 1)


def draw_trial(kind: str, dataset_seed: int, index: int, space: TrialSpace | None = None) -> Trial:
    space = space or TrialSpace()
    if kind not in KINDS:
        raise ValueError(f"unknown dataset kind {kind!r}; one of {KINDS}")
    seed = trial_seed(dataset_seed, index)
    rng = np.random.default_rng(seed)
    speed = round(float(rng.uniform(*space.speed_range)), 4)
    if kind == "gait":
        gait = GAIT_NAMES[index % len(GAIT_NAMES)]
        return Trial(index, kind, seed, gait, speed, space.gait_steps, sensors=space.sensors)
    gait = GAIT_NAMES[int(rng.integers(len(GAIT_NAMES)))]
    lo, hi = space.push_step_range
    if space.protocol == "contiguous":
        edges = level_bins(space.ball_speed_span)
        b = index % len(PUSH_LEVEL_NAMES)
        return Trial(
            index, kind, seed, gait, speed, space.push_steps,
            push_level=PUSH_LEVEL_NAMES[b],
            push_step=lo,
            phase=round(float(rng.uniform(0.0, 2.0)), 4),  # a whole cycle: two steps from step ``lo``
            direction=round(float(rng.uniform(-space.direction_spread_deg, space.direction_spread_deg)), 3),
            jitter=None,
            sensors=space.sensors,
            ball_speed=round(float(rng.uniform(edges[b], edges[b + 1])), 4),
        )
    return Trial(
        index,
        kind,
        seed,
        gait,
        speed,
        space.push_steps,
        push_level=PUSH_LEVEL_NAMES[index % len(PUSH_LEVEL_NAMES)],
        push_step=int(rng.integers(lo, hi + 1)),
        phase=round(float(rng.uniform(0.0, 1.0)), 4),
        direction=round(float(rng.uniform(-space.direction_spread_deg, space.direction_spread_deg)), 3),
        jitter=round(float(rng.uniform(*space.level_jitter)), 4),
        sensors=space.sensors,
    )


def draw_trials(kind: str, dataset_seed: int, n: int, space: TrialSpace | None = None) -> list[Trial]:
    return [draw_trial(kind, dataset_seed, i, space) for i in range(n)]
