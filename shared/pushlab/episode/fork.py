"""One walk simulated once up to each push and copied for every push tried there.

Before its push, an episode does not depend on the push: the controller does not know it is
coming, the ball waits parked and the delivery draws a ball level's speed only when it launches
it. So the walk up to shortly before the push is the same for every push tried at that instant,
and a copy of it (``copy.deepcopy``: plant, controller, sensors' noise, log) given the push runs
the same trajectory, bit for bit, as a fresh episode of that push
(tests/integration/test_push_map.py, tests/unit/episode/test_fork.py).
"""

from __future__ import annotations

import copy
import copyreg
import dataclasses

from pushlab.episode.config import EpisodeConfig
from pushlab.episode.runner import Episode
from pushlab.world import measurement
from pushlab.world.pushes import PushSpec

#: A copy is taken this long before its push starts (the ball launches ahead of the hit).
LEAD_S = 0.1


class PrePushWalk:
    """The walk of ``cfg`` (one push, which only says where the first copy is taken), advanced
    from copy to copy: ``episode(push)`` returns a fresh-episode-equivalent copy pushed by
    ``push``. Copies are taken in time order; several at the same instant share one advance."""

    def __init__(self, cfg: EpisodeConfig, push_level_policy=None):
        if len(cfg.pushes) != 1:
            raise ValueError("a pre-push walk holds exactly one pending push")
        self.base = Episode(dataclasses.replace(cfg, pushes=list(cfg.pushes)), push_level_policy)
        self.at_s: float | None = None  # the push instant of the last copy

    def episode(self, push: PushSpec) -> Episode:
        """A copy of the walk up to ``LEAD_S`` before ``push``, with ``push`` pending."""
        base, world = self.base, self.base.world
        if self.at_s is not None and push.time_s < self.at_s:
            raise ValueError(f"a push at {push.time_s} s after one at {self.at_s} s: copies go in time order")
        self._set_push(base, push)  # the base's own pending push never comes before the next copy
        if push.time_s != self.at_s:
            while world.t < push.time_s - LEAD_S and base.tick():
                pass
            self.at_s = push.time_s
        if len(world.pending) != 1 or base.finished:
            raise RuntimeError("the walk ended or was pushed before the copy")
        logger = base.plant.logger
        digest, logger._hash = logger._hash, None  # a hashlib object does not deep-copy; it copies
        try:
            ep = copy.deepcopy(base)
        finally:
            logger._hash = digest
        ep.plant.logger._hash = digest.copy()
        return ep

    @staticmethod
    def _set_push(ep: Episode, push: PushSpec) -> None:
        ep.world.pending[0] = push
        ep.cfg.pushes[0] = push  # the one config of an episode (episode, plant and log share it)


def _copy_slots(obj: object) -> tuple:
    """``copy`` / ``copyreg`` reduction of a ``__slots__`` object, slot by slot (set slots only)."""
    cls = type(obj)
    state = {}
    for name in cls.__slots__:
        try:
            state[name] = object.__getattribute__(obj, name)
        except AttributeError:
            continue
    return _rebuild_slots, (cls, state)


def _rebuild_slots(cls: type, state: dict) -> object:
    obj = object.__new__(cls)
    for name, value in state.items():
        object.__setattr__(obj, name, value)
    return obj


# A lazy measurement (``DeferredMeasurement``) forwards every attribute to its value, so
# ``copy.deepcopy``'s probe of a bare new instance would recurse: it is copied slot by slot.
copyreg.pickle(measurement.DeferredMeasurement, _copy_slots)
