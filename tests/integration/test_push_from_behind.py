"""Pushed from behind at the end of double support and early in the stance after it, the walk
after the capture step goes on (issue 16): the double support planned after the push's first
capture step starts its ZMP reference at the tracked capture point instead of on the old sole.

Each push here falls without that (the code before it, 2026-12-22: the robot fell sideways or
forward 1-2 s after the capture step, its weight left on the old sole) and is recovered with it,
realistic sensing, the whole 10-step walk."""

from __future__ import annotations

import numpy as np
import pytest

from pushlab import robot
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.runner import run_episode
from pushlab.vocabulary import PushMode, Support
from pushlab.world.pushes import PushSpec

#: (time s, impulse N s): the map's weakest from-behind cells (2.4 and 3.2 s: double support 0.69;
#: 3.4 s: right stance 0.21), each above what they recovered before (14.9, 15.2, 14.3 N s).
PUSHES = [(2.4, 16.0), (3.2, 16.0), (3.4, 17.0)]
#: The capture step's sole, the 0.15 s after it lands, N (2.5 m g): these peak at 599-674 N; the
#: old code's capture steps from behind peaked at 692-1302 N at the pushes it recovered there.
TOUCHDOWN_PEAK_N = 770.0


@pytest.fixture(scope="module", params=PUSHES, ids=[f"{imp}Ns@{t}s" for t, imp in PUSHES])
def pushed_from_behind(request):
    t, impulse = request.param
    return run_episode(EpisodeConfig(gait="normal", steps=10,
                                     pushes=[PushSpec(PushMode.IMPULSE, t, 0.0, impulse_ns=impulse)]))


def _capture_step(log) -> tuple[int, int, str]:
    """(first tick of the first capture step's swing, first tick after it landed, its stance leg)."""
    steps = np.asarray(log["recovery_steps"])
    support = [str(s) for s in log["support"]]
    j = int(np.argmax(steps >= 1))
    while support[j] == Support.DOUBLE:
        j += 1
    e = j
    while support[e] == support[j]:
        e += 1
    return j, e, support[j]


def test_the_push_is_recovered_and_the_walk_finished(pushed_from_behind):
    s = pushed_from_behind.summary()
    assert not s["fell"] and s["pushes"][0]["recovered"]
    assert s["steps_completed"] == 10


def test_the_capture_step_lands_below_two_and_a_half_times_the_weight(pushed_from_behind):
    log = pushed_from_behind.log
    _, e, stance = _capture_step(log)
    t, force = np.asarray(log["t"], dtype=float), np.asarray(log["foot_force"], dtype=float)
    landing = [leg for leg in robot.LEGS if leg != stance][0]
    window = (t >= t[e]) & (t < t[e] + 0.15)
    assert 0.0 < force[window, robot.LEGS.index(landing)].max() < TOUCHDOWN_PEAK_N
