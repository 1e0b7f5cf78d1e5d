"""The episode configuration's one validator (each push through ``PushSpec.validate``)."""

from __future__ import annotations

import json

import pytest

from pushlab.config import GAITS
from pushlab.episode.config import MAX_SPEED_MPS, EpisodeConfig
from pushlab.vocabulary import PushMode, StrategySet
from pushlab.world.pushes import PushSpec


def test_defaults_are_valid_and_the_speed_defaults_to_the_gaits():
    cfg = EpisodeConfig()
    assert cfg.strategies == StrategySet.ANKLE_HIP_STEP
    assert cfg.resolved_speed == GAITS[cfg.gait].default_speed
    assert EpisodeConfig(speed=0.3).resolved_speed == 0.3


@pytest.mark.parametrize(
    ("kw", "reason"),
    [
        ({"gait": "skipping"}, "unknown gait"),
        ({"steps": -1}, "steps"),
        ({"steps": 2.5}, "steps"),
        ({"steps": 1001}, "steps"),
        ({"steps": True}, "steps"),
        ({"speed": MAX_SPEED_MPS + 0.01}, "speed"),
        ({"speed": float("nan")}, "speed"),
        ({"control_hz": 300}, "control_hz"),
        ({"control_hz": 0}, "control_hz"),
        ({"strategies": "hip+step"}, "unknown strategy set"),
    ],
)
def test_each_rule_refuses_with_its_reason(kw, reason):
    with pytest.raises(ValueError, match=reason):
        EpisodeConfig(**kw)


@pytest.mark.parametrize(
    "push",
    [
        {"level": "huge", "time_s": 1.0},
        {"level": "low", "time_s": -1.0},
        {"level": "impulse", "time_s": 1.0},  # an impulse push needs impulse_ns
        {"level": "impulse", "time_s": 1.0, "impulse_ns": 1e4},
        {"level": "low", "time_s": 1.0, "angle_deg": float("inf")},
    ],
)
def test_a_push_is_refused_by_the_push_validator(push):
    with pytest.raises(ValueError) as from_config:
        EpisodeConfig(pushes=[push])
    with pytest.raises(ValueError) as from_push:
        PushSpec(**push).validate()
    assert str(from_config.value) == str(from_push.value)


def test_level_and_exact_impulse_pushes_are_accepted_as_dicts_or_specs():
    cfg = EpisodeConfig(pushes=[{"level": "medium", "time_s": 2.0, "angle_deg": 90.0},
                                PushSpec(PushMode.IMPULSE, 2.5, impulse_ns=12.5)])
    assert all(isinstance(p, PushSpec) for p in cfg.pushes)
    assert [p.mode for p in cfg.pushes] == [PushMode.BALL, PushMode.IMPULSE]


def test_to_dict_round_trips_through_json_and_unknown_fields_are_refused():
    cfg = EpisodeConfig(gait="crouch2", steps=4, speed=0.2, seed=7, strategies="ankle+hip",
                        pushes=[PushSpec(PushMode.IMPULSE, 2.5, 45.0, impulse_ns=3.0)])
    back = EpisodeConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert back == cfg
    with pytest.raises(ValueError, match="unknown episode fields"):
        EpisodeConfig.from_dict({**cfg.to_dict(), "clock": "lockstep"})
