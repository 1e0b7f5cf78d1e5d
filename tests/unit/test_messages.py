"""Message codecs: exact float round trip, schema checks, precise errors, drop counters, seals, limits."""

import hashlib
import hmac
import json
import math
from dataclasses import fields

import numpy as np
import pytest

from pushlab.episode.config import EpisodeConfig
from pushlab.robot import NUM_JOINTS
from pushlab.state import JointCommand, SensorReadings
from pushlab.transport import auth, limits
from pushlab.transport import codec as json_codec
from pushlab.transport import messages as m
from pushlab.transport import requests as rq
from pushlab.transport.limits import MAX_PAYLOAD_BYTES
from pushlab.world.truth import GroundTruth

#: Ground-truth fields the sensor readings do not have (none of them may travel on ``state``).
TRUTH_ONLY = {f.name for f in fields(GroundTruth)} - {f.name for f in fields(SensorReadings)}


def _v(rng):
    return lambda n: [float(x) for x in rng.standard_normal(n) * 10 ** rng.uniform(-9, 3, n)]


def _state(rng, seq=7, samples=5) -> SensorReadings:
    v = _v(rng)
    return SensorReadings(
        seq=seq, t=float(rng.random()), q=v(12), qd=v(12), accel=[v(3) for _ in range(samples)],
        gyro=[v(3) for _ in range(samples)], ankle_force=[v(3), v(3)], ankle_torque=[v(3), v(3)],
    )


def _truth(rng, seq=7) -> GroundTruth:
    v = _v(rng)
    return GroundTruth(
        seq=seq, t=float(rng.random()), q=v(12), qd=v(12), base_pos=v(3), base_quat=v(4),
        base_linvel=v(3), base_angvel=v(3), com=v(3), com_vel=v(3),
        foot_force=v(2), foot_pos=[v(3), v(3)], foot_yaw=v(2), zmp=v(2), foot_cop=[v(2), None],
    )


def _command(rng, seq=7) -> JointCommand:
    v = lambda n: [float(x) for x in rng.standard_normal(n) / 3]  # noqa: E731
    return JointCommand(seq=seq, q_des=v(12), qd_des=v(12), kp=v(12), kd=v(12), tau_ff=v(12),
                        strategy="ankle", zmp_ref=v(2), com_ref=v(3), support="left",
                        steps_completed=2, est_base_pos=v(3), est_base_quat=v(4), est_base_linvel=v(3),
                        est_com=v(3), est_com_vel=v(3), est_zmp=v(2), est_foot_force=v(2))


@pytest.fixture(autouse=True, params=["stdlib", "orjson"])
def codec(request, monkeypatch):
    """Every test with the standard-library codec and, where it is installed, with orjson."""
    if request.param == "orjson":
        monkeypatch.setattr(json_codec, "_orjson", pytest.importorskip("orjson"))
        monkeypatch.setattr(json_codec, "_ORJSON_OPTS", json_codec._orjson.OPT_SERIALIZE_NUMPY)
    else:
        monkeypatch.setattr(json_codec, "_orjson", None)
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


def test_state_carries_the_readings_and_no_ground_truth():
    s = _state(np.random.default_rng(1), samples=1)  # any number of IMU samples from 1 up
    obj = json.loads(m.encode_state("r", "e", {}, s, segment=2, origin=[0.5, -0.25, 0.1]))
    assert not TRUTH_ONLY & set(obj) and {"base_pos", "com", "zmp", "foot_pos"} <= TRUTH_ONLY
    msg = m.decode_state(json.dumps(obj))
    assert msg.state == s and (msg.segment, msg.origin) == (2, [0.5, -0.25, 0.1])


def test_truth_round_trip_is_bit_exact_and_keeps_a_null_zmp():
    rng = np.random.default_rng(11)
    for zmp, cop in (([0.1, -0.2], [[0.1, 0.09], None]), (None, [None, None])):
        g = _truth(rng, seq=3)
        g.zmp, g.foot_cop = zmp, cop
        raw = m.encode("truth", {"episode": "ep", **m.truth_body(g)}, "r1")
        msg = m.decode_stream("truth", raw)
        assert isinstance(msg, m.TruthMsg) and (msg.robot, msg.episode) == ("r1", "ep")
        assert msg.ground_truth() == g and _bits(msg.com) == _bits(g.com)
        assert json.loads(raw)["schema"] == "pushlab.truth/1"


def test_command_round_trip_is_bit_exact():
    rng = np.random.default_rng(2)
    c = _command(rng)
    msg = m.decode_command(m.encode_command("r1", "ep", c))
    assert msg.command == c and msg.robot == "r1" and msg.episode == "ep"
    assert _bits(msg.command.kp) == _bits(c.kp) and _bits(msg.command.est_com_vel) == _bits(c.est_com_vel)
    c.est_zmp = None  # no loaded foot: no centre of pressure
    assert m.decode_command(m.encode_command("r1", "ep", c)).command.est_zmp is None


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
    [("q", [0.0] * 11), ("q", ["a"] * 12), ("seq", -1), ("seq", 1.5), ("t", "now"), ("robot", 5),
     ("episode", None), ("config", []), ("segment", -2), ("origin", [0.0, 0.0]), ("q", [float("nan")] * 12),
     ("qd", [1e308] * 12), ("qd", [0.0, True] * 6),
     # IMU samples: 1 to 256 xyz vectors of finite numbers
     ("accel", [[0.0, 0.0]] * 5), ("accel", [[0.0, 0.0, 9.81, 0.0]] * 5), ("accel", [0.0, 0.0, 9.81]),
     ("accel", [[0.0, 0.0, float("nan")]] * 5), ("accel", [[0.0, 0.0, 9.81]] * 300), ("accel", []),
     ("gyro", [[0.0, 0.0, "x"]]), ("gyro", [[0.0, None, 0.0]]), ("gyro", [[1e308, 1e308, 1e308]]),
     # ankle force / torque: exactly [left, right] xyz
     ("ankle_force", [[0.0, 0.0, 300.0]]), ("ankle_force", [[0.0, 0.0, 1.0]] * 3),
     ("ankle_torque", [[0.0, 0.0, 0.0], [0.0, 0.0]]), ("ankle_torque", [[0.0, 0.0, False], [0.0, 0.0, 0.0]])],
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
    for field, value in (("kp", [1.0] * (NUM_JOINTS - 1)), ("est_base_quat", [1.0, 0.0, 0.0]),
                         ("est_com_vel", [0.0, 0.0, "1"]), ("est_zmp", [0.0]), ("est_foot_force", None)):
        obj = json.loads(m.encode_command("r", "e", _command(np.random.default_rng(4))))
        obj[field] = value
        with pytest.raises(m.DecodeError, match=field):
            m.decode_command(json.dumps(obj))
    for field in ("done", "est_com"):
        obj = json.loads(m.encode_command("r", "e", _command(np.random.default_rng(4))))
        del obj[field]
        with pytest.raises(m.DecodeError, match=field) as exc:
            m.decode_command(json.dumps(obj))
        assert exc.value.reason == "missing_field"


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
    r = rq.parse_request("start", b'{"gait": "crouch2"}')
    assert r.clock == "lockstep" and r.steps == 10 and r.pushes == []
    r = rq.parse_request(
        "start",
        json.dumps({"gait": "normal", "steps": 4, "speed": 0.3, "seed": 3, "clock": "realtime",
                    "pushes": [{"level": "medium", "time_s": 1.2, "angle_deg": 10}]}),
    )
    d = r.episode_dict()
    assert "clock" not in d and d["steps"] == 4 and d["pushes"] == [
        {"level": "medium", "time_s": 1.2, "angle_deg": 10.0}
    ]


def test_start_request_sensors_default_to_the_sim_workers_profile():
    r = rq.parse_request("start", b'{"gait": "normal"}')
    assert r.sensors is None and r.episode_config().sensors == "realistic"
    assert r.episode_config("ideal").sensors == "ideal"  # a worker started with --sensors ideal
    r = rq.parse_request("start", b'{"gait": "normal", "sensors": "ideal"}')
    assert r.episode_config("realistic").sensors == "ideal" and r.episode_dict()["sensors"] == "ideal"


@pytest.mark.parametrize(
    "verb, payload, words",
    [
        ("start", b"{", ["not JSON"]),
        ("start", b"[]", ["JSON object"]),
        ("start", b"{}", ["gait", "Field required"]),
        ("start", b'{"gait": "moonwalk"}', ["gait", "normal"]),
        ("start", b'{"gait": "normal", "steps": -1}', ["steps", "[0, 1000]"]),
        ("start", b'{"gait": "normal", "steps": true}', ["steps", "integer"]),
        ("start", b'{"gait": "normal", "steps": "4"}', ["steps", "integer"]),
        ("start", b'{"gait": "normal", "speed": 1.0}', ["speed", "0.6"]),
        ("start", b'{"gait": "normal", "clock": "fast"}', ["clock"]),
        ("start", b'{"gait": "normal", "sensors": "perfect"}', ["sensors", "ideal", "realistic"]),
        ("start", b'{"gait": "normal", "sensors": 1}', ["sensors"]),
        ("start", b'{"gait": "normal", "control_hz": 300}', ["control_hz", "divide"]),
        ("start", b'{"gait": "normal", "pushes": [{"level": "huge", "time_s": 1}]}', ["pushes.0", "push level"]),
        ("start", b'{"gait": "normal", "pushes": [{"impulse_ns": 900, "time_s": 1}]}', ["pushes.0", "impulse_ns"]),
        ("start", b'{"gait": "normal", "pushes": [{"impulse_ns": "12", "time_s": 1}]}', ["pushes.0.impulse_ns"]),
        ("push", b'{"impulse_ns": 12.5, "speed_mps": 2.0}', ["impulse", "speed_mps"]),
        ("push", b'{"level": "low", "angle_deg": 720}', ["angle_deg"]),
        ("start", b'{"gait": "normal", "pushes": [{"level": "low"}]}', ["pushes.0.time_s"]),
        ("start", b'{"gait": "normal", "bogus": 1}', ["bogus", "Extra inputs"]),
        ("push", b'{"angle_deg": 3}', ["level"]),
        ("stop", b'{"now": true}', ["now"]),
        ("warp", b"{}", ["unknown verb"]),
    ],
)
def test_bad_requests_get_precise_reasons(verb, payload, words):
    with pytest.raises(rq.ControlRequestError) as exc:
        rq.parse_request(verb, payload)
    for w in words:
        assert w in str(exc.value)


def test_empty_payload_is_an_empty_request():
    assert rq.parse_request("stop", None) == rq.EmptyRequest()
    assert rq.parse_request("reset", b"  ") == rq.EmptyRequest()
    assert rq.parse_request("push", b'{"level": "high"}').time_s is None


def test_replies():
    ok = json.loads(rq.reply("start", "r1", episode="e1"))
    assert ok == {"schema": "pushlab.reply/1", "robot": "r1", "verb": "start", "ok": True, "episode": "e1"}
    err = json.loads(rq.error_body("start", "r1", "steps: bad"))
    assert err["ok"] is False and err["error"] == "steps: bad"


def test_exact_impulse_pushes_are_accepted_as_in_process():
    from pushlab.episode.config import EpisodeConfig
    from pushlab.world.pushes import PushSpec

    exact = {"level": "impulse", "impulse_ns": 12.5, "time_s": 2.4, "angle_deg": 90}
    r = rq.parse_request("start", json.dumps({"gait": "normal", "pushes": [exact, {"impulse_ns": 3.0, "time_s": 1}]}))
    cfg = r.episode_config()
    assert cfg.pushes == [PushSpec("impulse", 2.4, 90.0, None, 12.5), PushSpec("impulse", 1.0, 0.0, None, 3.0)]
    assert EpisodeConfig.from_dict(r.episode_dict()) == cfg  # what the sim starts and the controller rebuilds
    p = rq.parse_request("push", b'{"impulse_ns": 12.5, "angle_deg": 90}')
    assert p.spec(1.5) == PushSpec("impulse", 1.5, 90.0, None, 12.5)
    assert rq.parse_request("push", json.dumps(exact)).spec(2.4) == PushSpec("impulse", 2.4, 90.0, None, 12.5)


def test_request_rules_are_the_domain_validators():
    """A request refused over Zenoh is refused in-process with the same reason, and vice versa."""
    from pushlab.episode.config import EpisodeConfig
    from pushlab.world.pushes import PushSpec

    for bad in ({"speed": 0.7}, {"strategies": "hip"}, {"control_hz": 300}, {"gait": "moonwalk"}):
        with pytest.raises(ValueError) as local:
            EpisodeConfig(**{"gait": "normal", **bad})
        with pytest.raises(rq.ControlRequestError) as remote:
            rq.parse_request("start", json.dumps({"gait": "normal", **bad}))
        assert str(local.value) in str(remote.value)
    with pytest.raises(ValueError) as local:
        PushSpec("impulse", 1.0, impulse_ns=600.0).validate()
    with pytest.raises(rq.ControlRequestError) as remote:
        rq.parse_request("push", b'{"impulse_ns": 600}')
    assert str(local.value) in str(remote.value)
    assert rq.parse_request("start", b'{"gait": "normal", "speed": 0.0}').speed == 0.0


def test_every_stream_decodes_into_its_type():
    from pushlab.episode.config import EpisodeConfig
    from pushlab.recorder.replay import episode_events
    from pushlab.transport import keys

    cfg = EpisodeConfig(steps=1, pushes=[{"level": "impulse", "impulse_ns": 5.0, "time_s": 0.3}])
    seen = {}
    for key, payload in episode_events(cfg, robot="r1", episode="e1"):
        stream = key.rsplit("/", 1)[1]
        msg = m.decode_stream(stream, payload)
        assert isinstance(msg, m.STREAMS[stream]) and msg.robot == "r1"
        seen.setdefault(stream, msg)
    assert set(seen) == {keys.TRUTH, keys.JOINTS, keys.ZMP, keys.BODIES, keys.PUSH, keys.STRATEGY, keys.EPISODE}
    assert seen["truth"].seq == 0 and len(seen["truth"].foot_pos) == 2
    assert seen["episode"].sensors == "realistic" and seen["episode"].estimation["com_vel_rms_mps"] >= 0.0
    assert seen["push"].mode == "impulse" and seen["push"].impulse_ns == pytest.approx(5.0)
    assert seen["episode"].episode_id == "e1" and seen["episode"].pushes[0].level == "impulse"
    assert isinstance(seen["bodies"].bodies["trunk"], m.BodyPose)


@pytest.mark.parametrize(
    "stream, field, value",
    [("joints", "q", [0.0] * 11), ("joints", "seq", True), ("zmp", "region", "nowhere"), ("zmp", "margin", "1"),
     ("strategy", "strategy", "fly"), ("push", "impulse_ns", None), ("push", "impulse_vec_ns", [3, 0, 0]),
     ("status", "segment", -1), ("status", "degraded", 0), ("prediction", "t", "soon"),
     ("bodies", "bodies", {"trunk": {"pos": [0, 0]}}), ("truth", "foot_pos", [[0, 0], [0, 0]]),
     ("truth", "zmp", "here"), ("truth", "foot_cop", [None, ["a"]]), ("truth", "com", [0.0, True, None]),
     ("truth", "episode", None), ("truth", "base_quat", [1, 0, 0])],
)
def test_streams_refuse_bad_fields(stream, field, value):
    base = {
        "joints": {"episode": "e", "seq": 1, "t": 0.0, "names": ["j"] * 12, "q": [0.0] * 12, "qd": [0.0] * 12,
                   "q_des": None},
        "zmp": {"episode": "e", "seq": 1, "t": 0.0, "zmp": None, "zmp_ref": [0, 0], "support_polygon": [],
                "safe_polygon": [], "region": "outside", "margin": None, "safe_margin": None,
                "capture_point": [0, 0], "cp_margin": None, "com": [0, 0, 1], "contact": [False, False]},
        "strategy": {"episode": "e", "seq": 1, "t": 0.0, "strategy": "hip", "previous": None},
        "push": {"episode": "e", "seq": 1, "level": "low", "time_s": 1.0, "angle_deg": 0.0, "mode": "ball",
                 "ball_speed_mps": 2.0, "impulse_ns": 3.0, "impulse_vec": [3, 0, 0], "impulse_vec_ns": [3, 0],
                 "delivered_angle_deg": 0.0, "delta_v_mps": 0.1,
                 "com_vel_before": [0, 0, 0], "com_vel_after": [0.1, 0, 0]},
        "status": {"role": "sim", "state": "running"},
        "prediction": {"episode": "e", "task": "push", "label": "low"},
        "bodies": {"episode": "e", "seq": 1, "t": 0.0, "bodies": {}},
        "truth": {"episode": "e", **m.truth_body(_truth(np.random.default_rng(5)))},
    }[stream]
    good = m.encode(stream, base, "r")
    assert isinstance(m.decode_stream(stream, good), m.STREAMS[stream])
    with pytest.raises(m.DecodeError) as exc:
        m.decode_stream(stream, m.encode(stream, {**base, field: value}, "r"))
    assert exc.value.reason == "bad_field" and field in str(exc.value)


@pytest.mark.parametrize("config", [
    {"gait": "normal", "steps": "4"}, {"gait": "normal", "steps": True}, {"gait": "normal", "seed": 1.0},
    {"gait": "normal", "speed": "0.2"}, {"gait": "normal", "pushes": [{"level": "low", "time_s": "1"}]},
    {"gait": "normal", "pushes": [{"level": "low", "time_s": 1.0, "x": 1}]}, {"gait": "normal", "bogus": 1},
    {"gait": "normal", "pushes": [{"level": "low", "time_s": 1.0}] * 300}, {"gait": 7}, [],
])
def test_a_states_config_has_strict_types(config):
    with pytest.raises(m.DecodeError, match="config") as exc:
        m.decode_state(m.encode_state("r", "e", config, _state(np.random.default_rng(1))))
    assert exc.value.reason == "bad_field"
    cfg = json.loads(json.dumps(EpisodeConfig(steps=4, pushes=[{"level": "low", "time_s": 1.0}]).to_dict()))
    assert m.decode_state(m.encode_state("r", "e", cfg, _state(np.random.default_rng(1)))).config == cfg


def test_seals_bind_the_bytes_to_the_lease_key():
    key, other = auth.new_key(), auth.new_key()
    body = m.encode_command("r1", "ep", _command(np.random.default_rng(5)), lease=3, instance="c")
    sealed = auth.seal(key, body)
    obj = json.loads(sealed)
    assert obj["mac"] == hmac.new(key, body, hashlib.sha256).hexdigest()  # stdlib alone checks it
    assert auth.unseal(key, sealed) == body
    assert m.decode_command(sealed).command == m.decode_command(body).command  # readers ignore the mac
    assert auth.unseal(other, sealed) is None and auth.unseal(None, sealed) is None
    assert auth.unseal(key, body) is None and auth.unseal(key, sealed[:-3] + b'"}') is None
    limp = json.dumps({**obj, "kp": [0.0] * 12}, separators=(",", ":")).encode()
    assert auth.unseal(key, limp) is None  # a changed command keeps no seal
    replay = sealed.replace(b'"seq":', b'"seq":1', 1)
    assert auth.unseal(key, replay) is None  # nor one moved to another tick
    with pytest.raises(ValueError):
        auth.seal(key, b"[]")


def test_instances_prove_themselves_with_their_secret():
    inst, secret = auth.new_identity()
    assert len(inst) == auth.INSTANCE_HEX and auth.proves(inst, secret)
    other, other_secret = auth.new_identity()
    assert not auth.proves(inst, other_secret) and not auth.proves(inst, None) and not auth.proves(inst, inst)
    req = rq.parse_request("lease", json.dumps({"instance": inst, "secret": secret}))
    assert req.op == "acquire" and req.to is None
    for bad in ({"instance": inst}, {"instance": "x", "secret": secret}, {"instance": inst, "secret": secret,
                "op": "steal"}, {"instance": inst, "secret": 12}):
        with pytest.raises(rq.ControlRequestError):
            rq.parse_request("lease", json.dumps(bad))


def test_oversized_requests_are_refused_before_parsing():
    with pytest.raises(rq.ControlRequestError, match="larger than"):
        rq.parse_request("start", b'{"gait": "normal", "pad": "' + b"x" * MAX_PAYLOAD_BYTES + b'"}')
    assert limits.payload_len(None) == 0 and limits.too_large(b"x" * (MAX_PAYLOAD_BYTES + 1))
