"""The recorder as a loop over events: ``(key, payload)`` in, one ``.rrd`` per episode out.

No Zenoh here (the transport is an edge, see ``service.py``): tests and the bench feed
:meth:`RecorderCore.handle` directly. A recording opens on the first tick, push or strategy
message of a new ``(robot, episode)``, and closes ``linger_s`` after its episode summary (so
classifier predictions published right after the episode still land in it) or on
:meth:`close_all`. While recording the file is ``.<name>.part``; once closed it is renamed
(``os.replace``, same folder) to ``name(...)``: by default :func:`recording_name`,
``<UTC start>-<robot>-<gait>-<push levels>-<episode>.rrd``. The service (``service.py``) and
``pushlab walk --record`` (``offline.py``) both write through this core.
"""

from __future__ import annotations

import json
import logging
import re
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pushlab.recorder import predictions
from pushlab.recorder.model import RobotModel
from pushlab.recorder.recording import EpisodeRecording
from pushlab.transport import keys
from pushlab.transport.messages import STREAMS, DecodeError, EpisodeMsg, decode, decode_body

log = logging.getLogger("pushlab.recorder")

#: Streams the recorder logs; everything else under ``pushlab/**`` (state, truth, command) is skipped:
#: what it draws of the plant comes from joints / zmp / bodies, which are ground truth already.
LOGGED: tuple[str, ...] = (keys.JOINTS, keys.ZMP, keys.BODIES, keys.PUSH, keys.STRATEGY, keys.EPISODE,
                           keys.STATUS, predictions.PREDICTION)
#: Streams whose first message for a new episode opens its recording.
OPENS: frozenset[str] = frozenset({keys.JOINTS, keys.ZMP, keys.BODIES, keys.PUSH, keys.STRATEGY, keys.EPISODE})
SKIPPED: frozenset[str] = frozenset({keys.STATE, keys.TRUTH, keys.COMMAND})
_LOGGED = frozenset(LOGGED) & frozenset(STREAMS)
_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")
UNFINISHED = "unfinished"  # in the file name of a recording whose summary never came
NO_PUSH = "nopush"


@dataclass
class _Open:
    rec: EpisodeRecording
    started: datetime
    last_flush: float
    finished_at: float | None = None
    summary_dict: dict | None = None  # the summary as received (``Closed.summary``)


@dataclass
class Closed:
    """A finished recording: its file and what was written."""

    path: Path
    robot: str
    episode: str
    rows: dict[str, int]
    gaps: int
    complete: bool  # the episode summary was seen
    summary: dict | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        return {"path": str(self.path), "robot": self.robot, "episode": self.episode, "rows": self.rows,
                "gaps": self.gaps, "complete": self.complete}


class RecorderCore:
    def __init__(self, out_dir: str | Path, models: Callable[[str], RobotModel | None] | None = None,
                 flush_rows: int = 2000, flush_s: float = 0.5, linger_s: float = 3.0,
                 grpc_url: str | None = None, clock: Callable[[], float] = time.monotonic,
                 on_closed: Callable[[Closed], None] | None = None,
                 name: Callable[[datetime, str, str, EpisodeMsg | None], str] | None = None):
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.models = models or (lambda robot: None)
        self.flush_rows, self.flush_s, self.linger_s = flush_rows, flush_s, linger_s
        self.grpc_url = grpc_url
        self.clock = clock
        self.on_closed = on_closed
        self.name = name or recording_name
        self.open: dict[tuple[str, str], _Open] = {}
        self.closed: list[Closed] = []
        self._done: set[tuple[str, str]] = set()
        self._model_cache: dict[str, RobotModel | None] = {}
        self._routes: dict[str, tuple[str, str] | str] = {}
        self.counts: Counter[str] = Counter()  # messages by stream
        self.dropped: Counter[str] = Counter()  # messages not logged, by reason

    # -- events ------------------------------------------------------------------------------
    def handle(self, key: str, payload: Any) -> None:
        """One sample of ``pushlab/**``."""
        route = self._routes.get(key)
        if route is None:
            route = self._routes[key] = self._route(key)
        if isinstance(route, str):  # not logged: why
            (self.counts if route == "skipped" else self.dropped)[route] += 1
            return
        robot, stream = route
        try:
            obj = decode(payload, stream)
        except DecodeError as exc:
            self.dropped["not_json" if exc.reason == "not_json" else "bad_schema"] += 1
            return
        episode = obj.get("episode") or obj.get("episode_id")  # the summary names it episode_id
        if not isinstance(episode, str) or not episode:
            self.counts[f"{stream}_no_episode"] += 1  # e.g. the status of an idle sim
            return
        try:
            msg = decode_body(stream, obj)
        except DecodeError as exc:
            self.dropped[f"bad_{stream}"] += 1
            log.warning("recorder: bad %s message for %s/%s: %s", stream, robot, episode, exc)
            return
        self.counts[stream] += 1
        rec = self._recording(robot, episode, stream)
        if rec is None:
            return
        if isinstance(msg, EpisodeMsg):
            rec.summary_dict = obj
        self._dispatch(rec, stream, msg)

    def _route(self, key: str) -> tuple[str, str] | str:
        """``(robot, stream)`` of a key the recorder logs, else the reason it does not (cached per key)."""
        if key.rpartition("/")[2] in SKIPPED:  # the control loop's streams and ground truth: never decoded
            return "skipped"
        try:
            robot, stream = keys.parse_robot_key(key)
        except ValueError:
            return "not_a_robot_key"
        return (robot, stream) if stream in _LOGGED else "skipped"

    def _dispatch(self, o: _Open, stream: str, msg: Any) -> None:
        rec = o.rec
        if stream == keys.JOINTS:
            rec.add_joints(msg)
        elif stream == keys.ZMP:
            rec.add_zmp(msg)
        elif stream == keys.BODIES:
            rec.add_bodies(msg)
        elif stream == keys.PUSH:
            rec.add_push(msg)
        elif stream == keys.STRATEGY:
            rec.add_strategy(msg)
        elif stream == keys.STATUS:
            rec.add_status(msg)
        elif stream == predictions.PREDICTION:
            rec.add_prediction(msg)
        elif stream == keys.EPISODE:
            rec.add_summary(msg)
            o.finished_at = self.clock()
            if self.linger_s <= 0:
                self._close(rec.robot, rec.episode)
                return
        if rec.pending() >= self.flush_rows:
            rec.flush()
            o.last_flush = self.clock()

    def _recording(self, robot: str, episode: str, stream: str) -> _Open | None:
        k = (robot, episode)
        o = self.open.get(k)
        if o is not None:
            return o
        if k in self._done:
            self.dropped[f"late_{stream}"] += 1
            return None
        if stream not in OPENS:
            self.dropped[f"before_episode_{stream}"] += 1
            return None
        started = datetime.now(UTC)
        path = self.out / f".{_stem(started, robot, episode)}.rrd.part"
        rec = EpisodeRecording(robot, episode, path, self._model(robot), self.grpc_url)
        o = self.open[k] = _Open(rec, started, self.clock())
        log.info("recorder: %s/%s -> %s", robot, episode, path)
        return o

    def _model(self, robot: str) -> RobotModel | None:
        if robot not in self._model_cache:
            self._model_cache[robot] = self.models(robot)
        return self._model_cache[robot]

    # -- time --------------------------------------------------------------------------------
    def poll(self) -> None:
        """Periodic work: flush buffers older than ``flush_s``, close recordings past their linger."""
        now = self.clock()
        for k, o in list(self.open.items()):
            if o.finished_at is not None and now - o.finished_at >= self.linger_s:
                self._close(*k)
            elif o.rec.pending() and now - o.last_flush >= self.flush_s:
                o.rec.flush()
                o.last_flush = now

    def close_all(self) -> list[Closed]:
        for k in list(self.open):
            self._close(*k)
        return self.closed

    def discard_all(self) -> None:
        """Close every open recording and delete its part file (nothing is renamed or announced)."""
        for k, o in list(self.open.items()):
            del self.open[k]
            self._done.add(k)
            o.rec.close()
            o.rec.path.unlink(missing_ok=True)

    def _close(self, robot: str, episode: str) -> Closed:
        o = self.open.pop((robot, episode))
        self._done.add((robot, episode))
        rec = o.rec
        rec.close()
        s = rec.summary
        final = self.out / self.name(o.started, robot, episode, s)
        rec.path.replace(final)  # os.replace: the .part sits in the same folder
        c = Closed(final, robot, episode, dict(rec.rows), rec.gaps, s is not None, o.summary_dict)
        self.closed.append(c)
        log.info("recorder: wrote %s (%s)", final, json.dumps(c.rows))
        if self.on_closed is not None:
            self.on_closed(c)
        return c

    def stats(self) -> dict:
        return {"open": len(self.open), "closed": len(self.closed), "messages": dict(self.counts),
                "dropped": dict(self.dropped), "gaps": sum(c.gaps for c in self.closed)
                + sum(o.rec.gaps for o in self.open.values())}


def _stem(started: datetime, robot: str, what: str) -> str:
    return f"{started:%Y%m%d-%H%M%S}-{robot}-{_SAFE.sub('_', what)}"


def recording_name(started: datetime, robot: str, episode: str, summary: EpisodeMsg | None) -> str:
    """``<UTC start>-<robot>-<gait>-<push levels>-<episode>.rrd`` (``-unfinished-`` without a summary)."""
    if summary is None:
        return f"{_stem(started, robot, UNFINISHED)}-{episode}.rrd"
    levels = "-".join(p.level for p in summary.pushes) or NO_PUSH
    return f"{_stem(started, robot, summary.gait)}-{_SAFE.sub('_', levels)}-{episode}.rrd"
