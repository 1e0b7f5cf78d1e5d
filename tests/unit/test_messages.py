"""Message codecs: exact float round trip, schema checks, precise errors, drop counters."""

import json
import math

import numpy as np
import pytest

from pushlab.robot import NUM_JOINTS
from pushlab.state import JointCommand, RobotState
from pushlab.transport import messages as m


def _state(rng, seq=7) -> RobotState:
    v = lambda n: [float(x) for x in rng.standard_normal(n) * 10 ** rng.uniform(-9, 3, n)]  # noqa: E731
    return RobotState(
        seq=seq, t=float(rng.random()), q=v(12), qd=v(12), base_pos=v(3), base_quat=v(4),
        base_linvel=v(3), base_angvel=v(3), accel=v(3), gyro=v(3), com=v(3), com_vel=v(3),
        foot_force=v(2), foot_pos=[v(3), v(3)], foot_yaw=v(2), zmp=v(2), foot_cop=[v(2), None],
    )


def _command(rng, seq=7) -> JointCommand:
    v = lambda n: [float(x) for x in rng.standard_normal(n) / 3]  # noqa: E731
    return JointCommand(seq=seq, q_des=v(12), qd_des=v(12), kp=v(12), kd=v(12), tau_ff=v(12),
                        strategy="ankle", zmp_ref=v(2), com_ref=v(3), support="left",
                        steps_completed=2)


@pytest.fixture(autouse=True, params=["stdlib", "orjson"])
def codec(request, monkeypatch):
    """Every test with the standard-library codec and, where it is installed, with orjson."""
    if request.param == "orjson":
        monkeypatch.setattr(m, "_orjson", pytest.importorskip("orjson"))
        monkeypatch.setattr(m, "_ORJSON_OPTS", m._orjson.OPT_SERIALIZE_NUMPY)
    else:
        monkeypatch.setattr(m, "_orjson", None)
    return request.param


def _bits(x):
    return np.asarray(x, dtype=np.float64).view(np.uint64).tolist()


def test_state_round_trip_is_bit_exact():
    rng = np.random.default_rng(0)
    for i in range(50):
        s = _state(rng, seq=i)
        s.q[0] = -0.0
        raw = m.encode_state("r1", "ep-1", {"gait": "normal"}, s)
        msg = m.decode_state(raw)
        assert (msg.robot, msg.episode, msg.config) == ("r1", "ep-1", {"gait": "normal"})
        assert msg.state == s
        assert _bits(msg.state.q) == _bits(s.q) and math.copysign(1, msg.state.q[0]) == -1
        obj = json.loads(raw)
        assert obj["schema"] == "pushlab.state/1" and list(obj)[:2] == ["schema", "robot"]


def test_state_without_contact_has_null_zmp():
    s = _state(np.random.default_rng(1))
    s.zmp = None
    s.foot_cop = [None, None]
    msg = m.decode_state(m.encode_state("r", "e", {}, s, segment=2, origin=[0.5, -0.25, 0.1]))
    assert msg.state.zmp is None and msg.state.foot_cop == [None, None]
    assert (msg.segment, msg.origin) == (2, [0.5, -0.25, 0.1])


def test_command_round_trip_is_bit_exact():
    rng = np.random.default_rng(2)
    c = _command(rng)
    msg = m.decode_command(m.encode_command("r1", "ep", c))
    assert msg.command == c and msg.robot == "r1" and msg.episode == "ep"
    assert _bits(msg.command.kp) == _bits(c.kp)


@pytest.mark.parametrize(
    "payload, reason",
    [
        (b"\xff\xfe", "not_json"),
        (b"hello", "not_json"),
        (b"", "not_json"),
        (b"[1,2]", "not_object"),
        (b'{"seq": 1}', "bad_schema"),
        (b'{"schema": "pushlab.state/0"}', "bad_schema"),
        (b'{"schema": "pushlab.command/1"}', "bad_schema"),
        (b'{"schema": "pushlab.state/1", "robot": "r"}', "missing_field"),
        (b'{"schema": "pushlab.state/1", "robot": "r", "episode": "e", "segment": 0}', "missing_field"),
    ],
)
def test_decode_errors_have_reasons(payload, reason):
    with pytest.raises(m.DecodeError) as exc:
        m.decode_state(payload)
    assert exc.value.reason == reason
    assert reason in str(exc.value)


@pytest.mark.parametrize(
    "field, value",
    [("q", [0.0] * 11), ("q", ["a"] * 12), ("seq", -1), ("seq", 1.5), ("t", "now"),
     ("foot_pos", [["x", 0, 0]]), ("zmp", "here"), ("foot_cop", [None, ["a"]]), ("robot", 5),
     ("episode", None), ("config", []), ("segment", -2), ("origin", [0.0, 0.0]), ("q", [float("nan")] * 12),
     ("qd", [1e308] * 12), ("com", [0.0, True, None])],
)
def test_state_with_bad_fields_is_rejected(field, value):
    obj = json.loads(m.encode_state("r", "e", {}, _state(np.random.default_rng(3))))
    obj[field] = value
    with pytest.raises(m.DecodeError) as exc:
        m.decode_state(json.dumps(obj).encode())
    if exc.value.reason == "not_json":  # orjson refuses the NaN token outright
        assert "NaN" in json.dumps(obj)
        return
    assert exc.value.reason == "bad_field"
    assert field in str(exc.value)


def test_command_must_be_finite_and_complete():
    obj = json.loads(m.encode_command("r", "e", _command(np.random.default_rng(4))))
    obj["kp"] = [1.0] * (NUM_JOINTS - 1)
    with pytest.raises(m.DecodeError, match="kp"):
        m.decode_command(json.dumps(obj))
    obj = json.loads(m.encode_command("r", "e", _command(np.random.default_rng(4))))
    del obj["done"]
    with pytest.raises(m.DecodeError, match="done"):
        m.decode_command(json.dumps(obj))


def test_random_floats_survive_exactly():
    rng = np.random.default_rng(7)
    xs = [float(x) for x in rng.standard_normal(20000) * 10.0 ** rng.uniform(-300, 300, 20000)]
    xs += [5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, -0.0, 0.1, 1 / 3]
    back = m.loads(m.dumps({"xs": xs}))["xs"]
    assert _bits(back) == _bits(xs)
    assert json.loads(m.dumps({"xs": xs}))["xs"] == xs  # any JSON parser reads the same numbers


def test_non_finite_floats_become_null_and_numpy_is_accepted():
    raw = m.encode("zmp", {"margin": float("nan"), "zmp": np.array([1.5, np.inf]), "n": np.int64(3)}, "r")
    obj = json.loads(raw)
    assert obj == {"schema": "pushlab.zmp/1", "robot": "r", "margin": None, "zmp": [1.5, None], "n": 3}
    assert b"NaN" not in raw and b"Infinity" not in raw


def test_zbytes_like_payloads():
    class Z:
        def to_bytes(self):
            return b'{"schema": "pushlab.status/1"}'

    assert m.decode(Z(), "status") == {"schema": "pushlab.status/1"}


def test_drop_counter():
    c = m.DropCounter()
    c.add("pushlab/r/command", "not_json")
    c.add("pushlab/r/command", "not_json")
    c.add("pushlab/r/control/start", "bad_request")
    assert c.total == 3
    assert c.count(reason="not_json") == 2 and c.count(key="pushlab/r/control/start") == 1
    assert c.as_dict() == {
        "total": 3,
        "by_key": {"pushlab/r/command": {"not_json": 2}, "pushlab/r/control/start": {"bad_request": 1}},
    }


def test_start_request_defaults_and_episode_dict():
    r = m.parse_request("start", b'{"gait": "crouch2"}')
    assert r.clock == "lockstep" and r.steps == 10 and r.pushes == []
    r = m.parse_request(
        "start",
        json.dumps({"gait": "normal", "steps": 4, "speed": 0.3, "seed": 3, "clock": "realtime",
                    "pushes": [{"level": "medium", "time_s": 1.2, "angle_deg": 10}]}),
    )
    d = r.episode_dict()
    assert "clock" not in d and d["steps"] == 4 and d["pushes"] == [
        {"level": "medium", "time_s": 1.2, "angle_deg": 10.0}
    ]


@pytest.mark.parametrize(
    "verb, payload, words",
    [
        ("start", b"{", ["not JSON"]),
        ("start", b"[]", ["JSON object"]),
        ("start", b"{}", ["gait", "Field required"]),
        ("start", b'{"gait": "moonwalk"}', ["gait", "normal"]),
        ("start", b'{"gait": "normal", "steps": -1}', ["steps", "greater than or equal to 0"]),
        ("start", b'{"gait": "normal", "clock": "fast"}', ["clock"]),
        ("start", b'{"gait": "normal", "control_hz": 300}', ["control_hz", "divide"]),
        ("start", b'{"gait": "normal", "pushes": [{"level": "huge", "time_s": 1}]}', ["pushes.0.level"]),
        ("start", b'{"gait": "normal", "pushes": [{"level": "low"}]}', ["pushes.0.time_s"]),
        ("start", b'{"gait": "normal", "bogus": 1}', ["bogus", "Extra inputs"]),
        ("push", b'{"angle_deg": 3}', ["level"]),
        ("stop", b'{"now": true}', ["now"]),
        ("warp", b"{}", ["unknown verb"]),
    ],
)
def test_bad_requests_get_precise_reasons(verb, payload, words):
    with pytest.raises(m.RequestError) as exc:
        m.parse_request(verb, payload)
    for w in words:
        assert w in str(exc.value)


def test_empty_payload_is_an_empty_request():
    assert m.parse_request("stop", None) == m.EmptyRequest()
    assert m.parse_request("reset", b"  ") == m.EmptyRequest()
    assert m.parse_request("push", b'{"level": "high"}').time_s is None


def test_replies():
    ok = json.loads(m.reply("start", "r1", episode="e1"))
    assert ok == {"schema": "pushlab.reply/1", "robot": "r1", "verb": "start", "ok": True, "episode": "e1"}
    err = json.loads(m.error_body("start", "r1", "steps: bad"))
    assert err["ok"] is False and err["error"] == "steps: bad"
