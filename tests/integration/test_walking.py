"""The walking humanoid in MuJoCo: five gaits, ZMP measures, pushes, determinism (issue 2)."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from pushlab.config import BALL_MASS_KG, GAIT_NAMES
from pushlab.episode.runner import Episode, EpisodeConfig, EpisodeResult, run_episode
from pushlab.world.pushes import PushSpec

WALK_STEPS = 72  # about 60 s of walking in each gait
#: The five 60 s walks are one fixture: 50-120 s on 2 cores, several times that beside other work.
pytestmark = pytest.mark.timeout(900)


@pytest.fixture(scope="module")
def gait_walks() -> dict[str, tuple[Episode, EpisodeResult]]:
    """One long unpushed walk per gait, run to its end: the episode and its result."""
    walks = {}
    for g in GAIT_NAMES:
        ep = Episode(EpisodeConfig(gait=g, steps=WALK_STEPS))
        walks[g] = (ep, ep.run())
    return walks


@pytest.fixture(scope="module")
def gait_runs(gait_walks) -> dict[str, EpisodeResult]:
    return {g: result for g, (_, result) in gait_walks.items()}


@pytest.mark.parametrize("gait", GAIT_NAMES)
def test_each_gait_walks_72_steps_with_the_zmp_in_the_safe_region(gait_runs, gait):
    s = gait_runs[gait].summary()
    assert not s["fell"]
    assert s["steps_completed"] == WALK_STEPS
    assert s["speed_mps"] >= 0.25
    assert s["distance_m"] > 0.9 * (WALK_STEPS - 1) * s["speed_mps"] * 0.8
    assert abs(s["lateral_offset_m"]) < 0.05  # straight: 1.8-2.4 cm off its line after 14 m
    assert s["zmp_in_support_ratio"] >= 0.99
    assert s["zmp_tracking_rms_m"] <= 0.02
    assert s["zmp_margin_min_m"] > 0.0


@pytest.mark.parametrize("gait", GAIT_NAMES)
def test_no_false_push_detection_in_60_s_of_unpushed_walking(gait_walks, gait):
    ep, _ = gait_walks[gait]
    assert ep.state.t > 59.0 and not ep.fell
    assert ep.controller.detector.detections == []


def test_gaits_differ_in_their_joint_angles(gait_runs):
    from pushlab.robot import joint_index

    knee = [np.mean(gait_runs[g].log["q"][:, joint_index("left_knee")]) for g in GAIT_NAMES]
    assert all(b > a + 0.05 for a, b in zip(knee, knee[1:], strict=False)), knee  # more flexion per crouch level
    com_z = [np.mean(gait_runs[g].log["com"][:, 2]) for g in GAIT_NAMES]
    assert all(b < a - 0.01 for a, b in zip(com_z, com_z[1:], strict=False)), com_z


def test_standing_zmp_is_under_the_com():
    r = run_episode(EpisodeConfig(steps=0))
    tail = slice(-40, None)
    dist = np.hypot(*(r.log["zmp"][tail] - r.log["com"][tail, :2]).T)
    assert dist.max() < 0.005


def test_same_seed_same_trajectory_hash_and_different_seed_differs():
    cfg = dict(gait="crouch1", steps=4, pushes=[PushSpec("medium", 2.2, 20.0)])
    a = run_episode(EpisodeConfig(seed=3, **cfg)).summary()
    b = run_episode(EpisodeConfig(seed=3, **cfg)).summary()
    c = run_episode(EpisodeConfig(seed=4, **cfg)).summary()
    assert a["trajectory_sha256"] == b["trajectory_sha256"]
    assert a["pushes"][0]["ball_speed_mps"] != c["pushes"][0]["ball_speed_mps"]  # the seed jitters the level
    assert a["trajectory_sha256"] != c["trajectory_sha256"]


def test_ball_push_impulse_is_the_balls_momentum_change_and_moves_the_com():
    ep = Episode(EpisodeConfig(steps=6, control_hz=1000, pushes=[PushSpec("medium", 2.0, 0.0)]))
    w = ep.world
    adr = w.delivery.ball_vadr
    velocities = []
    while ep.tick():
        if w.data.qpos[w.delivery.ball_qadr + 2] > -1.0:  # ball in flight (not parked)
            velocities.append(w.data.qvel[adr : adr + 3].copy())
        if w.pushes:
            break
    rec = w.pushes[0]
    launched = velocities[0]
    assert np.linalg.norm(launched) > 2.9
    last = velocities[-1]  # the ball just after it left the trunk
    impulse = BALL_MASS_KG * (launched - last)
    assert np.allclose(rec.impulse_vec, impulse, rtol=1e-9, atol=1e-9)
    assert rec.impulse_ns == pytest.approx(np.linalg.norm(impulse[:2]), rel=0.01)  # along the push direction
    # the robot gains about that momentum (ground forces act too, over the short contact)
    assert rec.delta_v_mps == pytest.approx(rec.impulse_ns / w.geo.mass, rel=0.3)


def test_exact_impulse_mode_delivers_the_requested_impulse_in_any_direction():
    for angle in (0.0, 90.0, 180.0):
        r = run_episode(EpisodeConfig(steps=4, pushes=[PushSpec("impulse", 2.0, angle, impulse_ns=5.0)]))
        p = r.summary()["pushes"][0]
        assert p["mode"] == "impulse"
        assert p["impulse_ns"] == pytest.approx(5.0, rel=1e-9)
        dv = np.subtract(p["com_vel_after"], p["com_vel_before"])[:2]
        direction = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
        assert np.dot(dv, direction) > 0.6 * 5.0 / 31.4  # the COM moves the way the push acts
        assert p["delta_v_mps"] > 0.1


def test_contact_forces_add_up_to_the_weight_when_standing():
    ep = Episode(EpisodeConfig(steps=0))
    for _ in range(200):
        ep.tick()
    total = sum(ep.plant.truth.foot_force)  # ground truth: the plant's contact forces
    assert total == pytest.approx(ep.world.geo.mass * 9.81, rel=0.02)
    assert isinstance(ep.world.model, mujoco.MjModel)


def test_walk_cli_prints_one_json_object():
    out = subprocess.run(
        [sys.executable, "-m", "pushlab.cli", "walk", "--steps", "2", "--push", "low@1.5:90", "--json"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    s = json.loads(out)
    for key in (
        "fell", "steps_completed", "sim_time_s", "wall_time_s", "distance_m", "zmp_in_support_ratio",
        "zmp_margin_min_m", "zmp_tracking_rms_m", "pushes", "trajectory_sha256",
    ):
        assert key in s
    assert s["pushes"][0]["level"] == "low" and s["pushes"][0]["angle_deg"] == 90.0
    cmd = [sys.executable, "-m", "pushlab.cli", "walk", "--push", "huge@1"]
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 2 and "LEVEL@T_SECONDS" in bad.stderr
