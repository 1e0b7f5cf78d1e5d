"""`pushlab map --controller-connect` and `pushlab serve controller --strategies` without services:
the options, the clear errors (no measurement starts), a trial's start request with its early stop,
the sim's early stop rule, and the controller built with the overriding strategy set."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass, field

import pytest

from pushlab import cli
from pushlab.analysis.boundary import Probe
from pushlab.controller.dispatch import default_factory, with_strategies
from pushlab.episode.runner import EarlyStop, StopWatch
from pushlab.map_remote import RemoteCells, RemoteMapError, serving_controllers, trial_request
from pushlab.sim.run import EpisodeRun
from pushlab.state import JointCommand
from pushlab.transport.requests import ControlRequestError, parse_request
from pushlab.transport.zenoh_config import free_port, loopback_endpoint
from pushlab.vocabulary import Strategy, StrategySet

TINY = ["map", "--directions", "1", "--phases", "1", "--out", "unused"]


def _json(obj: dict) -> bytes:
    return json.dumps(obj).encode()


def _main(argv: list[str]) -> tuple[int, str]:
    """``cli.main(argv)``: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(argv)
    return code, err.getvalue()


def test_the_map_names_the_options_that_exclude_each_other(tmp_path):
    code, err = _main([*TINY, "--controller-connect", "tcp/127.0.0.1:7447", "--dask-scheduler", "tcp://x:1"])
    assert code == 2 and "--controller-connect and --dask-scheduler exclude each other" in err
    code, err = _main([*TINY, "--controller-connect", " "])
    assert code == 2 and "--controller-connect needs an endpoint" in err
    assert not (tmp_path / "unused").exists()


def test_nothing_at_the_endpoint_is_a_clear_error_before_any_measurement(tmp_path):
    endpoint = loopback_endpoint(free_port())  # nothing listens there
    code, err = _main(["map", "--directions", "1", "--phases", "1", "--out", str(tmp_path / "m"),
                       "--controller-connect", endpoint])
    assert code == 2
    assert f"pushlab map: nothing answers at {endpoint}" in err
    assert not (tmp_path / "m").exists()
    with pytest.raises(RemoteMapError, match="nothing answers"), RemoteCells(endpoint, "realistic", 1):
        pass


def test_the_controller_takes_a_strategy_set():
    parser = cli.build_parser()
    args = parser.parse_args(["serve", "controller", "--all", "--strategies", "none"])
    assert args.strategies == StrategySet.NONE
    assert parser.parse_args(["serve", "controller", "--all"]).strategies is None  # the episode's own
    with pytest.raises(SystemExit), contextlib.redirect_stderr(io.StringIO()):
        parser.parse_args(["serve", "controller", "--strategies", "ankle+step"])
    code, err = _main(["serve", "controller", "--core", "echo", "--strategies", "none"])
    assert code == 2 and "--strategies needs the walking core" in err


def test_with_strategies_overrides_the_episodes_strategy_set():
    seen = []
    build = with_strategies(lambda config: seen.append(config) or "core", StrategySet.NONE.value)
    config = {"gait": "normal", "steps": 4, "strategies": StrategySet.ANKLE_HIP_STEP.value}
    assert build(config) == "core"
    assert seen == [{**config, "strategies": StrategySet.NONE.value}]
    assert config["strategies"] == StrategySet.ANKLE_HIP_STEP.value  # the state's config is not changed
    core = with_strategies(default_factory, StrategySet.NONE.value)(config)
    assert core.supervisor.allowed == StrategySet.NONE.allowed == frozenset()


def test_a_trial_asks_the_sim_for_the_probes_episode_and_early_stop():
    probe = Probe("normal", StrategySet.ANKLE_HIP_STEP, 2.0, 180.0, steps=6, stop_steps=2)
    req = trial_request(probe, 12.5)
    assert req["stop_steps"] == 2 and req["clock"] == "lockstep" and req["steps"] == 6
    assert req["pushes"] == [{"level": "impulse", "time_s": 2.0, "angle_deg": 180.0, "impulse_ns": 12.5}]
    start = parse_request("start", _json(req))
    assert start.stop_steps == 2
    assert "stop_steps" not in start.episode_config().to_dict()
    no_stop = trial_request(Probe("normal", StrategySet.NONE, 2.0, 0.0, stop_steps=None), 5.0)
    assert "stop_steps" not in no_stop
    for bad in (0, "2", 1.5, 1001):
        with pytest.raises(ControlRequestError, match="stop_steps"):
            parse_request("start", _json({**req, "stop_steps": bad}))


@dataclass
class _Plant:
    """What ``StopWatch`` reads of a plant: the last command, the pushes measured, the end."""

    last_command: JointCommand | None = None
    pushes: list = field(default_factory=list)
    ended: bool = False
    fell: bool = False

    def finished(self) -> bool:
        return self.ended

    def summary(self, extra: dict) -> dict:
        return {"pushes": [{"recovered": False}], **extra}


def _cmd(steps: int, strategy: str = Strategy.WALK) -> JointCommand:
    z = [0.0] * 12
    return JointCommand(seq=0, q_des=z, qd_des=z, kp=z, kd=z, tau_ff=z, strategy=strategy, steps_completed=steps)


def test_the_sims_early_stop_is_the_in_process_rule():
    plant = _Plant()
    run = EpisodeRun("r1", {"gait": "normal", "steps": 6, "pushes": []}, "lockstep", plant,
                     StopWatch(EarlyStop(2), pushes=1))
    assert not EpisodeRun("r1", {}, "lockstep", plant).stop_reached()  # no stop_steps: never
    plant.last_command = _cmd(2)
    assert not run.stop_reached()  # the push is not delivered yet
    plant.pushes.append("push")
    assert not run.stop_reached()  # the footsteps count from the one after the step under way (3)
    plant.last_command = _cmd(5, Strategy.STEP)
    assert not run.stop_reached()  # two whole footsteps, but still recovering
    plant.last_command = _cmd(5)
    assert run.stop_reached() and run.end_reason() == "stopped early"
    assert run.summary({"end_reason": run.end_reason()}) == {
        "pushes": [{"recovered": True}], "end_reason": "stopped early", "stopped_early": True}
    plant.ended = True
    assert not run.stop_reached()  # an episode that ended (a fall, its plan done) ends as such
    assert run.end_reason() == "done" and run.summary({"end_reason": "done"})["pushes"] == [{"recovered": False}]
    plant.fell = True
    assert run.end_reason() == "fell"


class _Live:
    """A zenoh session's ``liveliness().get`` answering with fixed token keys."""

    def __init__(self, keys: list[str]):
        self.keys = keys

    def liveliness(self):
        return self

    def get(self, selector, timeout):  # noqa: ARG002
        @dataclass
        class Ok:
            key_expr: str

        @dataclass
        class Reply:
            ok: Ok | None

        return [Reply(Ok(k)) for k in self.keys] + [Reply(None)]


def test_the_controllers_serving_a_robot_from_their_tokens():
    session = _Live(["pushlab/@live/controller/aa/_all", "pushlab/@live/controller/bb/r1",
                     "pushlab/@live/controller/cc/r2", "pushlab/@live/sim/r1", "pushlab/@live/controller/aa/r2"])
    assert serving_controllers(session) == {"aa": None, "bb": "r1", "cc": "r2"}
    assert serving_controllers(session, "r1") == {"aa": None, "bb": "r1"}
    assert serving_controllers(session, "map-1") == {"aa": None}
