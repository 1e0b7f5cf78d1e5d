"""One episode's per-tick log, rebuilt from the streams a client sees (state, truth, zmp, command).

Tick ``k`` joins its sensor readings (``state``), its ground truth (``truth``), its ``zmp``
measurement, the command that produced it (the answer to tick ``k - 1``) and the command that
answers it (which carries the controller's estimate of tick ``k``); the rows are written by an
``EpisodeLogger``, so the log is the in-process one, column for column. The dataset row built
from it (``pushlab.analysis.dataset.schema``) is what the classifier's ``episodes`` request takes.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from pushlab.episode.config import EpisodeConfig
from pushlab.episode.log import EpisodeLogger
from pushlab.transport import keys
from pushlab.transport.messages import DecodeError, decode_command, decode_state, decode_stream
from pushlab.world.measurement import ZmpMeasurement

_MEASUREMENT_FIELDS = tuple(f.name for f in fields(ZmpMeasurement))


class EpisodeCollector:
    def __init__(self, episode: str | None = None):
        self.episode = episode  # None: adopt the first episode seen
        self.states: dict[int, Any] = {}  # SensorReadings by seq
        self.truths: dict[int, Any] = {}  # TruthMsg by seq
        self.zmps: dict[int, ZmpMeasurement] = {}
        self.commands: dict[int, Any] = {}  # JointCommand by the seq it answers
        self.config: dict | None = None
        self.ignored = 0

    def _mine(self, episode: str) -> bool:
        if self.episode is None:
            self.episode = episode
        if episode != self.episode:
            self.ignored += 1
            return False
        return True

    def add_state(self, payload: Any) -> None:
        try:
            m = decode_state(payload)
        except DecodeError:
            self.ignored += 1
            return
        if self._mine(m.episode):
            self.states.setdefault(m.state.seq, m.state)  # lockstep resends repeat a state
            if self.config is None:
                self.config = m.config

    def add_truth(self, payload: Any) -> None:
        self._add_stream(keys.TRUTH, payload, self.truths, lambda m: m)

    def add_zmp(self, payload: Any) -> None:
        self._add_stream(keys.ZMP, payload, self.zmps,
                         lambda m: ZmpMeasurement(**{k: getattr(m, k) for k in _MEASUREMENT_FIELDS}))

    def _add_stream(self, stream: str, payload: Any, into: dict, convert) -> None:
        try:
            m = decode_stream(stream, payload)
        except DecodeError:
            self.ignored += 1
            return
        if self._mine(m.episode):
            into.setdefault(m.seq, convert(m))

    def add_command(self, payload: Any) -> None:
        try:
            m = decode_command(payload)
        except DecodeError:
            self.ignored += 1
            return
        if self._mine(m.episode):
            self.commands.setdefault(m.command.seq, m.command)  # the first answer is the one applied

    def ticks(self) -> list[int]:
        """Ticks with readings, ground truth and a zmp message, in order."""
        return sorted(set(self.states) & set(self.truths) & set(self.zmps))

    def log(self) -> dict[str, np.ndarray]:
        """``EpisodeLogger.log()`` of the ticks seen, each row recorded as the sim records it."""
        logger = EpisodeLogger(EpisodeConfig())  # its config only matters to a summary
        for k in self.ticks():
            logger.record(self.truths[k].ground_truth(), self.states[k], self.commands.get(k - 1), self.zmps[k],
                          self.commands.get(k))
        return logger.log()

    def row(self, gait: str, speed: float) -> dict[str, Any]:
        """A JSON-ready classifier episode: the per-tick columns plus the commanded gait and speed."""
        from pushlab.analysis.dataset.schema import row_to_jsonable, tick_columns_from_log

        row = tick_columns_from_log(self.log())
        row.update(gait=gait, speed=float(speed))
        return row_to_jsonable(row)
