"""`pushlab walk`'s arguments: both push forms built as PushSpec and validated by PushSpec.validate."""

from __future__ import annotations

import argparse
import json

import pytest

from pushlab import cli
from pushlab.vocabulary import PushMode, SensorProfile, StrategySet
from pushlab.walk_cli import add_episode_arguments, config_from_args, parse_push
from pushlab.world.pushes import PushSpec


@pytest.mark.parametrize(
    ("text", "spec"),
    [
        ("medium@2.4:90", PushSpec("medium", 2.4, 90.0)),
        ("low@1.5", PushSpec("low", 1.5, 0.0)),
        ("medium-high@2:-45", PushSpec("medium-high", 2.0, -45.0)),
        ("12.5Ns@2.4:90", PushSpec(PushMode.IMPULSE, 2.4, 90.0, impulse_ns=12.5)),
        ("3ns@0.5", PushSpec(PushMode.IMPULSE, 0.5, 0.0, impulse_ns=3.0)),
        ("1e1Ns@1:180", PushSpec(PushMode.IMPULSE, 1.0, 180.0, impulse_ns=10.0)),
    ],
)
def test_level_and_exact_impulse_pushes_parse_to_push_specs(text, spec):
    assert parse_push(text) == spec


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("huge@1", "unknown push level"),
        ("impulse@1", "unknown push level"),  # an exact impulse is written with its size in N s
        ("0Ns@1", "impulse_ns must be in"),
        ("900Ns@1", "impulse_ns must be in"),
        ("low@1:400", "angle_deg must be in"),
        ("low@99999", "time_s must be in"),
        ("1.2.3Ns@1", "could not convert"),
        ("low", "LEVEL@T_SECONDS"),
        ("12.5N@1", "LEVEL@T_SECONDS"),
    ],
)
def test_a_bad_push_is_refused_with_the_validators_reason(text, reason):
    with pytest.raises(argparse.ArgumentTypeError, match=reason):
        parse_push(text)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(exit_on_error=False)
    add_episode_arguments(p)
    return p


def test_episode_arguments_build_an_episode_config():
    args = _parser().parse_args(["--gait", "crouch2", "--push", "low@2", "--push", "4Ns@3:90", "--strategies",
                                 "ankle+hip"])
    cfg = config_from_args(args)
    assert cfg.gait == "crouch2" and cfg.strategies == StrategySet.ANKLE_HIP
    assert [p.mode for p in cfg.pushes] == [PushMode.BALL, PushMode.IMPULSE]
    defaults = config_from_args(_parser().parse_args([]))
    assert defaults.strategies == StrategySet.ANKLE_HIP_STEP and defaults.steps == 10 and defaults.pushes == []
    assert defaults.sensors == SensorProfile.REALISTIC
    assert config_from_args(_parser().parse_args(["--sensors", "ideal"])).sensors == SensorProfile.IDEAL


def test_every_command_that_runs_episodes_takes_the_sensor_profile():
    parser = cli.build_parser()
    for argv in (["walk"], ["boundary"], ["dataset", "generate", "--kind", "gait", "--out", "x"],
                 ["serve", "sim", "--robot", "r1"]):
        assert parser.parse_args(argv).sensors == "realistic", argv
        assert parser.parse_args([*argv, "--sensors", "ideal"]).sensors == "ideal", argv
    with pytest.raises(SystemExit):
        parser.parse_args(["walk", "--sensors", "perfect"])


def test_strategy_choices_are_the_strategy_sets():
    action = next(a for a in _parser()._actions if a.dest == "strategies")
    assert list(action.choices) == [s.value for s in StrategySet]


def test_a_short_walk_with_an_exact_impulse_through_the_cli(capsys):
    assert cli.main(["walk", "--steps", "3", "--push", "6Ns@1.6:90", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    (p,) = s["pushes"]
    assert (p["level"], p["mode"], p["angle_deg"]) == ("impulse", "impulse", 90.0)
    assert p["impulse_ns"] == pytest.approx(6.0, rel=1e-9)
    assert p["time_s"] == pytest.approx(1.6, abs=1e-9)
    assert p["delta_v_mps"] > 0.05 and len(s["trajectory_sha256"]) == 64
    assert s["sensors"] == "realistic" and set(s["estimation"]) >= {"com_vel_rms_mps", "orientation_rms_rad"}


def test_sweeps_run_on_every_core_by_default():
    from pushlab.config import every_core

    parser = cli.build_parser()
    for argv in (["boundary"], ["dataset", "generate", "--kind", "gait", "--out", "x"], ["demo"]):
        assert parser.parse_args(argv).workers == every_core(), argv
    assert parser.parse_args(["map", "--out", "x"]).workers is None  # resolved to every_core() where the map runs
