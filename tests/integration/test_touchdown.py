"""A capture step's touchdown force is bounded (``TOUCHDOWN_FORCE_BOUND``), measured on real
capture steps of in-process episodes with realistic sensing: the sensed (ankle F/T) and the
plant's peak normal force of the landing sole in the 0.2 s after its touchdown, and the summary's
``touchdown_peak_n``."""

from __future__ import annotations

import pytest

from pushlab import robot
from pushlab.config import GRAVITY
from pushlab.control.tuning import TOUCHDOWN_FORCE_BOUND
from pushlab.episode.log import touchdown_peaks
from pushlab.episode.runner import EarlyStop, EpisodeConfig, run_episode
from pushlab.world.pushes import PushSpec

WEIGHT_N = robot.geometry().mass * GRAVITY
BOUND_N = TOUCHDOWN_FORCE_BOUND * WEIGHT_N


@pytest.mark.parametrize(
    ("angle_deg", "time_s", "impulse_ns"),
    [
        (0.0, 2.4, 15.0),  # from two soles: the swing met the floor on its edge at 0.54 m/s, 862 N
        (0.0, 2.8, 15.0),  # late in a swing, re-timed: the stiff leg threw the robot up, 782 N on the other sole
        (-90.0, 2.6, 7.0),  # sideways, late in a swing: 374 N at 0.59 m/s
    ],
)
def test_a_capture_step_lands_below_the_touchdown_bound_and_the_push_is_recovered(angle_deg, time_s, impulse_ns):
    cfg = EpisodeConfig(steps=12, pushes=[PushSpec("impulse", time_s, angle_deg, impulse_ns=impulse_ns)])
    assert cfg.sensors == "realistic"
    r = run_episode(cfg, stop=EarlyStop(4))
    push = r.summary()["pushes"][0]
    assert push["recovered"] and push["strategy"] == "step" and push["steps_taken"] >= 1
    after = r.log["t"] >= time_s
    sensed = touchdown_peaks(r.log, after, "est_foot_force")
    assert len(sensed) == push["steps_taken"]
    assert max(sensed) <= BOUND_N
    assert push["touchdown_peak_n"] == max(touchdown_peaks(r.log, after)) <= BOUND_N
    assert push["touchdown_peak_n"] > 0.5 * WEIGHT_N  # the landing sole was loaded in the window


def test_a_push_without_a_capture_step_reports_no_touchdown():
    r = run_episode(EpisodeConfig(steps=6, pushes=[PushSpec("low", 2.2, 0.0)]), stop=EarlyStop(4))
    push = r.summary()["pushes"][0]
    assert push["steps_taken"] == 0 and push["touchdown_peak_n"] is None
