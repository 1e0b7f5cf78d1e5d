"""Episodes: one walk of the robot with its pushes, in-process and deterministic.

``Episode`` wires the plant (``World``) and the controller core without IPC. The sim worker runs
the same ``EpisodeSim`` (world and ``EpisodeLogger``) against a controller reached over Zenoh, so
an episode gives the same ``trajectory_sha256`` either way.

``EpisodeConfig`` lives in ``pushlab.episode.config`` and ``EpisodeLogger`` in
``pushlab.episode.log``; both are re-exported here for the importers of this module.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pushlab.control.controller import WalkingController, WalkingOptions
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.estimation import EstimationScore
from pushlab.episode.log import HASHED_FIELDS, EpisodeLogger
from pushlab.state import JointCommand, SensorReadings
from pushlab.vocabulary import Strategy
from pushlab.world.measurement import ZmpMeasurement
from pushlab.world.physics import World
from pushlab.world.pushes import PushSpec
from pushlab.world.truth import GroundTruth


def make_controller(cfg: EpisodeConfig, push_level_policy=None) -> WalkingController:
    """The controller core for an episode (the same object the controller service runs).

    ``push_level_policy`` (impact m/s -> push level) lets a classifier choose the strategy.
    """
    return WalkingController(
        cfg.gait,
        steps=cfg.steps,
        speed=cfg.resolved_speed,
        control_hz=cfg.control_hz,
        options=WalkingOptions(strategies=cfg.strategies, push_level_policy=push_level_policy),
    )


def make_world(cfg: EpisodeConfig, controller: WalkingController | None = None) -> tuple[World, SensorReadings]:
    """The plant for an episode, reset to the controller's initial pose with the pushes scheduled."""
    controller = controller or make_controller(cfg)
    world = World(control_hz=cfg.control_hz, sensors=cfg.sensors)
    state = world.reset(controller.initial_pose(), seed=cfg.seed)
    for p in cfg.pushes:
        world.schedule_push(p)
    return world, state


@dataclass(frozen=True)
class EarlyStop:
    """Stop an episode as soon as its pushes' outcome is known (the sweeps' option; off by default).

    A fall ends every episode anyway. Short of one, the episode stops once every push has been
    delivered and the controller has since completed ``steps`` whole footsteps (the one under way
    when the push ended does not count) and is walking again (no recovery under way): the stopped
    summary says ``stopped_early`` and counts its pushes recovered. An episode that reaches
    neither runs to the end of its plan as usual.
    """

    steps: int = 4

    def __post_init__(self) -> None:
        if self.steps < 1:
            raise ValueError("EarlyStop.steps must be >= 1")


class StopWatch:
    """Watches an episode for its ``EarlyStop``: the footsteps completed since the last push ended
    (in-process here, and in the sim worker for a start request with ``stop_steps``)."""

    def __init__(self, rule: EarlyStop, pushes: int):
        self.rule = rule
        self.pushes = pushes
        self.base: int | None = None  # the count of steps from which the whole footsteps after the push count

    def reached(self, plant: EpisodeSim) -> bool:
        cmd = plant.last_command
        if cmd is None or plant.finished() or len(plant.pushes) < self.pushes:
            return False
        if self.base is None:
            self.base = cmd.steps_completed + 1  # the footstep under way is not a whole one after the push
        return cmd.steps_completed - self.base >= self.rule.steps and cmd.strategy == Strategy.WALK


def mark_stopped_early(summary: dict) -> dict:
    """The summary of an episode its ``StopWatch`` ended: ``stopped_early``, every push recovered
    (walking again, ``EarlyStop.steps`` footsteps after the pushes)."""
    summary["stopped_early"] = True
    for push in summary["pushes"]:
        push["recovered"] = True
    return summary


@dataclass
class EpisodeResult:
    """A finished in-process episode: its summary and its per-tick log (``EpisodeLogger.log()``)."""

    summary_dict: dict
    log: dict[str, np.ndarray]
    stopped_early: bool = False  # ended by an ``EarlyStop`` (walking again after its pushes)

    def summary(self) -> dict:
        return self.summary_dict


class EpisodeSim:
    """The plant's side of an episode: world and logger, stepped by commands.

    The one place that fixes the order of world operations and log rows (measure and log the
    first state; then per command: step, measure, log; end on a fall or a finished plan), shared
    by the in-process ``Episode`` and the sim worker, so both give the same ``trajectory_sha256``.
    ``state`` is what the controller receives (the sensors' readings); ``truth`` the plant's
    exact state, for the log and the scores only. A state's row is logged lazily (``flush``):
    the sim worker sends the readings first and logs the row when their answer arrives.
    """

    def __init__(self, cfg: EpisodeConfig, controller: WalkingController | None = None):
        self.cfg = cfg
        self.world, self.state = make_world(cfg, controller)
        self.logger = EpisodeLogger(cfg)
        self.estimation = EstimationScore()
        self.dt = 1.0 / cfg.control_hz
        self.stand_q = list(self.truth.q)
        self._pending: JointCommand | None = None  # the command that produced self.state
        self._meas: ZmpMeasurement | None = None
        self._logged = False
        self.fell = False
        self.done = False
        self.wall_start: float | None = None

    @property
    def truth(self) -> GroundTruth:
        return self.world.truth()

    def measurement(self) -> ZmpMeasurement:
        """``World.measure()`` of the current state (taken once per state)."""
        if self._meas is None:
            self._meas = self.world.measure()
        return self._meas

    def flush(self, answer: JointCommand | None = None) -> None:
        """Log the current state's row (truth, readings, the command that produced it, the
        measurement, and the estimate of ``answer``, the command computed from these readings)."""
        if not self._logged:
            self.logger.record(self.truth, self.state, self._pending, self.measurement(), answer)
            self._logged = True

    def step(self, cmd: JointCommand) -> SensorReadings:
        """One control period under ``cmd``; ends the episode on a fall or when ``cmd.done``."""
        if self.wall_start is None:
            self.wall_start = time.perf_counter()
        if cmd.strategy != Strategy.HOLD:  # the sim's own hold carries no fresh estimate
            self.estimation.add(self.truth, cmd)
        self.flush(cmd)
        self.state = self.world.step(cmd)
        self._pending, self._meas, self._logged = cmd, None, False
        if self.world.fallen:
            self.fell = True
        elif cmd.done:
            self.done = True
        if self.finished():
            self.flush()
        return self.state

    def finished(self) -> bool:
        return self.fell or self.done

    @property
    def last_command(self) -> JointCommand | None:
        """The command that produced the current state (None before the first)."""
        return self._pending

    def summary(self, extra: dict | None = None) -> dict:
        self.flush()
        self.logger.measure_pending()  # the deferred measurement columns, computed now: inside the wall time
        wall = 0.0 if self.wall_start is None else time.perf_counter() - self.wall_start
        extra = {"estimation": self.estimation.summary(), **(extra or {})}
        return self.logger.summary(self.world.pushes, self.fell, wall, extra)

    def body_poses(self) -> dict:
        return {name: {"pos": list(p), "quat": list(q)} for name, (p, q) in self.world.body_poses().items()}

    @property
    def pushes(self) -> list:
        return self.world.pushes


class Episode:
    """An in-process episode: ``tick()`` runs one control period; ``run()`` runs to the end."""

    def __init__(self, cfg: EpisodeConfig, push_level_policy=None):
        self.cfg = cfg
        self.controller = make_controller(cfg, push_level_policy)
        self.plant = EpisodeSim(cfg, self.controller)

    @property
    def world(self) -> World:
        return self.plant.world

    @property
    def state(self) -> SensorReadings:
        return self.plant.state

    @property
    def logger(self) -> EpisodeLogger:
        self.plant.flush()
        return self.plant.logger

    @property
    def fell(self) -> bool:
        return self.plant.fell

    @property
    def finished(self) -> bool:
        return self.plant.finished()

    def tick(self) -> bool:
        """One control period; False once the episode has ended (plan done or fallen)."""
        if self.plant.finished():
            return False
        self.plant.step(self.controller.step(self.plant.state))
        return not self.plant.finished()

    def run(self, stop: EarlyStop | None = None) -> EpisodeResult:
        """Run to the end of the plan or a fall; with ``stop``, also until its rule is reached."""
        watch = None if stop is None else StopWatch(stop, len(self.cfg.pushes))
        stopped = False
        while self.tick():
            if watch is not None and watch.reached(self.plant):
                stopped = True
                break
        summary = self.plant.summary()
        if stopped:
            mark_stopped_early(summary)
        return EpisodeResult(summary, self.plant.logger.log(), stopped)


def run_episode(cfg: EpisodeConfig, push_level_policy=None, stop: EarlyStop | None = None) -> EpisodeResult:
    """The episode of ``cfg`` run in-process (to its end, or until ``stop``'s rule is reached)."""
    return Episode(cfg, push_level_policy).run(stop)


__all__ = [
    "HASHED_FIELDS",
    "EarlyStop",
    "Episode",
    "EpisodeConfig",
    "EpisodeLogger",
    "EpisodeResult",
    "EpisodeSim",
    "PushSpec",
    "StopWatch",
    "make_controller",
    "make_world",
    "mark_stopped_early",
    "run_episode",
]
