"""Push recovery in the simulator: detection, strategies taken, outcomes, the boundary command."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pushlab.analysis.boundary import push_times
from pushlab.episode.fork import PrePushWalk
from pushlab.episode.runner import EarlyStop, Episode, EpisodeConfig, EpisodeResult, run_episode
from pushlab.world.pushes import PushSpec


def test_a_medium_push_is_detected_within_30_ms_with_realistic_sensing():
    ep = Episode(EpisodeConfig(steps=6, pushes=[PushSpec("medium", 2.4, 0.0)]))
    while ep.tick() and ep.plant.truth.t < 2.6:
        pass
    assert ep.cfg.sensors == "realistic"
    detected = [t for t in ep.controller.detector.detections if t >= 2.4 - 1e-9]
    assert detected and detected[0] - 2.4 <= 0.030


def test_push_is_detected_within_50_ms_and_reported():
    ep = Episode(EpisodeConfig(steps=8, pushes=[PushSpec("low", 2.2, 0.0)]))
    while ep.tick():
        pass
    detected = ep.controller.detector.detections[0]
    assert 0.0 <= detected - 2.2 <= 0.05
    s = ep.logger.summary(ep.world.pushes, ep.fell, 0.0)
    p = s["pushes"][0]
    assert p["recovered"] and p["strategy"] == "ankle" and p["steps_taken"] == 0
    assert p["capture_point_margin_m"] is not None


def test_low_pushes_are_recovered_with_the_ankles_at_every_phase():
    times = push_times("normal", 8)
    walk = PrePushWalk(EpisodeConfig(steps=12, strategies="ankle", pushes=[PushSpec("low", times[0], 0.0)]))
    for t in times:  # each push on a copy of the one unpushed walk (the same trajectory as a fresh episode)
        p = walk.episode(PushSpec("low", t, 0.0)).run().summary()
        assert p["pushes"][0]["recovered"] and not p["fell"] and p["steps_completed"] == 12, t


def test_a_large_push_makes_the_step_strategy_insert_a_step():
    r = run_episode(EpisodeConfig(steps=12, pushes=[PushSpec("impulse", 2.0, 0.0, impulse_ns=12.0)]))
    p = r.summary()["pushes"][0]
    assert p["strategy"] == "step" and p["steps_taken"] >= 1
    assert max(r.log["recovery_steps"]) == p["steps_taken"]


def _push(strategies: str, level: str, t: float, gait: str = "normal", impulse_ns: float | None = None) -> dict:
    push = PushSpec(level, t, 0.0, impulse_ns=impulse_ns)
    cfg = EpisodeConfig(gait=gait, steps=12, strategies=strategies, pushes=[push])
    return run_episode(cfg).summary()["pushes"][0]


def test_the_ankles_alone_save_a_push_that_topples_the_bare_walk():
    # 10 N s early in single support, realistic sensing: the bare walk falls from 8 N s on (at
    # 8-12 N s on a 1 N s grid), the ankles take all of them
    assert not _push("none", "impulse", 2.6, impulse_ns=10.0)["recovered"]
    p = _push("ankle", "impulse", 2.6, impulse_ns=10.0)
    assert p["recovered"] and p["strategy"] == "ankle"


def test_the_hip_saves_a_push_the_ankles_cannot():
    # 13 N s early in single support, realistic sensing: the ankles fall from 12.5 N s on, with the
    # hip the walk takes up to 13.5 N s (measured on a 0.5 N s grid)
    assert not _push("ankle", "impulse", 2.6, impulse_ns=13.0)["recovered"]
    p = _push("ankle+hip", "impulse", 2.6, impulse_ns=13.0)
    assert p["recovered"] and p["strategy"] == "hip" and p["steps_taken"] == 0


def test_a_capture_step_saves_a_push_ankles_and_hip_cannot():
    # 21 N s late in a step (3.0 s), realistic sensing: ankles and hip take 18 and fall at 20 and
    # 21 N s, one capture step takes 20-22 N s
    assert not _push("ankle+hip", "impulse", 3.0, impulse_ns=21.0)["recovered"]
    p = _push("ankle+hip+step", "impulse", 3.0, impulse_ns=21.0)
    assert p["recovered"] and p["strategy"] == "step" and p["steps_taken"] >= 1


LEVELS_FROM_BEHIND = ("low", "medium", "medium-high")
STEPS_ON = 10


@pytest.fixture(scope="module")
def pushed_from_behind() -> dict[tuple[str, float], EpisodeResult]:
    """Each level at the 8 phases, all strategies: copies of one unpushed 14-step walk, each run
    until it has walked ``STEPS_ON`` whole footsteps after its push (or fallen)."""
    times = push_times("normal", 8)
    walk = PrePushWalk(EpisodeConfig(steps=14, pushes=[PushSpec(LEVELS_FROM_BEHIND[0], times[0], 0.0)]))
    return {(level, t): walk.episode(PushSpec(level, t, 0.0)).run(EarlyStop(STEPS_ON))
            for t in times for level in LEVELS_FROM_BEHIND}


@pytest.mark.parametrize("level", LEVELS_FROM_BEHIND)
def test_all_strategies_recover_pushes_from_behind_at_eight_phases_and_walk_ten_steps_on(pushed_from_behind, level):
    for t in push_times("normal", 8):
        r = pushed_from_behind[level, t]
        p = r.summary()["pushes"][0]
        steps = r.log["steps_completed"]
        after = int(steps[-1] - steps[np.searchsorted(r.log["t"], t)])
        assert p["recovered"] and not r.summary()["fell"] and after >= STEPS_ON, (level, t, p["strategy"], after)


def test_strategy_none_reports_no_recovery_action():
    p = run_episode(EpisodeConfig(steps=6, strategies="none", pushes=[PushSpec("medium", 2.0)])).summary()
    assert p["pushes"][0]["steps_taken"] == 0
    assert p["strategies"] == "none"


def test_boundary_command_prints_measured_next_to_analytic():
    out = subprocess.run(
        [sys.executable, "-m", "pushlab.cli", "boundary", "--phases", "1", "--json"],
        capture_output=True, text=True, check=True, timeout=600,
    ).stdout
    b = json.loads(out)
    assert set(b["analytic"]) == {"ankle", "hip", "step1", "step_inf"}
    assert set(b["measured"]) == {"none", "ankle", "ankle+hip", "ankle+hip+step"}
    assert b["analytic"]["ankle"] < b["analytic"]["hip"] < b["analytic"]["step1"] < b["analytic"]["step_inf"]
    assert all(v > 0.05 for v in b["measured"].values())  # every controller survives a small push
    assert len(b["per_phase"]) == 1
    levels = b["levels"]
    assert list(levels) == ["low", "medium", "medium-high", "high"]
    dvs = [levels[k]["dv_mps"] for k in levels]
    assert dvs == sorted(dvs) and dvs[0] > 0.05  # the ball levels grow
    assert all(sum(v["phases_per_band"].values()) == 1 for v in levels.values())
    assert b["sensors"] == "realistic"


def test_the_boundary_probes_walk_with_the_sensor_profile_asked_for():
    from pushlab.analysis.boundary import Probe, probe_config

    assert probe_config(Probe("normal", "none", 2.0, 90.0), 5.0).sensors == "realistic"
    cfg = probe_config(Probe("normal", "none", 2.0, 90.0, "ideal"), 5.0)
    assert cfg.sensors == "ideal" and cfg.pushes[0].impulse_ns == 5.0
