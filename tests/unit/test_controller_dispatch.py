"""Controller dispatch without Zenoh: only states sealed with the held lease's key are read, one
core per (robot, episode, segment), idempotent resends, body-frame readings passed through and the
plan mapped back to the world for resumed segments, drops counted by reason."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from pushlab.controller.dispatch import CORES_PER_ROBOT, Dispatcher, HeldLease
from pushlab.controller.frames import unshift_command
from pushlab.state import JointCommand, SensorReadings
from pushlab.transport import auth
from pushlab.transport import messages as m
from pushlab.transport.limits import MAX_PAYLOAD_BYTES

KEY = auth.new_key()

#: Where FakeCore puts its COM and estimate, in its own (segment) frame.
SEG_COM = [0.0, 0.01, 0.55]


def _state(seq=0) -> SensorReadings:
    z3 = [0.0, 0.0, 0.0]
    return SensorReadings(seq=seq, t=seq * 0.005, q=[0.1] * 12, qd=[0.0] * 12, accel=[[0.0, 0.0, 9.81]] * 5,
                          gyro=[z3] * 5, ankle_force=[[1.0, 0.0, 150.0], [0.0, -1.0, 150.0]],
                          ankle_torque=[[0.0, 0.5, 0.0], z3])


class FakeCore:
    """Counts its steps, keeps the readings it saw; plans and estimates in its own frame."""

    built = 0

    def __init__(self, config):
        if config.get("gait") == "broken":
            raise ValueError("no such gait")
        FakeCore.built += 1
        self.steps = 0
        self.config = config
        self.seen: list[SensorReadings] = []

    def step(self, s: SensorReadings) -> JointCommand:
        if s.q[0] > 10:
            raise RuntimeError("core exploded")
        self.steps += 1
        self.seen.append(s)
        return JointCommand(
            seq=s.seq, q_des=list(s.q), qd_des=[0.0] * 12, kp=[100.0] * 12, kd=[1.0] * 12,
            tau_ff=[0.0] * 12, zmp_ref=SEG_COM[:2], com_ref=list(SEG_COM), steps_completed=self.steps,
            est_base_pos=[0.0, 0.0, 0.6], est_com=list(SEG_COM), est_com_vel=[0.3, 0.0, 0.0],
            est_base_linvel=[0.3, 0.0, 0.0], est_zmp=SEG_COM[:2], est_foot_force=[150.0, 150.0],
        )


def _send(d: Dispatcher, robot="r1", episode="e1", seq=0, segment=0, origin=None, config=None, key=KEY):
    s = _state(seq)
    d.leases.setdefault(robot, HeldLease(1, KEY))
    raw = m.encode_state(robot, episode, config or {"gait": "normal"}, s, segment, origin, lease=1)
    return d.on_state(f"pushlab/{robot}/state", auth.seal(key, raw))


def _unsealed(raw: bytes) -> bytes:
    body = auth.unseal(KEY, raw)
    assert body is not None, "the command is sealed with the lease's key"
    return body


def test_one_core_per_episode_and_segment():
    d = Dispatcher(None, FakeCore)
    FakeCore.built = 0
    for seq in range(3):
        robot, raw = _send(d, seq=seq)
        cmd = m.decode_command(_unsealed(raw))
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
    assert m.decode_command(_unsealed(nxt)).command.steps_completed == 2  # stepped twice, not three times
    assert _send(d, seq=0) is None and d.drops.count(reason="stale") == 1


def test_an_older_segment_is_stale_and_stray_episodes_do_not_evict_the_live_one():
    d = Dispatcher(None, FakeCore)
    _send(d, segment=1, seq=10)
    assert _send(d, segment=0, seq=11) is None
    assert d.drops.count(reason="stale") == 1
    for i in range(CORES_PER_ROBOT - 1):
        _send(d, episode=f"stray{i}", seq=0)
    _, raw = _send(d, segment=1, seq=11)
    assert m.decode_command(_unsealed(raw)).command.steps_completed == 2  # the same core went on


def test_resumed_segment_gets_the_readings_as_sent_and_answers_in_the_world():
    d = Dispatcher(None, FakeCore)
    _, raw = _send(d, segment=1, origin=[1.5, -0.25, 0.0], seq=7)
    cmd = m.decode_command(_unsealed(raw)).command
    core = next(iter(d.cores["r1"].values())).core
    assert core.steps == 1 and core.seen == [_state(7)]  # body-frame readings: nothing to shift
    assert cmd.com_ref == pytest.approx([1.5, -0.24, 0.55]) and cmd.zmp_ref == pytest.approx([1.5, -0.24])
    assert cmd.est_com == pytest.approx([1.5, -0.24, 0.55]) and cmd.est_zmp == pytest.approx([1.5, -0.24])
    assert cmd.est_base_pos == pytest.approx([1.5, -0.25, 0.6]) and cmd.est_com_vel == [0.3, 0.0, 0.0]


def test_segment_zero_is_passed_through_untouched():
    d = Dispatcher(None, FakeCore)
    cmd = m.decode_command(_unsealed(_send(d, seq=3)[1])).command
    assert cmd == replace(FakeCore({}).step(_state(3)), steps_completed=1)


def _rot(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_frames_rotate_a_turned_segment_back_to_the_world():
    yaw, pitch = 0.8, 0.05
    c, sn = math.cos(yaw), math.sin(yaw)
    cmd = FakeCore({}).step(_state())
    cmd.est_base_quat = [math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0]  # leaning forward, heading +x
    cmd.est_zmp = [0.1, 0.0]
    w = unshift_command(cmd, [1.0, 0.0, yaw])
    assert w.com_ref == pytest.approx([1.0 - 0.01 * sn, 0.01 * c, 0.55])
    assert w.est_zmp == pytest.approx([1.0 + 0.1 * c, 0.1 * sn]) and w.est_base_pos == pytest.approx([1.0, 0.0, 0.6])
    assert w.est_base_linvel == pytest.approx([0.3 * c, 0.3 * sn, 0.0])
    assert w.est_com_vel == pytest.approx([0.3 * c, 0.3 * sn, 0.0])
    rz = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
    assert np.allclose(_rot(w.est_base_quat), rz @ _rot(cmd.est_base_quat), atol=1e-12)
    assert w.q_des == cmd.q_des and w.est_foot_force == cmd.est_foot_force
    cmd.est_zmp = None  # no loaded foot: nothing to map
    assert unshift_command(cmd, [1.0, 0.0, yaw]).est_zmp is None


def test_garbage_is_dropped_and_counted():
    d = Dispatcher(None, FakeCore)
    d.leases["r1"] = HeldLease(1, KEY)
    assert d.on_state("pushlab/r1/state", auth.seal(KEY, b"{\xff}")) is None
    assert d.on_state("pushlab/r1/state", auth.seal(KEY, b'{"schema": "pushlab.state/2"}')) is None
    assert d.on_state("pushlab/_x/state", b"{}") is None
    raw = m.encode_state("r2", "e", {}, _state())
    assert d.on_state("pushlab/r1/state", auth.seal(KEY, raw)) is None  # robot field disagrees with the key
    assert _send(d, config={"gait": "broken"}) is None
    assert _send(d, config={"gait": "broken"}, seq=1) is None  # not rebuilt every tick
    bad = _state()
    bad.q = [11.0] * 12
    assert d.on_state("pushlab/r1/state", auth.seal(KEY, m.encode_state("r1", "e9", {}, bad))) is None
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


def test_states_without_the_leases_seal_are_dropped_before_any_core_is_built():
    """Forged states (another key, no seal, a huge seq, fake episodes) and states of a robot whose
    lease this controller does not hold: dropped and counted, no core built, the live one goes on."""
    d = Dispatcher(None, FakeCore, instance="c1")
    FakeCore.built = 0
    _send(d, seq=5)
    other = auth.new_key()
    assert _send(d, seq=10**9, key=other) is None  # a forged seq cannot make the live stream stale
    for i in range(20):
        assert _send(d, episode=f"fake{i}", seq=0, key=other) is None
    raw = m.encode_state("r1", "fake", {"gait": "normal"}, _state(), lease=1)
    assert d.on_state("pushlab/r1/state", raw) is None  # not sealed at all
    assert d.on_state("pushlab/r1/state", raw[:-1] + b',"mac":"' + b"0" * 64 + b'"}') is None
    assert d.on_state("pushlab/r1/state", b"{" + b" " * MAX_PAYLOAD_BYTES + b"}") is None
    assert d.on_state("pushlab/r3/state", auth.seal(KEY, raw)) is None  # no lease held for r3
    assert FakeCore.built == 1 and d.want_lease == {"r1", "r3"}
    by = d.drops.as_dict()["by_key"]
    assert by["pushlab/r1/state"] == {"bad_mac": 23, "too_large": 1}
    assert by["pushlab/r3/state"] == {"no_lease": 1}
    robot, cmd = _send(d, seq=6)
    body = m.decode_command(_unsealed(cmd))
    assert body.command.seq == 6 and body.command.steps_completed == 2  # the live core went on
    assert json.loads(cmd)["instance"] == "c1" and json.loads(cmd)["lease"] == 1
