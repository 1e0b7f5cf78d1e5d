"""A pre-push walk copied at several instants gives each push's fresh episode, bit for bit."""

from __future__ import annotations

import pytest

from pushlab.episode.fork import PrePushWalk
from pushlab.episode.runner import EarlyStop, EpisodeConfig, run_episode
from pushlab.world.pushes import PushSpec

#: Ball pushes (the level's speed drawn at launch) and an exact impulse, in time order.
PUSHES = (PushSpec("medium", 1.6, 0.0), PushSpec("high", 1.6, 90.0), PushSpec("impulse", 2.1, 180.0, impulse_ns=6.0))


def _config(push: PushSpec) -> EpisodeConfig:
    return EpisodeConfig(steps=3, seed=4, pushes=[push])


def test_copies_in_time_order_are_the_fresh_episodes():
    walk = PrePushWalk(_config(PUSHES[0]))
    for push in PUSHES:
        copied = walk.episode(push).run(EarlyStop(1)).summary()
        fresh = run_episode(_config(push), stop=EarlyStop(1)).summary()
        assert copied["pushes"] and copied["pushes"][0]["impulse_ns"] > 1.0
        for key in ("trajectory_sha256", "pushes", "fell", "steps_completed", "sim_time_s"):
            assert copied[key] == fresh[key], (push, key)


def test_a_copy_before_the_last_one_is_refused():
    walk = PrePushWalk(_config(PUSHES[2]))
    walk.episode(PUSHES[2])
    with pytest.raises(ValueError, match="time order"):
        walk.episode(PUSHES[0])
    with pytest.raises(ValueError, match="one pending push"):
        PrePushWalk(EpisodeConfig(steps=3))
