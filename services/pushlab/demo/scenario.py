"""The demo's scenario: the normal gait pushed from behind at each level, then a crouch gait pushed once."""

from __future__ import annotations

from dataclasses import dataclass

from pushlab.config import DEFAULT_GAIT, PUSH_LEVEL_NAMES
from pushlab.vocabulary import Clock, PushLevel

ROBOT = "walker"
PUSH_TIME_S = 2.5  # during the second walking step
FROM_BEHIND_DEG = 0.0  # the push acts forward, i.e. the ball comes from behind
STEPS = 6
CROUCH_GAIT = "crouch2"
CROUCH_LEVEL = PushLevel.MEDIUM


@dataclass(frozen=True)
class DemoEpisode:
    name: str
    gait: str
    level: str
    steps: int = STEPS
    push_time_s: float = PUSH_TIME_S
    angle_deg: float = FROM_BEHIND_DEG
    seed: int = 0

    def start_request(self) -> dict:
        """The sim's ``control/start`` request for this episode (lockstep)."""
        push = {"level": self.level, "time_s": self.push_time_s, "angle_deg": self.angle_deg}
        return {"gait": self.gait, "steps": self.steps, "seed": self.seed, "pushes": [push], "clock": Clock.LOCKSTEP}


def scenario(levels: tuple[str, ...] = PUSH_LEVEL_NAMES, steps: int = STEPS, crouch: bool = True) -> list[DemoEpisode]:
    """One normal-gait episode per level, then (``crouch``) one crouch-gait episode."""
    for lvl in levels:
        if lvl not in PUSH_LEVEL_NAMES:
            raise ValueError(f"unknown push level {lvl!r}; one of {list(PUSH_LEVEL_NAMES)}")
    eps = [DemoEpisode(f"{DEFAULT_GAIT}-{lvl}", DEFAULT_GAIT, lvl, steps) for lvl in levels]
    if crouch:
        eps.append(DemoEpisode(f"{CROUCH_GAIT}-{CROUCH_LEVEL}", CROUCH_GAIT, CROUCH_LEVEL, steps))
    return eps
