"""The configuration of an episode and its one validator (each push by ``PushSpec.validate``)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

from pushlab.config import CONTROL_HZ, DEFAULT_GAIT, GAITS, PHYSICS_HZ
from pushlab.vocabulary import SensorProfile, StrategySet
from pushlab.world.pushes import PushSpec

#: Bounds of an episode (the controller's plan): steps, and walking speed in m/s.
MAX_STEPS = 1000
MAX_SPEED_MPS = 0.6


@dataclass
class EpisodeConfig:
    """One walk: gait, plan length, speed, seed, control rate, pushes, allowed strategies, sensors."""

    gait: str = DEFAULT_GAIT
    steps: int = 10
    speed: float | None = None  # m/s; the gait's default when None
    seed: int = 0
    control_hz: int = CONTROL_HZ
    pushes: list[PushSpec] = field(default_factory=list)
    strategies: str = StrategySet.ANKLE_HIP_STEP
    sensors: str = SensorProfile.REALISTIC

    def __post_init__(self) -> None:
        self.pushes = [p if isinstance(p, PushSpec) else PushSpec(**p) for p in self.pushes]
        self.validate()

    def validate(self) -> None:
        """Raise ``ValueError`` with the reason unless this is an episode the lab can run."""
        if self.gait not in GAITS:
            raise ValueError(f"unknown gait {self.gait!r}; one of {sorted(GAITS)}")
        if isinstance(self.steps, bool) or not (isinstance(self.steps, int) and 0 <= self.steps <= MAX_STEPS):
            raise ValueError(f"steps must be an integer in [0, {MAX_STEPS}]")
        if self.speed is not None and not (math.isfinite(self.speed) and 0.0 <= self.speed <= MAX_SPEED_MPS):
            raise ValueError(f"speed must be in [0, {MAX_SPEED_MPS}] m/s")
        if self.control_hz <= 0 or PHYSICS_HZ % self.control_hz:
            raise ValueError(f"control_hz must divide {PHYSICS_HZ}")
        if self.strategies not in StrategySet.__members__.values():
            raise ValueError(f"unknown strategy set {self.strategies!r}; one of {[str(s) for s in StrategySet]}")
        if self.sensors not in SensorProfile.__members__.values():
            raise ValueError(f"unknown sensor profile {self.sensors!r}; one of {[str(s) for s in SensorProfile]}")
        for p in self.pushes:
            p.validate()

    @property
    def resolved_speed(self) -> float:
        return GAITS[self.gait].default_speed if self.speed is None else float(self.speed)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["pushes"] = [p.to_dict() for p in self.pushes]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> EpisodeConfig:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown episode fields: {sorted(unknown)}")
        return cls(**d)


__all__ = ["MAX_SPEED_MPS", "MAX_STEPS", "EpisodeConfig"]
