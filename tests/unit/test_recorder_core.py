"""The recorder core fed events directly (no Zenoh): rows per entity, episodes, lingering, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pushlab.robot import JOINT_NAMES
from pushlab.transport import keys

pytest.importorskip("rerun")

from pushlab.recorder import layout as L  # noqa: E402
from pushlab.recorder.core import RecorderCore  # noqa: E402
from pushlab.recorder.model import shipped  # noqa: E402
from pushlab.recorder.predictions import encode_prediction, prediction_key  # noqa: E402
from pushlab.recorder.readback import column, entity_rows, timelines  # noqa: E402
from pushlab.recorder.recording import PARKED_SCALE, polygon_changed  # noqa: E402
from pushlab.recorder.replay import episode_events  # noqa: E402

R = "walker"


@pytest.fixture(scope="module")
def events() -> list[tuple[str, bytes]]:
    from pushlab.episode.runner import EpisodeConfig, PushSpec

    cfg = EpisodeConfig(gait="normal", steps=2, pushes=[PushSpec("low", 1.6)])
    return list(episode_events(cfg, robot=R, episode="ep0000000001"))


def _stream(key: str) -> str:
    return key.rsplit("/", 1)[1]


def _count(events, stream: str) -> int:
    return sum(1 for k, _ in events if _stream(k) == stream)


def _record(tmp_path: Path, evs, **kw) -> RecorderCore:
    core = RecorderCore(tmp_path, models=lambda robot: shipped(), **kw)
    for k, p in evs:
        core.handle(k, p)
    core.close_all()
    return core


def test_one_file_with_expected_rows(tmp_path, events):
    core = _record(tmp_path, events, flush_rows=128)  # several flushes
    [c] = core.closed
    assert c.complete and c.gaps == 0
    assert c.path.name.endswith(f"-{R}-normal-low-ep0000000001.rrd")
    assert not list(tmp_path.glob(".*.part"))
    rows = entity_rows(c.path)
    ticks = _count(events, keys.JOINTS)
    assert ticks == _count(events, keys.ZMP) > 100
    for name in JOINT_NAMES:
        assert rows[L.joint(name)] == ticks
    for path in (L.zmp(R, L.MEASURED), L.zmp(R, L.REFERENCE), L.capture_point(R), L.com(R),
                 L.zmp_plot("x", L.MEASURED), L.capture_point_plot("y")):
        assert rows[path] == ticks, path
    n_bodies = _count(events, keys.BODIES)
    for body in ("trunk", "left_foot", "right_shank", "ball"):
        assert rows[L.body(R, body)] == n_bodies
    assert L.body(R, "left_hip_yaw_link") not in rows  # no shapes, nothing to pose
    assert rows[L.push_arrow(R)] == 1
    assert rows[L.STRATEGY_LOG] == _count(events, keys.STRATEGY)
    assert rows[L.SUMMARY] == 1
    assert 1 <= rows[L.support_polygon(R)] == c.rows["support_polygon"] <= ticks
    assert any(p.startswith(f"{L.world(R)}/com_path/") for p in rows)
    assert {L.SIM_TIME, L.STEP} <= timelines(c.path)
    static = entity_rows(c.path, static=True)
    assert static[f"{L.body_geoms(R, 'left_thigh')}/capsule"] == 1
    assert static[f"{L.body_geoms(R, 'trunk')}/box"] == 1


def test_support_polygon_rows_follow_changes(tmp_path, events):
    core = _record(tmp_path, events)
    last, expected = None, 0
    for k, p in events:
        if _stream(k) == keys.ZMP:
            poly = json.loads(p)["support_polygon"] or []
            if polygon_changed(last, poly):
                expected += 1
                last = poly
    assert core.closed[0].rows["support_polygon"] == expected


def test_rrd_verify_passes(tmp_path, events):
    core = _record(tmp_path, events)
    rerun = Path(sys.executable).with_name("rerun")
    out = subprocess.run([str(rerun), "rrd", "verify", str(core.closed[0].path)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr


def test_prediction_within_linger_lands_in_the_recording(tmp_path, events):
    now = [0.0]
    core = RecorderCore(tmp_path, models=lambda r: None, linger_s=2.0, clock=lambda: now[0])
    for k, p in events:
        core.handle(k, p)
    assert core.open  # the summary arrived; lingering
    core.handle(prediction_key(R), encode_prediction(R, "ep0000000001", "push", "low", "push-v1", truth="low"))
    now[0] = 5.0
    core.poll()
    assert not core.open and len(core.closed) == 1
    core.handle(prediction_key(R), encode_prediction(R, "ep0000000001", "push", "high"))
    assert core.dropped["late_prediction"] == 1
    texts = column(core.closed[0].path, L.CLASSIFIER_LOG, "TextLog:text")
    assert texts and "push: low (true low)" in texts[0][0]


def test_two_robots_interleaved_give_two_files(tmp_path, events):
    other = [(k.replace(f"/{R}/", "/r2/"), p.replace(b'"robot":"walker"', b'"robot":"r2"')
              .replace(b"ep0000000001", b"ep0000000002")) for k, p in events]
    mixed = [e for pair in zip(events, other, strict=True) for e in pair]
    core = _record(tmp_path, mixed)
    assert sorted((c.robot, c.episode) for c in core.closed) == [("r2", "ep0000000002"), (R, "ep0000000001")]
    rows = [entity_rows(c.path) for c in core.closed]
    assert rows[0][L.joint("left_knee")] == rows[1][L.joint("left_knee")] == _count(events, keys.JOINTS)
    assert L.joint("left_knee") in rows[1] and any(p.startswith("world/r2/") for p in rows[1])


def test_a_missing_tick_is_counted_as_a_gap(tmp_path, events):
    joints = [i for i, (k, _) in enumerate(events) if _stream(k) == keys.JOINTS]
    holed = [e for i, e in enumerate(events) if i != joints[50]]
    core = _record(tmp_path, holed)
    assert core.closed[0].gaps == 1
    assert core.closed[0].rows["joints"] == len(joints) - 1


def test_bad_input_is_counted_not_raised(tmp_path, events):
    core = RecorderCore(tmp_path, models=lambda r: None, linger_s=0)
    core.handle(keys.joints_key(R), b"not json")
    core.handle(keys.zmp_key(R), b'{"schema": "pushlab.joints/1", "episode": "x"}')
    core.handle(keys.joints_key(R), b'{"schema": "pushlab.joints/1", "episode": "e1", "seq": 0}')  # no q
    core.handle("other/thing", b"{}")
    core.handle(keys.state_key(R), b"\x00 not even parsed")
    core.handle(keys.truth_key(R), b"\x00 nor is ground truth")
    core.handle(keys.status_key(R), b'{"schema": "pushlab.status/1", "state": "idle"}')
    assert core.dropped["not_json"] == 1
    assert core.dropped["bad_schema"] == 1
    assert core.dropped["bad_joints"] == 1
    assert core.dropped["not_a_robot_key"] == 1
    assert core.counts["skipped"] == 2
    assert core.counts["status_no_episode"] == 1
    for k, p in events:  # still records the good episode afterwards
        core.handle(k, p)
    assert any(c.episode == "ep0000000001" and c.complete for c in core.closed)


def test_status_before_any_tick_does_not_open_a_recording(tmp_path):
    core = RecorderCore(tmp_path, models=lambda r: None)
    core.handle(keys.status_key(R), b'{"schema": "pushlab.status/1", "episode": "e9", "state": "waiting"}')
    assert not core.open and core.dropped["before_episode_status"] == 1


def test_unfinished_episode_is_kept_on_close(tmp_path, events):
    half = events[: len(events) // 2]
    core = _record(tmp_path, half)
    [c] = core.closed
    assert not c.complete and "-unfinished-" in c.path.name
    assert entity_rows(c.path)[L.joint("right_knee")] == _count(half, keys.JOINTS)


def test_serve_grpc_streams_too_and_closes_promptly(tmp_path, events):
    import time

    from pushlab.recorder.service import grpc_hub
    from pushlab.transport.zenoh_config import free_port

    hub, url = grpc_hub(free_port())
    assert url.startswith("rerun+http://127.0.0.1:")
    t0 = time.perf_counter()
    core = _record(tmp_path, events, grpc_url=url)
    assert time.perf_counter() - t0 < 10.0
    assert entity_rows(core.closed[0].path)[L.joint("left_knee")] == _count(events, keys.JOINTS)
    del hub


def test_only_the_sims_status_changes_are_logged(tmp_path, events):
    core = RecorderCore(tmp_path, models=lambda r: None)
    for k, p in events[:10]:
        core.handle(k, p)

    def status(**body) -> bytes:
        return json.dumps({"schema": "pushlab.status/1", "robot": R, "episode": "ep0000000001", **body}).encode()

    for body in ({"role": "sim", "state": "running", "health": "ok"}, {"role": "sim", "state": "running",
                 "health": "ok"}, {"role": "controller", "health": "ok", "states": 3},
                 {"role": "sim", "state": "degraded", "health": "degraded", "degraded": True,
                  "degrade_reason": "no command (timeout)"}):
        core.handle(keys.status_key(R), status(**body))
    [c] = core.close_all()
    assert c.rows["status"] == 2
    texts = [t[0] for t in column(c.path, L.STATUS_LOG, "TextLog:text")]
    assert texts == ["sim running / ok", "sim degraded / degraded (no command (timeout))"]


def test_parked_ball_is_hidden_and_shown_in_flight(tmp_path, events):
    core = _record(tmp_path, events, flush_rows=64)
    scales = column(core.closed[0].path, L.ball(R), "Transform3D:scale")
    flat = {tuple(float(v) for v in s[0]) for s in scales}
    tiny = float(np.float32(PARKED_SCALE))
    assert flat == {(tiny, tiny, tiny), (1.0, 1.0, 1.0)}  # parked under the floor (hidden), then flying
    assert len(scales) == _count(events, keys.BODIES)
