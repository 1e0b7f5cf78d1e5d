"""One episode as the sim worker runs it: the plant, its clock, its segments and its counters.

Pure bookkeeping, no Zenoh: the service loop (``service.py``) moves messages, this decides what
the plant does with them. The safe posture while no controller answers:

    joint targets ramp (smoothstep, ``HOLD_RAMP_S`` of sim time) from the last commanded targets
    to the episode's initial standing posture (both soles flat under the hips), with the last
    command's stiffness and damping (``HOLD_KP`` / ``HOLD_KD`` if there was none), zero velocity
    and feed-forward, strategy ``Strategy.HOLD``.

When a controller returns and the robot has settled in that posture (both feet loaded, COM
slower than ``SETTLED_SPEED``, or after ``SETTLE_MAX_S`` whatever its state), a new *segment*
starts: its plan begins at the midpoint of the feet, along their mean heading (``origin`` =
``[x, y, yaw]``), and walks the steps still to do.

The hold, the settling test and the new segment's origin read the plant's ground truth: they are
the sim's own safety fallback while no controller runs, not a controller (which sees only the
sensor readings, ``state``).
"""

from __future__ import annotations

import math
import time
import uuid
from collections import Counter
from dataclasses import dataclass, field, fields, replace
from enum import StrEnum

import numpy as np

from pushlab.episode.runner import EpisodeSim, StopWatch, mark_stopped_early
from pushlab.robot import NUM_JOINTS
from pushlab.state import JointCommand, SensorReadings
from pushlab.transport.messages import DropCounter, EndReason
from pushlab.vocabulary import Clock, Strategy, Support
from pushlab.world.truth import GroundTruth

__all__ = ["HOLD_RAMP_S", "EpisodeRun", "RunMode"]

HOLD_RAMP_S = 0.3
HOLD_KP = 3000.0
HOLD_KD = 30.0
SETTLED_SPEED = 0.05  # m/s of the COM (horizontal)
SETTLED_LOAD = 0.15  # each foot carries at least this fraction of the weight
SETTLE_MAX_S = 3.0  # sim time in the hold after which control is handed back anyway
HEALTH_OK = "ok"
HEALTH_DEGRADED = "degraded"
#: The estimate telemetry of a command (``JointCommand.est_*``).
ESTIMATE_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(JointCommand) if f.name.startswith("est_"))


class RunMode(StrEnum):
    """Where an episode run is (``status.state`` while it runs)."""

    WAITING = "waiting"  # for a controller to appear
    RUNNING = "running"  # a controller answers the states
    DEGRADED = "degraded"  # no controller answers: the safe posture is held


@dataclass
class EpisodeRun:
    """An episode the sim worker runs: its plant, clock, segments and counters."""

    robot: str
    config: dict  # EpisodeConfig.to_dict()
    clock: Clock
    plant: EpisodeSim
    early_stop: StopWatch | None = None  # the start request's early stop (``stop_steps``), if any
    id: str = field(default_factory=lambda: uuid.uuid4().hex[:12])
    mode: RunMode = RunMode.WAITING
    segment: int = 0
    origin: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # segment frame: x, y, yaw
    segment_config: dict = field(default_factory=dict)
    steps_offset: int = 0  # steps (and recovery steps) done before this segment
    recovery_offset: int = 0
    last_cmd: JointCommand | None = None
    last_cmd_segment: int = -1  # segment of the last command from a controller
    strategy: Strategy | None = None
    lease: tuple[int | None, str | None] = (None, None)  # (epoch, holder) this segment is driven under
    drops_at_start: Counter = field(default_factory=Counter)  # the worker's drop counts when it started
    # counters
    deadline_misses: int = 0
    consecutive_misses: int = 0
    late_commands: int = 0
    resends: int = 0
    handovers: int = 0
    degraded_events: int = 0
    degraded_s: float = 0.0
    degraded_since: float | None = None
    degrade_reason: str | None = None
    last_attempt: float = 0.0
    rtt_s: list[float] = field(default_factory=list)  # state sent -> its command taken
    transport_s: list[float] = field(default_factory=list)  # the same minus the controller's time
    pushes_published: int = 0
    ticks: int = 0
    phase_s: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])  # see tick_us
    wall_start: float = 0.0
    sent_at: float = 0.0  # wall time the current state was (last) sent
    next_tick: float = 0.0
    hold_from: list[float] | None = None
    hold_t0: float = 0.0

    def __post_init__(self) -> None:
        self.segment_config = dict(self.config)

    @property
    def state(self) -> SensorReadings:
        """The sensors' readings of the current tick (what the controller receives)."""
        return self.plant.state

    @property
    def truth(self) -> GroundTruth:
        """The plant's ground truth of the current tick (the safety fallback's own view)."""
        return self.plant.truth

    @property
    def period(self) -> float:
        return self.plant.dt

    def stop_reached(self) -> bool:
        """The early stop's rule holds after this tick (as ``Episode.run`` checks it in-process)."""
        return self.early_stop is not None and self.early_stop.reached(self.plant)

    def end_reason(self) -> EndReason | None:
        """Why the episode ends after this tick: a fall, its plan done, its early stop (None: it goes on)."""
        if self.plant.finished():
            return EndReason.FELL if self.plant.fell else EndReason.DONE
        return EndReason.STOPPED_EARLY if self.stop_reached() else None

    def summary(self, extra: dict) -> dict:
        """The plant's summary with ``extra``; an early-stopped one marked as ``Episode.run`` marks it."""
        summary = self.plant.summary(extra)
        return mark_stopped_early(summary) if extra.get("end_reason") == EndReason.STOPPED_EARLY else summary

    def steps_completed(self) -> int:
        return 0 if self.last_cmd is None else self.last_cmd.steps_completed

    # -- control from a controller ------------------------------------------------------------
    def adopt(self, cmd: JointCommand) -> JointCommand:
        """A controller's command in episode terms (steps counted over all segments)."""
        self.last_cmd_segment = self.segment
        if self.steps_offset or self.recovery_offset:
            cmd = replace(cmd, steps_completed=cmd.steps_completed + self.steps_offset,
                          recovery_steps=cmd.recovery_steps + self.recovery_offset)
        self.last_cmd = cmd
        self.consecutive_misses = 0
        return cmd

    def record_rtt(self, now: float, ctrl_us: float | None) -> None:
        """The round trip of the state last sent, and without the controller's own time."""
        rtt = now - self.sent_at
        self.rtt_s.append(rtt)
        if ctrl_us is not None:
            self.transport_s.append(rtt - 1e-6 * ctrl_us)

    def miss(self) -> JointCommand:
        """Realtime deadline missed: hold the previous command (or the safe posture)."""
        self.deadline_misses += 1
        self.consecutive_misses += 1
        return self.last_cmd if self.last_cmd is not None else self.safe_command()

    # -- degraded -----------------------------------------------------------------------------
    def degrade(self, reason: str, now: float) -> None:
        self.mode = RunMode.DEGRADED
        self.degraded_since = now
        self.degrade_reason = reason
        self.degraded_events += 1
        self.last_attempt = now
        self.hold_from = list(self.last_cmd.q_des) if self.last_cmd is not None else list(self.truth.q)
        self.hold_t0 = self.state.t

    def safe_command(self) -> JointCommand:
        stand = np.asarray(self.plant.stand_q)
        start = np.asarray(self.hold_from if self.hold_from is not None else stand)
        s = min(max((self.state.t - self.hold_t0) / HOLD_RAMP_S, 0.0), 1.0)
        w = s * s * (3.0 - 2.0 * s)
        q = start + (stand - start) * w
        last = self.last_cmd
        kp = last.kp if last is not None else [HOLD_KP] * NUM_JOINTS
        kd = last.kd if last is not None else [HOLD_KD] * NUM_JOINTS
        mid = self.feet_midpoint()
        # no estimator runs in the hold: the telemetry keeps the last controller's estimate
        held = {} if last is None else {k: getattr(last, k) for k in ESTIMATE_FIELDS}
        return JointCommand(
            seq=self.state.seq, q_des=[float(v) for v in q], qd_des=[0.0] * NUM_JOINTS, kp=list(kp),
            kd=list(kd), tau_ff=[0.0] * NUM_JOINTS, strategy=Strategy.HOLD, zmp_ref=mid,
            com_ref=[mid[0], mid[1], float(self.truth.com[2])], support=Support.DOUBLE,
            steps_completed=self.steps_completed(),
            recovery_steps=0 if last is None else last.recovery_steps, done=False, **held,
        )

    def feet_midpoint(self) -> list[float]:
        (lx, ly, _), (rx, ry, _) = self.truth.foot_pos
        return [0.5 * (lx + rx), 0.5 * (ly + ry)]

    def settled(self) -> bool:
        """Standing still in the safe posture (so a fresh plan can start from here)."""
        held = self.state.t - self.hold_t0
        if held < HOLD_RAMP_S:
            return False
        if held >= SETTLE_MAX_S:
            return True
        f = self.truth.foot_force
        v = self.truth.com_vel
        loaded = min(f) >= SETTLED_LOAD * max(sum(f), 1e-9)
        return loaded and (v[0] * v[0] + v[1] * v[1]) ** 0.5 < SETTLED_SPEED

    def resume(self, now: float) -> None:
        """Hand control to a controller again: a new segment from where the robot stands."""
        done = self.steps_completed()
        self.recovery_offset = 0 if self.last_cmd is None else self.last_cmd.recovery_steps
        self.segment += 1
        yaw = self.truth.foot_yaw
        heading = math.atan2(sum(math.sin(a) for a in yaw), sum(math.cos(a) for a in yaw))
        self.origin = [*self.feet_midpoint(), heading]
        self.steps_offset = done
        self.segment_config = {**self.config, "steps": max(int(self.config["steps"]) - done, 0)}
        if self.degraded_since is not None:
            self.degraded_s += now - self.degraded_since
        self.degraded_since = None
        self.mode = RunMode.RUNNING
        self.handovers += 1
        self.consecutive_misses = 0
        self.next_tick = now

    def close_degraded(self, now: float) -> None:
        if self.degraded_since is not None:
            self.degraded_s += now - self.degraded_since
            self.degraded_since = None

    # -- reporting ----------------------------------------------------------------------------
    def transport_summary(self, drops: DropCounter | None = None, lease: dict | None = None) -> dict:
        """The transport's part of the summary; with the worker's ``drops`` (those since the
        episode started) and the ``lease`` it ended under."""
        def pct(xs: list[float]) -> dict | None:
            us = np.asarray(xs) * 1e6
            if us.size == 0:
                return None
            return {"p50": float(np.percentile(us, 50)), "p99": float(np.percentile(us, 99)), "n": int(us.size)}

        return {
            **({} if drops is None else {"dropped": drops.as_dict(since=self.drops_at_start)}),
            **({} if lease is None else {"lease": lease}),
            "episode_id": self.id,
            "clock": self.clock,
            "deadline_misses": self.deadline_misses,
            "late_commands": self.late_commands,
            "resends": self.resends,
            "degraded_events": self.degraded_events,
            "degraded_s": round(self.degraded_s, 6),
            "handovers": self.handovers,
            "segments": self.segment + 1,
            "control_rtt_us": pct(self.rtt_s),
            "transport_rtt_us": pct(self.transport_s),
            # mean wall time per tick of each phase of the sim loop
            "tick_us": {
                name: round(1e6 * v / max(self.ticks, 1), 1)
                for name, v in zip(("send_state", "telemetry", "await_command", "step"), self.phase_s,
                                   strict=True)
            },
        }

    def status(self) -> dict:
        return {
            "episode": self.id, "clock": self.clock, "state": self.mode,
            "health": HEALTH_DEGRADED if self.mode == RunMode.DEGRADED else HEALTH_OK,
            "degraded": self.mode == RunMode.DEGRADED, "degrade_reason": self.degrade_reason,
            "segment": self.segment, "seq": self.state.seq, "t": self.state.t,
            "deadline_misses": self.deadline_misses, "late_commands": self.late_commands,
            "resends": self.resends, "handovers": self.handovers,
            "degraded_s": self.degraded_s + (
                time.perf_counter() - self.degraded_since if self.degraded_since is not None else 0.0
            ),
        }
