"""The per-tick log of an episode (one ``LogRow`` per sensed state), its trajectory hash and its summary.

Shared by the in-process runner and the sim worker, so an episode gives the same log and the same
``trajectory_sha256`` either way.

Hot path (every tick): ``EpisodeLogger.record`` appends the row's values as one tuple and
nothing else. The measurement's columns (margins, region, capture point: nothing a controller
reads) are taken from each row's measurement when the log is read (``World.measure`` defers its
polygons until then), and the hash covers the rows hashed so far when ``trajectory_sha256`` is
read: the same bytes in the same order as hashing each row as it came.

A row is a tuple of floats, ints, plain strings and tuples of floats, which the garbage collector
stops tracking: an episode keeps one row per tick until its end. Kept as lists and objects, each
full collection scanned them all (pauses of 60-150 ms in a 60 s walk: late commands in a
realtime loop); now the log adds two references a tick to a collection's scan.
"""

from __future__ import annotations

import hashlib
import math
import typing
from dataclasses import dataclass, fields

import numpy as np

from pushlab.config import GRAVITY
from pushlab.episode.config import EpisodeConfig
from pushlab.state import JointCommand, SensorReadings
from pushlab.vocabulary import RECOVERY_STRATEGIES, Strategy, StrategySet, Support
from pushlab.world.measurement import DeferredMeasurement, Margins, ZmpMeasurement
from pushlab.world.truth import GroundTruth

#: The ground-truth fields the trajectory hash covers, in this order, as float64 bytes.
HASHED_FIELDS: tuple[str, ...] = ("q", "qd", "base_pos", "base_quat", "com", "com_vel")
#: The strategy column of the first row (no command yet).
NO_STRATEGY = StrategySet.NONE
_RANKED: frozenset[str] = frozenset({Strategy.WALK, *RECOVERY_STRATEGIES})
_NAN2 = (math.nan, math.nan)
_NAN3 = (math.nan, math.nan, math.nan)


def _capture_point(cmd: JointCommand | None) -> tuple[float, float]:
    """The capture point of the controller's estimate, ``c + c' / omega`` with ``omega = sqrt(g / z)``."""
    if cmd is None:
        return _NAN2
    (x, y, z), (vx, vy, _) = cmd.est_com, cmd.est_com_vel
    w = math.sqrt(GRAVITY / z) if z > 0.0 else math.inf
    return (x + vx / w, y + vy / w)


def _nan_if_none(x: float | None) -> float:
    return math.nan if x is None else x


@dataclass(frozen=True)
class LogRow:
    """One tick of the log: the plant's ground truth, the sensors' readings, the command that
    produced this state, the controller's estimate of it and the measurement.

    Columns without a prefix are ground truth (``q``, ``com``, ``zmp``, ...); ``enc_q`` and the
    newest ``accel`` / ``gyro`` samples are what the sensors read; ``est_*`` is the estimate the
    controller computed from this tick's readings (NaN on the last row, which no command answers).
    NaN also stands for "no value": the ZMP without contact, the margins without support, the
    ZMP reference before the first command.
    """

    t: float
    q: tuple[float, ...]
    qd: tuple[float, ...]
    base_pos: tuple[float, ...]
    base_quat: tuple[float, ...]
    com: tuple[float, ...]
    com_vel: tuple[float, ...]
    accel: tuple[float, ...]
    gyro: tuple[float, ...]
    foot_force: tuple[float, ...]
    zmp: tuple[float, ...]
    enc_q: tuple[float, ...]
    enc_qd: tuple[float, ...]
    est_com: tuple[float, ...]
    est_com_vel: tuple[float, ...]
    est_zmp: tuple[float, ...]
    est_foot_force: tuple[float, ...]
    est_capture_point: tuple[float, ...]
    zmp_ref: tuple[float, ...]
    capture_point: tuple[float, ...]
    margin: float
    safe_margin: float
    region: str  # Region
    strategy: str  # Strategy (NO_STRATEGY before the first command)
    support: str  # Support
    steps_completed: int
    recovery_steps: int
    cp_margin: float

    @classmethod
    def of(cls, state: GroundTruth, readings: SensorReadings, cmd: JointCommand | None, meas: ZmpMeasurement,
           answer: JointCommand | None = None) -> LogRow:
        """``cmd`` produced this state; ``answer`` is the command computed from its readings."""
        return cls(**dict(zip(_DIRECT, _row_values(state, readings, cmd, answer), strict=True)),
                   **dict(zip(_MEASURED, _measurement_values(meas), strict=True)))


def _row_values(state: GroundTruth, readings: SensorReadings, cmd: JointCommand | None,
                answer: JointCommand | None) -> tuple:
    """The row's values but the measurement's, in ``_DIRECT``'s order (``LogRow``'s field order):
    vectors as tuples, labels as plain ``str`` (an enum member is tracked by the collector)."""
    return (
        state.t, tuple(state.q), tuple(state.qd), tuple(state.base_pos), tuple(state.base_quat), tuple(state.com),
        tuple(state.com_vel), tuple(readings.accel[-1]), tuple(readings.gyro[-1]), tuple(state.foot_force),
        tuple(state.zmp) if state.zmp is not None else _NAN2,
        tuple(readings.q), tuple(readings.qd),
        tuple(answer.est_com) if answer is not None else _NAN3,
        tuple(answer.est_com_vel) if answer is not None else _NAN3,
        tuple(answer.est_zmp) if answer is not None and answer.est_zmp is not None else _NAN2,
        tuple(answer.est_foot_force) if answer is not None else _NAN2,
        _capture_point(answer),
        tuple(cmd.zmp_ref) if cmd is not None else _NAN2,
        str(cmd.strategy if cmd is not None else NO_STRATEGY),
        str(cmd.support if cmd is not None else Support.DOUBLE),
        cmd.steps_completed if cmd is not None else 0,
        cmd.recovery_steps if cmd is not None else 0,
    )


def _measurement_values(meas: ZmpMeasurement | DeferredMeasurement) -> tuple:
    """The measurement's values of a row (``_MEASURED``'s order); of a deferred one, only these
    are computed (``DeferredMeasurement.margins``)."""
    if isinstance(meas, DeferredMeasurement):
        return _log_margins(meas.margins())
    return _log_margins((meas.capture_point, meas.margin, meas.safe_margin, meas.region, meas.cp_margin))


def _log_margins(m: Margins) -> tuple:
    cp, margin, safe_margin, region, cp_margin = m
    return tuple(cp), _nan_if_none(margin), _nan_if_none(safe_margin), str(region), _nan_if_none(cp_margin)


def _pending_entry(meas: ZmpMeasurement | DeferredMeasurement) -> tuple:
    """What the log keeps of a row's measurement until the log is read: ``(True, *packed)`` for a
    deferred one not yet resolved (``DeferredMeasurement.packed_inputs``), else ``(False, *values)``."""
    packed = meas.packed_inputs() if isinstance(meas, DeferredMeasurement) else None
    return (True, *packed) if packed is not None else (False, *_measurement_values(meas))


def _measured_values(entry: tuple) -> tuple:
    """The measurement's values of a ``_pending_entry``."""
    return _log_margins(DeferredMeasurement.margins_of_packed(entry[1:])) if entry[0] else entry[1:]


#: The log's columns (``LogRow``'s fields, in order) and the numpy dtype of each column.
LOG_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(LogRow))
_ROW_TYPES = typing.get_type_hints(LogRow)
COLUMN_DTYPES: dict[str, type] = {k: _ROW_TYPES[k] if _ROW_TYPES[k] in (str, int) else float for k in LOG_COLUMNS}
#: The columns taken from a row's measurement, and the others.
_MEASURED: tuple[str, ...] = ("capture_point", "margin", "safe_margin", "region", "cp_margin")
_DIRECT: tuple[str, ...] = tuple(k for k in LOG_COLUMNS if k not in _MEASURED)
_HASHED_INDEX: tuple[int, ...] = tuple(_DIRECT.index(k) for k in HASHED_FIELDS)


class EpisodeLogger:
    """Per-tick log of an episode and its summary (shared by the in-process runner and the sim)."""

    def __init__(self, cfg: EpisodeConfig):
        self.cfg = cfg
        self._rows: list[tuple] = []  # each row's _row_values
        self._measured: list[tuple] = []  # the _measurement_values of the first rows
        self._pending: list[tuple] = []  # the _pending_entry of the rows after those
        self._hash = hashlib.sha256()
        self._hashed = 0  # rows in the hash
        self._converted: tuple[int, dict[str, np.ndarray]] | None = None  # (rows, their arrays), see _arrays

    def record(self, state: GroundTruth, readings: SensorReadings, cmd: JointCommand | None, meas: ZmpMeasurement,
               answer: JointCommand | None = None) -> None:
        self._rows.append(_row_values(state, readings, cmd, answer))
        self._pending.append(_pending_entry(meas))

    def measure_pending(self) -> None:
        """Compute the measurement columns of the rows recorded since the last call (or read)."""
        self._measured.extend(map(_measured_values, self._pending))
        self._pending.clear()

    def __len__(self) -> int:
        """The rows recorded."""
        return len(self._rows)

    @property
    def trajectory_sha256(self) -> str:
        """SHA-256 of each row's ``HASHED_FIELDS`` as float64 bytes, row after row."""
        start = self._hashed
        rows = self._rows[start:]
        if rows:
            columns = [[r[i] for r in rows] for i in _HASHED_INDEX]
            try:
                block = np.concatenate([np.asarray(c, dtype=np.float64).reshape(len(rows), -1) for c in columns],
                                       axis=1)
                self._hash.update(block.tobytes())
            except ValueError:  # a field whose length changes between rows: row by row
                for j in range(len(rows)):
                    for c in columns:
                        self._hash.update(np.asarray(c[j], dtype=np.float64).tobytes())
            self._hashed += len(rows)
        return self._hash.hexdigest()

    def log(self) -> dict[str, np.ndarray]:
        """The columns (``LOG_COLUMNS``) as arrays: str columns as numpy strings, int columns as ints,
        the rest floats, a vector column one row per tick (the caller's own copies)."""
        return {k: v.copy() for k, v in self._arrays().items()}

    def _arrays(self) -> dict[str, np.ndarray]:
        """The columns as arrays, converted once per number of rows (the summary and ``log()``
        read the same ones: converting 5,000 rows costs about 30 ms)."""
        self.measure_pending()
        n = len(self._rows)
        if self._converted is not None and self._converted[0] == n:
            return self._converted[1]
        columns = dict(zip(_DIRECT, zip(*self._rows, strict=True) if n else [()] * len(_DIRECT), strict=True))
        columns.update(zip(_MEASURED, zip(*self._measured, strict=True) if n else [()] * len(_MEASURED), strict=True))
        out = {}
        for k in LOG_COLUMNS:
            dtype = COLUMN_DTYPES[k]
            out[k] = np.asarray(columns[k], dtype=object).astype(str) if dtype is str else np.asarray(columns[k],
                                                                                                     dtype=float)
            if dtype is int:
                out[k] = out[k].astype(int)
        self._converted = (n, out)
        return out

    def push_outcomes(self, log: dict, pushes: list, fell: bool) -> list[dict]:
        records = [p.to_dict() if hasattr(p, "to_dict") else dict(p) for p in pushes]
        out = []
        for i, p in enumerate(records):
            t_next = records[i + 1]["time_s"] if i + 1 < len(records) else math.inf
            out.append(_push_outcome(log, p, t_next, fell, self.cfg.steps))
        return out

    def summary(self, pushes: list, fell: bool, wall_time_s: float, extra: dict | None = None) -> dict:
        log = self._arrays()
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
            "sensors": self.cfg.sensors,
            "fell": bool(fell),
            "steps_completed": int(log["steps_completed"][-1]) if len(com) else 0,
            "sim_time_s": float(log["t"][-1]) if len(com) else 0.0,
            "wall_time_s": float(wall_time_s),
            "distance_m": float(np.hypot(*(com[-1, :2] - com[0, :2]))) if len(com) else 0.0,
            # sideways from the start: the walk goes along +x, so a pushed walk's offset against the
            # unpushed one's is its drift (pushlab.analysis.drift)
            "lateral_offset_m": float(com[-1, 1] - com[0, 1]) if len(com) else 0.0,
            "zmp_in_support_ratio": float(np.mean(np.nan_to_num(safe, nan=-1.0) >= 0.0)) if len(safe) else 0.0,
            "zmp_margin_min_m": float(np.nanmin(margin)) if np.any(np.isfinite(margin)) else None,
            "zmp_tracking_rms_m": float(np.sqrt(np.mean(np.sum(err[valid] ** 2, axis=1)))) if valid.any() else None,
            "pushes": self.push_outcomes(log, pushes, fell),
            "trajectory_sha256": self.trajectory_sha256,
        }
        if extra:
            out.update(extra)
        return out


def _push_outcome(log: dict, push: dict, t_next: float, fell: bool, steps_planned: int) -> dict:
    """What the controller did about one push: strongest strategy, steps, margin, recovered."""
    window = (log["t"] >= push["time_s"]) & (log["t"] < t_next)
    strategies = [s for s in log["strategy"][window] if s in _RANKED]
    strongest = max(strategies, key=lambda s: Strategy(s).rank, default=Strategy.WALK)
    steps = log["recovery_steps"][window]
    margin = log["cp_margin"][window]
    out = dict(push)
    out["strategy"] = Strategy.ANKLE if strongest == Strategy.WALK else strongest  # the ankles always act
    out["steps_taken"] = int(steps[-1] - steps[0]) if len(steps) else 0
    out["recovered"] = bool(not fell and log["steps_completed"][-1] >= steps_planned)
    out["capture_point_margin_m"] = float(np.nanmin(margin)) if np.any(np.isfinite(margin)) else None
    return out


__all__ = ["COLUMN_DTYPES", "HASHED_FIELDS", "LOG_COLUMNS", "NO_STRATEGY", "EpisodeLogger", "LogRow"]
