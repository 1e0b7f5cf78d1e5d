"""Behaviour pins: recorded episodes keep their trajectories.

``tests/data/pinned_episodes.json`` holds each episode's configuration and the
``trajectory_sha256`` it had when it was recorded (five gaits unpushed, each push level at two
phases, a lateral push, exact impulses, restricted strategy sets, the level policy choosing the
strategy, ideal sensing next to the default realistic one, and one lockstep run through the
Zenoh services). A refactor that changes any bit of any trajectory fails here; a deliberate
behaviour change re-records the file (``python -m tests.integration.test_pinned_episodes``
from the repository's root) and says so.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from pushlab.numerics import pin_numeric_paths

# Run as a script (re-recording), tests/conftest.py has not pinned numpy's code paths yet: pin them first.
if not pin_numeric_paths() and "numpy" in sys.modules and __name__ == "__main__":
    raise RuntimeError("numpy was loaded before the numeric code paths were pinned")

import pytest  # noqa: E402

from pushlab.episode.runner import EpisodeConfig, run_episode  # noqa: E402

PINS_FILE = Path(__file__).parents[1] / "data" / "pinned_episodes.json"
PINS = json.loads(PINS_FILE.read_text())
IN_PROCESS = {k: v for k, v in PINS.items() if not v.get("via_zenoh")}
VIA_ZENOH = {k: v for k, v in PINS.items() if v.get("via_zenoh")}


def _push_args(cfg: dict) -> list[str]:
    args = ["--gait", cfg["gait"], "--steps", str(cfg["steps"]), "--seed", str(cfg["seed"])]
    if "sensors" in cfg:
        args += ["--sensors", cfg["sensors"]]
    for p in cfg.get("pushes", []):
        args += ["--push", f"{p['level']}@{p['time_s']}:{p.get('angle_deg', 0.0)}"]
    return args


def _in_process(pin: dict) -> dict:
    level = pin.get("policy_level")
    policy = None if level is None else (lambda impact: level)
    return run_episode(EpisodeConfig(**pin["config"]), push_level_policy=policy).summary()


def _via_zenoh(pin: dict) -> dict:
    out = subprocess.run([sys.executable, "-m", "pushlab.cli", "walk", *_push_args(pin["config"]), "--via-zenoh",
                          "--json"], capture_output=True, text=True, timeout=110, check=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("name", sorted(IN_PROCESS))
def test_in_process_episode_keeps_its_trajectory(name):
    pin = IN_PROCESS[name]
    summary = _in_process(pin)
    assert (summary["fell"], summary["steps_completed"]) == (pin["fell"], pin["steps_completed"])
    assert summary["trajectory_sha256"] == pin["trajectory_sha256"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("name", sorted(VIA_ZENOH))
def test_lockstep_episode_over_zenoh_keeps_its_trajectory(name):
    pin = VIA_ZENOH[name]
    assert _via_zenoh(pin)["trajectory_sha256"] == pin["trajectory_sha256"]


def record() -> None:
    """Run every pin again and write what it gives now (after a deliberate behaviour change)."""
    out = {}
    for name, pin in PINS.items():
        summary = _via_zenoh(pin) if pin.get("via_zenoh") else _in_process(pin)
        out[name] = {**pin, "trajectory_sha256": summary["trajectory_sha256"], "fell": summary["fell"],
                     "steps_completed": summary["steps_completed"]}
        same = out[name]["trajectory_sha256"] == pin.get("trajectory_sha256")
        print(f"{name}: {'same' if same else 'changed'}, fell {summary['fell']}, steps {summary['steps_completed']}")
    tmp = PINS_FILE.with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=1) + "\n")
    tmp.replace(PINS_FILE)


if __name__ == "__main__":
    record()
