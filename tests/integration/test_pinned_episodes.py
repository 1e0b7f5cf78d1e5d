"""Behaviour pins: episodes recorded on main before the core's redesign keep their trajectories.

``tests/data/pinned_episodes.json`` holds each episode's configuration and the
``trajectory_sha256`` it had when it was recorded (five gaits unpushed, each push level at two
phases, a lateral push, exact impulses, restricted strategy sets, the level policy choosing the
strategy, and one lockstep run through the Zenoh services). A refactor that changes any bit of
any trajectory fails here; a deliberate behaviour change re-records the file and says so.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pushlab.episode.runner import EpisodeConfig, run_episode

PINS = json.loads((Path(__file__).parents[1] / "data" / "pinned_episodes.json").read_text())
IN_PROCESS = {k: v for k, v in PINS.items() if not v.get("via_zenoh")}
VIA_ZENOH = {k: v for k, v in PINS.items() if v.get("via_zenoh")}


def _push_args(cfg: dict) -> list[str]:
    args = ["--gait", cfg["gait"], "--steps", str(cfg["steps"]), "--seed", str(cfg["seed"])]
    for p in cfg.get("pushes", []):
        args += ["--push", f"{p['level']}@{p['time_s']}:{p.get('angle_deg', 0.0)}"]
    return args


@pytest.mark.parametrize("name", sorted(IN_PROCESS))
def test_in_process_episode_keeps_its_trajectory(name):
    pin = IN_PROCESS[name]
    level = pin.get("policy_level")
    policy = None if level is None else (lambda impact: level)
    summary = run_episode(EpisodeConfig(**pin["config"]), push_level_policy=policy).summary()
    assert (summary["fell"], summary["steps_completed"]) == (pin["fell"], pin["steps_completed"])
    assert summary["trajectory_sha256"] == pin["trajectory_sha256"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("name", sorted(VIA_ZENOH))
def test_lockstep_episode_over_zenoh_keeps_its_trajectory(name):
    pin = VIA_ZENOH[name]
    out = subprocess.run([sys.executable, "-m", "pushlab.cli", "walk", *_push_args(pin["config"]), "--via-zenoh",
                          "--json"], capture_output=True, text=True, timeout=110, check=True)
    summary = json.loads(out.stdout)
    assert summary["trajectory_sha256"] == pin["trajectory_sha256"]
