"""The sim worker's view of the core: one episode's world and logger, stepped by commands.

It performs exactly the world operations of the in-process ``pushlab.episode.Episode`` in the
same order (``step``, ``measure``, ``step``, ...) and feeds ``EpisodeLogger`` the same rows, so
both give the same ``trajectory_sha256``. The one difference is *when*: the measurement and log
row of a new state are taken after that state has been sent to the controller (``flush``), so
they overlap the controller's computation.
"""

from __future__ import annotations

import time

from pushlab.episode import EpisodeConfig, EpisodeLogger, make_world
from pushlab.state import JointCommand, RobotState
from pushlab.world import ZmpMeasurement


class Plant:
    def __init__(self, cfg: EpisodeConfig):
        self.cfg = cfg
        self.world, self.state = make_world(cfg)
        self.logger = EpisodeLogger(cfg)
        self.dt = 1.0 / cfg.control_hz
        self.stand_q = list(self.state.q)
        self._pending: JointCommand | None = None  # the command that produced self.state
        self._meas: ZmpMeasurement | None = None
        self._logged = False
        self.fell = False
        self.done = False
        self.wall_start: float | None = None
        self.flush()

    def measurement(self) -> ZmpMeasurement:
        """``World.measure()`` of the current state (taken once per state)."""
        if self._meas is None:
            self._meas = self.world.measure()
        return self._meas

    def flush(self) -> None:
        """Log the current state's row (state, the command that produced it, measurement)."""
        if not self._logged:
            self.logger.record(self.state, self._pending, self.measurement())
            self._logged = True

    def step(self, cmd: JointCommand) -> RobotState:
        """One control period under ``cmd``; ends the episode on a fall or when ``cmd.done``."""
        if self.wall_start is None:
            self.wall_start = time.perf_counter()
        self.flush()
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

    def summary(self, extra: dict | None = None) -> dict:
        self.flush()
        wall = 0.0 if self.wall_start is None else time.perf_counter() - self.wall_start
        return self.logger.summary(self.world.pushes, self.fell, wall, extra)

    def body_poses(self) -> dict:
        return {name: {"pos": list(p), "quat": list(q)} for name, (p, q) in self.world.body_poses().items()}

    @property
    def pushes(self) -> list:
        return self.world.pushes
