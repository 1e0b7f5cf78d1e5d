"""Controller dispatch without Zenoh: one core per (robot, episode, segment), idempotent resends,
frame shift for resumed segments, drops counted by reason."""

import json
import math

import numpy as np
import pytest

from pushlab.controller.dispatch import CORES_PER_ROBOT, Dispatcher
from pushlab.controller.frames import shift_state, unshift_command
from pushlab.state import JointCommand, RobotState
from pushlab.transport import messages as m


def _state(seq=0, x=0.0) -> RobotState:
    z3 = [0.0, 0.0, 0.0]
    return RobotState(
        seq=seq, t=seq * 0.005, q=[0.1] * 12, qd=[0.0] * 12, base_pos=[x, 0.0, 0.6],
        base_quat=[1.0, 0.0, 0.0, 0.0], base_linvel=z3, base_angvel=z3, accel=[0.0, 0.0, 9.81], gyro=z3,
        com=[x, 0.01, 0.55], com_vel=z3, foot_force=[100.0, 100.0],
        foot_pos=[[x, 0.09, 0.0], [x, -0.09, 0.0]], foot_yaw=[0.0, 0.0], zmp=[x, 0.0],
        foot_cop=[[x, 0.09], None],
    )


class FakeCore:
    """Counts its steps; echoes what it saw in the command so tests can check the frame."""

    built = 0

    def __init__(self, config):
        if config.get("gait") == "broken":
            raise ValueError("no such gait")
        FakeCore.built += 1
        self.steps = 0
        self.config = config

    def step(self, s: RobotState) -> JointCommand:
        if s.q[0] > 10:
            raise RuntimeError("core exploded")
        self.steps += 1
        return JointCommand(
            seq=s.seq, q_des=list(s.q), qd_des=[0.0] * 12, kp=[100.0] * 12, kd=[1.0] * 12,
            tau_ff=[0.0] * 12, zmp_ref=[s.com[0], s.com[1]], com_ref=list(s.com),
            steps_completed=self.steps,
        )


def _send(d: Dispatcher, robot="r1", episode="e1", seq=0, segment=0, origin=None, config=None, **kw):
    s = _state(seq, **kw)
    raw = m.encode_state(robot, episode, config or {"gait": "normal"}, s, segment, origin)
    return d.on_state(f"pushlab/{robot}/state", raw)


def test_one_core_per_episode_and_segment():
    d = Dispatcher(None, FakeCore)
    FakeCore.built = 0
    for seq in range(3):
        robot, raw = _send(d, seq=seq)
        cmd = m.decode_command(raw)
        assert robot == "r1" and cmd.command.seq == seq and cmd.episode == "e1" and cmd.ctrl_us >= 0
    assert FakeCore.built == 1
    _send(d, robot="r2", seq=0)
    _send(d, episode="e2", seq=0)
    _send(d, segment=1, seq=50)
    assert FakeCore.built == 4
    assert d.status("r1")["commands"] == 5 and d.status("r2")["commands"] == 1


def test_a_repeated_state_gets_the_same_answer_without_stepping():
    d = Dispatcher(None, FakeCore)
    _, first = _send(d, seq=0)
    _, again = _send(d, seq=0)
    assert first == again
    assert d.stats["r1"].resent == 1
    _, nxt = _send(d, seq=1)
    assert m.decode_command(nxt).command.steps_completed == 2  # stepped twice, not three times
    assert _send(d, seq=0) is None and d.drops.count(reason="stale") == 1


def test_an_older_segment_is_stale_and_stray_episodes_do_not_evict_the_live_one():
    d = Dispatcher(None, FakeCore)
    _send(d, segment=1, seq=10)
    assert _send(d, segment=0, seq=11) is None
    assert d.drops.count(reason="stale") == 1
    for i in range(CORES_PER_ROBOT - 1):
        _send(d, episode=f"stray{i}", seq=0)
    _, raw = _send(d, segment=1, seq=11)
    assert m.decode_command(raw).command.steps_completed == 2  # the same core went on


def test_resumed_segment_sees_its_own_frame():
    d = Dispatcher(None, FakeCore)
    _, raw = _send(d, segment=1, origin=[1.5, -0.25, 0.0], x=1.5, seq=7)
    cmd = m.decode_command(raw).command
    core = next(iter(d.cores["r1"].values())).core
    assert core.steps == 1
    # the core saw x = 0 (shifted), the command is back in the world frame
    assert cmd.com_ref[0] == 1.5 and cmd.zmp_ref == pytest.approx([1.5, 0.01])


def test_frames_rotate_a_turned_robot_back_to_heading_x():
    yaw = 0.8
    s = _state(x=1.0)
    c, sn = math.cos(yaw), math.sin(yaw)
    s.base_quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    s.foot_yaw = [yaw, yaw]
    s.foot_pos = [[1.0 - 0.09 * sn, 0.09 * c, 0.0], [1.0 + 0.09 * sn, -0.09 * c, 0.0]]
    s.com_vel = [0.3 * c, 0.3 * sn, 0.0]
    sh = shift_state(s, [1.0, 0.0, yaw])
    assert sh.base_quat == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-12)
    assert sh.foot_yaw == pytest.approx([0.0, 0.0])
    assert sh.foot_pos[0] == pytest.approx([0.0, 0.09, 0.0], abs=1e-12)
    assert sh.com_vel == pytest.approx([0.3, 0.0, 0.0], abs=1e-12)
    cmd = FakeCore({}).step(sh)
    assert unshift_command(cmd, [1.0, 0.0, yaw]).com_ref == pytest.approx(s.com)


def test_frames_round_trip():
    s = _state(x=2.0)
    sh = shift_state(s, [2.0, 0.5, 0.0])
    assert sh.base_pos[:2] == [0.0, -0.5] and sh.foot_pos[1][:2] == [0.0, -0.59]
    assert sh.zmp == [0.0, -0.5] and sh.foot_cop[0] == [0.0, 0.09 - 0.5] and sh.foot_cop[1] is None
    assert sh.q == s.q and sh.com[2] == s.com[2]
    c = FakeCore({}).step(sh)
    back = unshift_command(c, [2.0, 0.5, 0.0])
    assert np.allclose(back.com_ref, s.com) and back.q_des == c.q_des


def test_garbage_is_dropped_and_counted():
    d = Dispatcher(None, FakeCore)
    assert d.on_state("pushlab/r1/state", b"\xff") is None
    assert d.on_state("pushlab/r1/state", b'{"schema": "pushlab.state/2"}') is None
    assert d.on_state("pushlab/_x/state", b"{}") is None
    raw = m.encode_state("r2", "e", {}, _state())
    assert d.on_state("pushlab/r1/state", raw) is None  # robot field disagrees with the key
    assert _send(d, config={"gait": "broken"}) is None
    assert _send(d, config={"gait": "broken"}, seq=1) is None  # not rebuilt every tick
    bad = _state()
    bad.q = [11.0] * 12
    assert d.on_state("pushlab/r1/state", m.encode_state("r1", "e9", {}, bad)) is None
    by = d.drops.as_dict()["by_key"]
    assert by["pushlab/r1/state"] == {
        "not_json": 1, "bad_schema": 1, "wrong_robot": 1, "bad_config": 2, "core_error": 1,
    }
    assert by["pushlab/_x/state"] == {"bad_key": 1}
    json.dumps(d.status("r1"))


def test_only_the_robots_served():
    d = Dispatcher({"r1"}, FakeCore)
    assert _send(d, robot="r2") is None and d.drops.total == 0
    assert _send(d, robot="r1") is not None
