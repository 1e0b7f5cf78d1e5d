"""Episodes: one walk of the robot with its pushes, in-process and deterministic.

``Episode`` wires the plant (``World``) and the controller core without IPC. The sim worker runs
the same ``World`` and ``EpisodeLogger`` against a controller reached over Zenoh, so an episode
gives the same ``trajectory_sha256`` either way.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from pushlab.config import CONTROL_HZ, GAITS, PHYSICS_HZ
from pushlab.control.controller import WalkingController, WalkingOptions
from pushlab.control.recovery.strategies import STRATEGY_RANK
from pushlab.state import JointCommand, RobotState
from pushlab.world.physics import World, ZmpMeasurement
from pushlab.world.pushes import PushSpec

STRATEGY_SETS: tuple[str, ...] = ("none", "ankle", "ankle+hip", "ankle+hip+step")
#: Extra simulated time after the plan ends (the robot must stand still through it).
SETTLE_AFTER_PLAN_S = 0.0
HASHED_FIELDS: tuple[str, ...] = ("q", "qd", "base_pos", "base_quat", "com", "com_vel")


@dataclass
class EpisodeConfig:
    gait: str = "normal"
    steps: int = 10
    speed: float | None = None  # m/s; the gait's default when None
    seed: int = 0
    control_hz: int = CONTROL_HZ
    pushes: list[PushSpec] = field(default_factory=list)
    strategies: str = "ankle+hip+step"

    def __post_init__(self) -> None:
        self.pushes = [p if isinstance(p, PushSpec) else PushSpec(**p) for p in self.pushes]
        self.validate()

    def validate(self) -> None:
        if self.gait not in GAITS:
            raise ValueError(f"unknown gait {self.gait!r}; one of {sorted(GAITS)}")
        if not (isinstance(self.steps, int) and 0 <= self.steps <= 1000):
            raise ValueError("steps must be an integer in [0, 1000]")
        if self.speed is not None and not (math.isfinite(self.speed) and 0.0 <= self.speed <= 0.6):
            raise ValueError("speed must be in [0, 0.6] m/s")
        if self.control_hz <= 0 or PHYSICS_HZ % self.control_hz:
            raise ValueError(f"control_hz must divide {PHYSICS_HZ}")
        if self.strategies not in STRATEGY_SETS:
            raise ValueError(f"unknown strategy set {self.strategies!r}; one of {list(STRATEGY_SETS)}")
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


def make_world(cfg: EpisodeConfig, controller: WalkingController | None = None) -> tuple[World, RobotState]:
    """The plant for an episode, reset to the controller's initial pose with the pushes scheduled."""
    controller = controller or make_controller(cfg)
    world = World(control_hz=cfg.control_hz)
    state = world.reset(controller.initial_pose(), seed=cfg.seed)
    for p in cfg.pushes:
        world.schedule_push(p)
    return world, state


class EpisodeLogger:
    """Per-tick log of an episode and its summary (shared by the in-process runner and the sim)."""

    def __init__(self, cfg: EpisodeConfig):
        self.cfg = cfg
        self.rows: dict[str, list] = {
            k: []
            for k in (
                "t",
                "q",
                "qd",
                "base_pos",
                "base_quat",
                "com",
                "com_vel",
                "accel",
                "gyro",
                "foot_force",
                "zmp",
                "zmp_ref",
                "capture_point",
                "margin",
                "safe_margin",
                "region",
                "strategy",
                "support",
                "steps_completed", "recovery_steps", "cp_margin",
            )
        }
        self._hash = hashlib.sha256()

    def record(self, state: RobotState, cmd: JointCommand | None, meas: ZmpMeasurement) -> None:
        r = self.rows
        r["t"].append(state.t)
        for k in ("q", "qd", "base_pos", "base_quat", "com", "com_vel", "accel", "gyro", "foot_force"):
            r[k].append(getattr(state, k))
        r["zmp"].append(state.zmp if state.zmp is not None else [math.nan, math.nan])
        r["zmp_ref"].append(cmd.zmp_ref if cmd is not None else [math.nan, math.nan])
        r["capture_point"].append(meas.capture_point)
        r["margin"].append(math.nan if meas.margin is None else meas.margin)
        r["safe_margin"].append(math.nan if meas.safe_margin is None else meas.safe_margin)
        r["region"].append(meas.region)
        r["strategy"].append(cmd.strategy if cmd is not None else "none")
        r["support"].append(cmd.support if cmd is not None else "double")
        r["steps_completed"].append(cmd.steps_completed if cmd is not None else 0)
        r["recovery_steps"].append(cmd.recovery_steps if cmd is not None else 0)
        r["cp_margin"].append(math.nan if meas.cp_margin is None else meas.cp_margin)
        for k in HASHED_FIELDS:
            self._hash.update(np.asarray(getattr(state, k), dtype=np.float64).tobytes())

    @property
    def trajectory_sha256(self) -> str:
        return self._hash.hexdigest()

    def log(self) -> dict[str, np.ndarray]:
        out = {}
        for k, v in self.rows.items():
            out[k] = np.asarray(v, dtype=object if k in ("region", "strategy", "support") else float)
            if k in ("region", "strategy", "support"):
                out[k] = out[k].astype(str)
        out["steps_completed"] = out["steps_completed"].astype(int)
        out["recovery_steps"] = out["recovery_steps"].astype(int)
        return out

    def push_outcomes(self, log: dict, pushes: list, fell: bool) -> list[dict]:
        records = [p.to_dict() if hasattr(p, "to_dict") else dict(p) for p in pushes]
        out = []
        for i, p in enumerate(records):
            t_next = records[i + 1]["time_s"] if i + 1 < len(records) else math.inf
            out.append(_push_outcome(log, p, t_next, fell, self.cfg.steps))
        return out

    def summary(self, pushes: list, fell: bool, wall_time_s: float, extra: dict | None = None) -> dict:
        log = self.log()
        after = log["steps_completed"] >= 1  # ticks after the first step
        safe = log["safe_margin"][after]
        margin = log["margin"][after]
        err = log["zmp"][after] - log["zmp_ref"][after]
        valid = np.all(np.isfinite(err), axis=1)
        com = log["com"]
        out = {
            "gait": self.cfg.gait,
            "speed_mps": self.cfg.resolved_speed,
            "steps_planned": self.cfg.steps,
            "seed": self.cfg.seed,
            "control_hz": self.cfg.control_hz,
            "strategies": self.cfg.strategies,
            "fell": bool(fell),
            "steps_completed": int(log["steps_completed"][-1]) if len(com) else 0,
            "sim_time_s": float(log["t"][-1]) if len(com) else 0.0,
            "wall_time_s": float(wall_time_s),
            "distance_m": float(np.hypot(*(com[-1, :2] - com[0, :2]))) if len(com) else 0.0,
            "zmp_in_support_ratio": float(np.mean(np.nan_to_num(safe, nan=-1.0) >= 0.0))
            if len(safe)
            else 0.0,
            "zmp_margin_min_m": float(np.nanmin(margin)) if np.any(np.isfinite(margin)) else None,
            "zmp_tracking_rms_m": float(np.sqrt(np.mean(np.sum(err[valid] ** 2, axis=1))))
            if valid.any()
            else None,
            "pushes": self.push_outcomes(log, pushes, fell),
            "trajectory_sha256": self.trajectory_sha256,
        }
        if extra:
            out.update(extra)
        return out


def _push_outcome(log: dict, push: dict, t_next: float, fell: bool, steps_planned: int) -> dict:
    """What the controller did about one push: strongest strategy, steps, margin, recovered."""
    window = (log["t"] >= push["time_s"]) & (log["t"] < t_next)
    strategies = [s for s in log["strategy"][window] if s in STRATEGY_RANK]
    strongest = max(strategies, key=STRATEGY_RANK.get, default="walk")
    steps = log["recovery_steps"][window]
    margin = log["cp_margin"][window]
    out = dict(push)
    out["strategy"] = "ankle" if strongest == "walk" else strongest  # the ankles always act
    out["steps_taken"] = int(steps[-1] - steps[0]) if len(steps) else 0
    out["recovered"] = bool(not fell and log["steps_completed"][-1] >= steps_planned)
    out["capture_point_margin_m"] = float(np.nanmin(margin)) if np.any(np.isfinite(margin)) else None
    return out


@dataclass
class EpisodeResult:
    summary_dict: dict
    log: dict[str, np.ndarray]

    def summary(self) -> dict:
        return self.summary_dict


class EpisodeSim:
    """The plant's side of an episode: world and logger, stepped by commands.

    The one place that fixes the order of world operations and log rows (measure and log the
    first state; then per command: step, measure, log; end on a fall or a finished plan), shared
    by the in-process ``Episode`` and the sim worker, so both give the same ``trajectory_sha256``.
    A state's row is logged lazily (``flush``): the sim worker sends the state first and logs it
    while the controller computes.
    """

    def __init__(self, cfg: EpisodeConfig, controller: WalkingController | None = None):
        self.cfg = cfg
        self.world, self.state = make_world(cfg, controller)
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
    def state(self) -> RobotState:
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

    def run(self) -> EpisodeResult:
        while self.tick():
            pass
        return EpisodeResult(self.plant.summary(), self.plant.logger.log())


def run_episode(cfg: EpisodeConfig, push_level_policy=None) -> EpisodeResult:
    return Episode(cfg, push_level_policy).run()


__all__ = [
    "STRATEGY_SETS",
    "Episode",
    "EpisodeConfig",
    "EpisodeLogger",
    "EpisodeSim",
    "EpisodeResult",
    "PushSpec",
    "make_controller",
    "make_world",
    "run_episode",
]
