"""One episode's per-tick arrays, rebuilt from the streams a client sees (state, zmp, command).

The row has the shape of a dataset row (``pushlab.analysis.dataset.schema``), which is what the
classifier's ``episodes`` request takes. Tick ``k`` joins state ``k``, the zmp message of
state ``k`` and the command that produced state ``k`` (the answer to state ``k - 1``), exactly
as ``EpisodeLogger`` records it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pushlab.episode.log import NO_STRATEGY
from pushlab.transport.messages import DecodeError, decode_command, decode_state, loads
from pushlab.vocabulary import Region, Support

NAN2 = [math.nan, math.nan]


class EpisodeCollector:
    def __init__(self, episode: str | None = None):
        self.episode = episode  # None: adopt the first episode seen
        self.states: dict[int, Any] = {}
        self.zmps: dict[int, dict] = {}
        self.commands: dict[int, Any] = {}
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

    def add_zmp(self, payload: Any) -> None:
        m = loads(payload)
        if isinstance(m, dict) and self._mine(str(m.get("episode"))):
            self.zmps.setdefault(int(m["seq"]), m)

    def add_command(self, payload: Any) -> None:
        try:
            m = decode_command(payload)
        except DecodeError:
            self.ignored += 1
            return
        if self._mine(m.episode):
            self.commands.setdefault(m.command.seq, m.command)  # the first answer is the one applied

    def ticks(self) -> list[int]:
        """Ticks with both a state and a zmp message, in order."""
        return sorted(set(self.states) & set(self.zmps))

    def log(self) -> dict[str, np.ndarray]:
        """The ``EpisodeLogger.log()`` arrays the row needs (as the in-process episode logs them)."""
        seqs = self.ticks()
        st = [self.states[k] for k in seqs]
        zm = [self.zmps[k] for k in seqs]
        cmd = [self.commands.get(k - 1) for k in seqs]

        def arr(rows) -> np.ndarray:
            return np.asarray(rows, dtype=float)

        return {
            "t": arr([s.t for s in st]),
            "q": arr([s.q for s in st]),
            "qd": arr([s.qd for s in st]),
            "zmp": arr([s.zmp if s.zmp is not None else NAN2 for s in st]),
            "zmp_ref": arr([c.zmp_ref if c is not None else NAN2 for c in cmd]),
            "com": arr([s.com for s in st]),
            "com_vel": arr([s.com_vel for s in st]),
            "capture_point": arr([z.get("capture_point") or NAN2 for z in zm]),
            "accel": arr([s.accel for s in st]),
            "gyro": arr([s.gyro for s in st]),
            "region": np.asarray([str(z.get("region", Region.OUTSIDE)) for z in zm]),
            "strategy": np.asarray([c.strategy if c is not None else NO_STRATEGY for c in cmd]),
            "support": np.asarray([c.support if c is not None else Support.DOUBLE for c in cmd]),
        }

    def row(self, gait: str, speed: float) -> dict[str, Any]:
        """A JSON-ready classifier episode: the per-tick columns plus the commanded gait and speed."""
        from pushlab.analysis.dataset.schema import row_to_jsonable, tick_columns_from_log

        row = tick_columns_from_log(self.log())
        row.update(gait=gait, speed=float(speed))
        return row_to_jsonable(row)
