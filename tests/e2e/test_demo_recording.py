"""A shortened ``pushlab demo`` (real processes, real Zenoh on loopback), its .rrd files read back.

Two normal-gait episodes (low, high), 4 steps each, a classifier trained on a 16-episode dataset.
Expected rows per entity follow from the episode: ticks ``0..N`` (``N = sim_time * control_hz``,
the sim also publishes the final state), bodies every ``control_hz / BODIES_HZ`` ticks, one push.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pushlab.config import CONTROL_HZ
from pushlab.recorder import layout as L
from pushlab.recorder.readback import column, entity_rows, timelines
from pushlab.robot import JOINT_NAMES
from pushlab.transport import keys

pytestmark = pytest.mark.timeout(240)
R = "walker"
LEVELS = ("low", "high")


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("demo")
    # the dataset in the generating process (--workers 1): the pool is tested in
    # tests/integration/test_dataset_runners.py, here its workers would only add their start-up
    argv = [sys.executable, "-m", "pushlab.cli", "demo", "--levels", ",".join(LEVELS), "--no-crouch",
            "--steps", "4", "--out", str(root / "recordings"), "--models", str(root / "models"),
            "--dataset", str(root / "dataset"), "--train-trials", "16", "--workers", "1", "--json"]
    p = subprocess.run(argv, capture_output=True, text=True, timeout=220, cwd=root,
                       env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["stderr"] = p.stderr
    return out


def test_demo_ran_every_episode_and_stopped_cleanly(demo):
    eps = demo["episodes"]
    assert [e["level"] for e in eps] == list(LEVELS)
    for e in eps:
        assert e["impulse_ns"] > 0 and e["delta_v_mps"] > 0
        assert e["strategy"] in ("none", "ankle", "hip", "step")
        assert isinstance(e["recovered"], bool)
        assert e["region"] != "-"
    assert eps[1]["impulse_ns"] > eps[0]["impulse_ns"]
    assert set(demo["exit_codes"]) == {"router", "sim", "controller", "classifier", "recorder"}
    assert all(code == 0 for code in demo["exit_codes"].values()), demo["exit_codes"]
    assert "services up" in demo["stderr"] and "stopping services" in demo["stderr"]


def test_one_recording_per_episode_with_expected_rows(demo):
    assert len(demo["recordings"]) == len(LEVELS)
    for e in demo["episodes"]:
        path = Path(e["recording"])
        assert path.is_file() and path.name.endswith(f"-{R}-normal-{e['level']}-{e['episode']}.rrd")
        rows = entity_rows(path)
        n = round(e["sim_time_s"] * CONTROL_HZ)
        ticks = n + 1
        for j in JOINT_NAMES:
            assert rows[L.joint(j)] == ticks, j
        for entity in (L.zmp(R, L.MEASURED), L.zmp(R, L.REFERENCE), L.capture_point(R), L.com(R),
                       L.zmp_plot("x", L.MEASURED), L.capture_point_plot("y")):
            assert rows[entity] == ticks, entity
        assert 1 <= rows[L.support_polygon(R)] <= ticks
        every = round(CONTROL_HZ / keys.BODIES_HZ)
        for body in ("trunk", "left_thigh", "right_foot", "ball"):
            assert rows[L.body(R, body)] == n // every + 1, body
        assert rows[L.push_arrow(R)] == 1
        assert rows[L.STRATEGY_LOG] >= 1 and rows[L.SUMMARY] == 1
        assert {L.SIM_TIME, L.STEP} <= timelines(path)
        if e["predicted"] is not None:
            [text] = column(path, L.CLASSIFIER_LOG, "TextLog:text")
            assert f"push: {e['predicted']}" in text[0]


def test_rrd_verify_passes(demo):
    rerun = Path(sys.executable).with_name("rerun")
    p = subprocess.run([str(rerun), "rrd", "verify", *demo["recordings"]], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr


def test_classifier_was_trained_and_asked(demo):
    assert "trained push-" in demo["notes"]["classifier"], demo["notes"]
    assert all(e["predicted"] in ("low", "medium", "medium-high", "high") for e in demo["episodes"])
