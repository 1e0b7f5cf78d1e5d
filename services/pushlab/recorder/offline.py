"""One episode's recording written without Zenoh or services (``pushlab walk --record FILE.rrd``).

The messages an in-process episode would publish (``replay.episode_events``, with the sim's
status) go through the recorder service's own core (:meth:`RecorderCore.handle`: the same
decoding, layout and logging code), so the file holds what ``pushlab serve recorder`` writes for
that episode. It is written as ``.<name>.rrd.part`` beside FILE and renamed onto it
(``os.replace``) once closed; on an error the part file is removed and FILE left as it was.
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Iterable
from pathlib import Path

from pushlab.recorder.core import Closed, RecorderCore
from pushlab.recorder.model import RobotModel, shipped
from pushlab.recorder.replay import episode_events

SUFFIX = ".rrd"


def record_events(events: Iterable[tuple[str, bytes]], path: str | Path, model: RobotModel | None = None) -> Closed:
    """Feed ``(key, payload)`` messages of one episode to a recorder core that writes ``path``."""
    path = Path(path)
    if path.suffix != SUFFIX:
        raise ValueError(f"a recording's name ends in {SUFFIX}: {str(path)!r}")
    if path.is_dir():
        raise ValueError(f"{str(path)!r} is a folder")
    shape = model if model is not None else shipped()
    core = RecorderCore(path.parent, models=lambda robot: shape, linger_s=math.inf, name=lambda *_: path.name)
    try:
        for key, payload in events:
            core.handle(key, payload)
        if len(core.open) != 1:
            raise ValueError(f"expected the messages of one episode, got {len(core.open)}")
    except BaseException:
        core.discard_all()
        raise
    [closed] = core.close_all()
    return closed


def record_episode(cfg, path: str | Path, robot: str = "walker", episode: str | None = None,
                   push_level_policy=None) -> Closed:
    """Run ``cfg`` (an ``EpisodeConfig``) in-process and write its recording to ``path``."""
    episode = episode or uuid.uuid4().hex[:12]  # like the sim worker's ids: recordings never share one
    events = episode_events(cfg, robot, episode, status=True, push_level_policy=push_level_policy)
    return record_events(events, path)
