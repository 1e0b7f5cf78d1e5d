"""The Zenoh services as separate processes on loopback, driven only through Zenoh.

The client here uses plain ``zenoh`` and ``json`` (see ``zenoh_client.py``); the in-process
reference is what ``pushlab walk --json`` prints, run in this process (tests/helpers/walk_reference.py).
"""

from __future__ import annotations

import json
import math
import time

import pytest
import zenoh
from zenoh_client import Collector, Stack, client_config, query, wait_token, walk_in_process

from tests.helpers.walk_reference import walk_json

pytestmark = pytest.mark.timeout(180)

R = "r1"
PUSHED = {"gait": "normal", "steps": 4, "seed": 1, "pushes": [{"level": "medium", "time_s": 1.5, "angle_deg": 10}]}
PUSHED_ARGS = ("--gait", "normal", "--steps", "4", "--seed", "1", "--push", "medium@1.5:10")
#: ``state``: the sensors' readings, all the controller gets.
STATE_FIELDS = {"seq", "t", "q", "qd", "accel", "gyro", "ankle_force", "ankle_torque"}
#: ``truth``: the plant's ground truth, for the recorder and the evaluation.
TRUTH_FIELDS = {"seq", "t", "q", "qd", "base_pos", "base_quat", "base_linvel", "base_angvel", "com", "com_vel",
                "foot_force", "foot_pos", "foot_yaw", "zmp", "foot_cop"}
#: The controller's estimate, carried by every command as telemetry.
ESTIMATE_FIELDS = {"est_base_pos", "est_base_quat", "est_base_linvel", "est_com", "est_com_vel", "est_zmp",
                   "est_foot_force"}
WALK_FIELDS = {"fell", "steps_completed", "sim_time_s", "wall_time_s", "distance_m", "zmp_in_support_ratio",
               "zmp_margin_min_m", "zmp_tracking_rms_m", "pushes", "trajectory_sha256", "sensors", "estimation",
               "lateral_offset_m"}


@pytest.fixture(scope="module")
def reference() -> dict:
    return walk_json(*PUSHED_ARGS)


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    st = Stack(str(tmp_path_factory.mktemp("zenoh-one")))
    st.router()
    sim = st.sim(R)
    ctl = st.controller()
    sim.ready()
    ctl.ready()
    with zenoh.open(client_config(st.port)) as session:
        col = Collector()
        sub = session.declare_subscriber(f"pushlab/{R}/**", col)
        wait_token(session, f"pushlab/@live/sim/{R}")
        wait_token(session, "pushlab/@live/controller/**")
        yield st, session, col
        sub.undeclare()
    codes = st.close()
    assert codes == {"sim-r1": 0, "controller": 0, "router": 0}, codes  # SIGTERM: clean exit


def start(session, robot: str, request: dict) -> str:
    replies = query(session, f"pushlab/{robot}/control/start", json.dumps(request))
    assert len(replies) == 1
    ok, body = replies[0]
    assert ok, body
    assert body["schema"] == "pushlab.reply/1" and body["ok"] is True and body["verb"] == "start"
    return body["episode"]


def episode_of(col: Collector, robot: str, episode: str, timeout: float = 90.0) -> dict:
    m = col.wait_for(lambda m: m.key == f"pushlab/{robot}/episode" and m.obj.get("episode_id") == episode,
                     timeout, f"episode summary of {episode}")
    return m.obj


def of_episode(col: Collector, stream: str, episode: str) -> list[dict]:
    return [m.obj for m in col.on(stream) if m.obj and m.obj.get("episode") == episode]


def test_lockstep_pushed_episode_matches_in_process_and_streams_are_documented(stack, reference):
    _, session, col = stack
    ep = start(session, R, {**PUSHED, "clock": "lockstep"})
    summary = episode_of(col, R, ep)

    # the same episode as in-process, bit for bit
    assert summary["trajectory_sha256"] == reference["trajectory_sha256"]
    for k, v in reference.items():
        if k != "wall_time_s":
            assert summary[k] == v, k
    assert set(summary) >= WALK_FIELDS
    assert summary["schema"] == "pushlab.episode/1" and summary["robot"] == R
    assert summary["clock"] == "lockstep" and summary["deadline_misses"] == 0
    assert summary["end_reason"] == "done" and summary["handovers"] == 0
    assert summary["pushes"] and summary["pushes"][0]["level"] == "medium"
    assert summary["sensors"] == "realistic"  # the default everywhere, the sim worker's too
    assert 0 < summary["estimation"]["com_vel_rms_mps"] < 0.1 and summary["estimation"]["tilt_rms_rad"] < 0.05

    ticks = round(summary["sim_time_s"] * 200)
    states = of_episode(col, "state", ep)
    seqs = [s["seq"] for s in states]
    # one state per tick, in order; lockstep repeats a state it got no answer to within resend_s
    # (a slow first command on a busy machine), and the summary counts each repeat
    assert sorted(set(seqs)) == list(range(ticks)) and seqs == sorted(seqs)
    assert len(seqs) - ticks == summary["resends"]
    for s in states[:: max(1, len(states) // 20)]:
        assert set(s) >= STATE_FIELDS and s["schema"] == "pushlab.state/1" and s["robot"] == R
        assert not set(s) & (TRUTH_FIELDS - STATE_FIELDS)  # no ground truth reaches the controller
        assert len(s["q"]) == 12 and math.isclose(s["t"], s["seq"] / 200, abs_tol=1e-9)
        assert len(s["accel"]) == len(s["gyro"]) == 5 and all(len(a) == 3 for a in s["accel"])  # 1 kHz IMU
        assert [len(f) for f in s["ankle_force"]] == [len(f) for f in s["ankle_torque"]] == [3, 3]
    commands = [m.obj for m in col.on("command") if m.obj and m.obj.get("episode") == ep]
    answered = sorted(c["seq"] for c in commands)
    assert sorted(set(answered)) == list(range(ticks))  # every state answered
    assert len(answered) - ticks <= summary["resends"]  # a repeated state gets its cached command again
    assert all(len(c["q_des"]) == 12 and c["schema"] == "pushlab.command/1" for c in commands)
    assert all(set(c) >= ESTIMATE_FIELDS and len(c["est_base_quat"]) == 4 for c in commands)

    truths = of_episode(col, "truth", ep)
    assert [t["seq"] for t in truths] == list(range(ticks + 1))  # every tick, the final one too
    assert all(set(t) >= TRUTH_FIELDS and t["schema"] == "pushlab.truth/1" and t["robot"] == R for t in truths)
    by_seq = {t["seq"]: t for t in truths}
    est_err = [math.dist(c["est_com"], by_seq[c["seq"]]["com"]) for c in commands]
    assert max(est_err) < 0.02  # the controller's estimate follows the truth it never saw

    joints = of_episode(col, "joints", ep)
    assert [j["seq"] for j in joints] == list(range(ticks + 1))
    assert len(joints[0]["names"]) == 12 and "left_knee" in joints[0]["names"]
    assert all(len(j["q"]) == 12 and len(j["qd"]) == 12 for j in joints)
    zmp = of_episode(col, "zmp", ep)
    assert [z["seq"] for z in zmp] == list(range(ticks + 1))
    for z in zmp[::50]:
        assert {"zmp", "zmp_ref", "support_polygon", "region", "margin", "capture_point", "com"} <= set(z)
        assert z["com"] == by_seq[z["seq"]]["com"]  # the measurement is of the plant's truth
    bodies = of_episode(col, "bodies", ep)
    assert len(bodies) == ticks // 4 + 1  # 50 Hz of sim time at 200 Hz control
    pose = bodies[0]["bodies"]["trunk"]
    assert len(pose["pos"]) == 3 and len(pose["quat"]) == 4

    pushes = of_episode(col, "push", ep)
    assert len(pushes) == 1
    p = pushes[0]
    assert p["level"] == "medium" and p["angle_deg"] == 10 and p["impulse_ns"] > 0 and p["delta_v_mps"] > 0
    assert abs(p["delivered_angle_deg"] - 10) < 3 and len(p["impulse_vec_ns"]) == 2  # the ball acts where aimed
    assert p["schema"] == "pushlab.push/1" and p["robot"] == R and p["episode"] == ep
    record = {k: v for k, v in p.items() if k not in ("schema", "robot", "episode", "seq")}
    assert record == {k: summary["pushes"][0][k] for k in record}  # the summary adds the outcome
    strategies = of_episode(col, "strategy", ep)
    assert strategies and strategies[0]["previous"] is None and strategies[0]["strategy"]

    # every message is JSON with the application/json encoding and a schema
    for m in col.msgs:
        if m.obj is not None and m.obj.get("episode") == ep:
            assert m.encoding.startswith("application/json"), m.key
            assert m.obj["schema"].startswith("pushlab.")
    statuses = [m.obj for m in col.on("status") if m.obj and m.obj.get("role") == "sim"]
    assert statuses and {"state", "health", "deadline_misses", "dropped", "controller"} <= set(statuses[-1])


def test_model_queryable(stack):
    _, session, _ = stack
    [(ok, body)] = query(session, f"pushlab/{R}/model")
    assert ok and body["schema"] == "pushlab.model/1" and body["format"] == "mjcf"
    assert "<mujoco" in body["xml"] and len(body["joint_names"]) == 12


def test_realtime_clock_is_paced_to_wall_time(stack):
    _, session, col = stack
    ep = start(session, R, {"gait": "normal", "steps": 1, "clock": "realtime"})
    summary = episode_of(col, R, ep, timeout=30)
    # This test is about pacing. The walk itself may fall under the realtime clock with the suite's
    # other worker busy on the second core (1 run in 2 did on an idle machine before the re-plan got
    # cheaper; 4 of 4 walked after; tests/bench/bench_realtime.py measures misses, issue 14).
    assert summary["clock"] == "realtime" and summary["end_reason"] in ("done", "fell")
    assert isinstance(summary["deadline_misses"], int) and summary["deadline_misses"] >= 0
    walls = [m.wall for m in col.on("joints") if m.obj and m.obj.get("episode") == ep]
    sim_t = [m.obj["t"] for m in col.on("joints") if m.obj and m.obj.get("episode") == ep]
    rate = (len(walls) - 1) / (walls[-1] - walls[0])
    pace = (sim_t[-1] - sim_t[0]) / (walls[-1] - walls[0])
    assert rate < 230 and pace < 1.15, (rate, pace)  # never ahead of wall time (200 Hz)
    # and on time, or the ticks it fell behind are counted (a loaded machine cannot keep 200 Hz)
    assert (rate > 150 and pace > 0.8) or summary["deadline_misses"] > 0, (rate, pace, summary["deadline_misses"])
    status = [m.obj for m in col.on("status") if m.obj and m.obj.get("episode") == ep]
    assert status and all("deadline_misses" in s for s in status)


def test_bad_requests_are_refused_with_reasons(stack):
    _, session, _ = stack
    cases = {
        "start": [b"not json", b"[1]", b"{}", b'{"gait": "moonwalk"}', b'{"gait": "normal", "steps": -1}',
                  b'{"gait": "normal", "clock": "sundial"}', b'{"gait": "normal", "speed": 9}'],
        "push": [b"\xff\xfe", b'{"level": "cosmic"}', b'{"level": "low"}'],  # the last: no episode runs
        "stop": [b"garbage", b'{"now": true}'],
        "reset": [b"{{", b'{"hard": 1}'],
        "bogus": [b"{}"],
    }
    for verb, payloads in cases.items():
        for payload in payloads:
            replies = query(session, f"pushlab/{R}/control/{verb}", payload)
            assert len(replies) == 1, (verb, payload)
            ok, body = replies[0]
            assert not ok and body["ok"] is False and body["error"], (verb, payload, body)
    [(ok, body)] = query(session, f"pushlab/{R}/control/start", b'{"gait": "normal", "steps": 0, "speed": 9}')
    assert not ok and "speed" in body["error"]


def test_garbage_on_every_key_changes_nothing(stack, reference):
    st, session, col = stack
    ep = start(session, R, {**PUSHED, "clock": "lockstep"})
    col.wait_for(lambda m: m.key.endswith("/state") and m.obj.get("episode") == ep and m.obj["seq"] >= 50, 30)
    streams = ["state", "truth", "joints", "zmp", "push", "command", "strategy", "episode", "status", "bodies",
               "model"]
    garbage = [b"\x00\xffnot json", b"[1, 2, 3]", b'"a string"', b"{}", b'{"schema": 7}']
    sent = 0
    for stream in streams:
        for g in [*garbage, json.dumps({"schema": f"pushlab.{stream}/1"}).encode(),
                  json.dumps({"schema": f"pushlab.{stream}/99", "robot": R}).encode()]:
            session.put(f"pushlab/{R}/{stream}", g, encoding=zenoh.Encoding.APPLICATION_JSON)
            sent += stream in ("state", "command")
    # well-formed but wrong: a real command re-sent for another episode, a state with bad types
    real = next(m.obj for m in col.on("command") if m.obj and m.obj.get("episode") == ep)
    session.put(f"pushlab/{R}/command", json.dumps({**real, "episode": "not-this-one", "done": True}))
    session.put(f"pushlab/{R}/state", json.dumps({
        "schema": "pushlab.state/1", "robot": R, "episode": ep, "segment": 0, "origin": [0, 0], "config": {},
        **{f: "x" for f in STATE_FIELDS}}))
    session.put("pushlab/_not_a_robot/state", b"{}")
    for verb in ("start", "push", "stop", "reset"):
        for g in (b"\x00\xff", b"[]", b'{"x": 1}'):
            [(ok, body)] = query(session, f"pushlab/{R}/control/{verb}", g)
            assert not ok and body["error"]
    summary = episode_of(col, R, ep)
    assert summary["trajectory_sha256"] == reference["trajectory_sha256"]  # nothing leaked in
    assert all(p.alive() for p in st.procs.values())

    def latest(role):
        return col.wait_for(lambda m: m.key == f"pushlab/{R}/status" and m.obj.get("role") == role
                            and m.wall > time.monotonic() - 0.1, 5, f"{role} status").obj

    # nothing a client without the lease's key sends is read: each is dropped as unsealed (bad_mac)
    sim_drops = latest("sim")["dropped"]["by_key"]
    assert sim_drops[f"pushlab/{R}/command"]["bad_mac"] >= sent // 2 + 1
    assert sum(sim_drops[f"pushlab/{R}/control/start"].values()) >= 3
    ctl = latest("controller")
    ctl_drops = ctl["dropped"]["by_key"]
    assert ctl_drops[f"pushlab/{R}/state"]["bad_mac"] >= sent // 2 + 1
    assert ctl_drops["pushlab/_not_a_robot/state"]["bad_key"] == 1


def test_start_while_running_is_refused_and_stop_ends_the_episode(stack):
    _, session, col = stack
    ep = start(session, R, {"gait": "normal", "steps": 20, "clock": "realtime"})
    [(ok, body)] = query(session, f"pushlab/{R}/control/start", json.dumps({"gait": "normal"}))
    assert not ok and "running" in body["error"]
    [(ok, body)] = query(session, f"pushlab/{R}/control/push", json.dumps({"level": "low", "angle_deg": 90}))
    assert ok and body["push"]["level"] == "low"
    [(ok, body)] = query(session, f"pushlab/{R}/control/stop", b"")
    assert ok and body["stopped"] is True and body["summary"]["end_reason"] == "stopped"
    assert episode_of(col, R, ep, timeout=10)["end_reason"] == "stopped"
    [(ok, body)] = query(session, f"pushlab/{R}/control/reset")
    assert ok and body["reset"] is True


def test_each_sensor_profile_gives_the_in_process_trajectory_and_seeds_draw_other_noise(stack):
    """Lockstep over Zenoh equals in-process, bit for bit, with realistic and with ideal sensing;
    under realistic sensing another seed is another noise draw, so another trajectory."""
    _, session, col = stack
    hashes = {}
    for sensors, seed in (("realistic", 4), ("realistic", 5), ("ideal", 4)):
        ref = walk_json("--steps", "2", "--seed", str(seed), "--sensors", sensors)
        ep = start(session, R, {"gait": "normal", "steps": 2, "seed": seed, "sensors": sensors})
        summary = episode_of(col, R, ep)
        assert summary["sensors"] == ref["sensors"] == sensors and summary["end_reason"] == "done"
        assert summary["trajectory_sha256"] == ref["trajectory_sha256"], (sensors, seed)
        assert summary["estimation"] == ref["estimation"], (sensors, seed)
        hashes[sensors, seed] = summary["trajectory_sha256"]
    assert hashes["realistic", 4] != hashes["realistic", 5]
    assert hashes["realistic", 4] != hashes["ideal", 4]


def test_the_sim_workers_sensors_option_is_the_default_of_its_episodes(tmp_path):
    st = Stack(str(tmp_path))
    try:
        st.router()
        sim = st.sim("r2", "--sensors", "ideal")
        ctl = st.controller("controller-r2", "--robot", "r2")
        sim.ready()
        ctl.ready()
        with zenoh.open(client_config(st.port)) as session:
            col = Collector()
            sub = session.declare_subscriber("pushlab/r2/episode", col)
            wait_token(session, "pushlab/@live/sim/r2")
            wait_token(session, "pushlab/@live/controller/**")
            named = start(session, "r2", {"gait": "normal", "steps": 0, "sensors": "realistic"})
            assert episode_of(col, "r2", named, timeout=30)["sensors"] == "realistic"  # the request decides
            unnamed = start(session, "r2", {"gait": "normal", "steps": 0})
            assert episode_of(col, "r2", unnamed, timeout=30)["sensors"] == "ideal"  # else the worker's option
            sub.undeclare()
    finally:
        codes = st.close()
    assert set(codes.values()) == {0}, codes


def test_walk_via_zenoh_cli_gives_the_in_process_episode():
    via = walk_in_process("--steps", "2", "--seed", "3", "--push", "low@0.8", "--via-zenoh")
    ref = walk_json("--steps", "2", "--seed", "3", "--push", "low@0.8")
    assert via["trajectory_sha256"] == ref["trajectory_sha256"] and via["sensors"] == "realistic"
    ideal = walk_in_process("--steps", "2", "--seed", "3", "--sensors", "ideal", "--via-zenoh")
    assert ideal["sensors"] == "ideal"
    assert ideal["trajectory_sha256"] == walk_json("--steps", "2", "--seed", "3", "--sensors", "ideal")[
        "trajectory_sha256"]
    assert via["clock"] == "lockstep" and via["end_reason"] in ("done", "fell") and "schema" not in via


def test_exact_impulse_pushes_are_accepted_and_delivered(stack):
    """An exact impulse is a push over Zenoh as in-process: in a start request and in control/push."""
    _, session, col = stack
    exact = {"level": "impulse", "impulse_ns": 12.5, "time_s": 2.4, "angle_deg": 90}
    ep = start(session, R, {"gait": "normal", "steps": 8, "seed": 2, "pushes": [exact]})
    summary = episode_of(col, R, ep)
    [push] = of_episode(col, "push", ep)
    assert push["mode"] == "impulse" and push["level"] == "impulse" and push["angle_deg"] == 90.0
    assert push["impulse_ns"] == pytest.approx(12.5, rel=0.05)
    assert push["impulse_vec_ns"] == pytest.approx([0.0, 12.5], abs=1e-6)
    assert push["delivered_angle_deg"] == pytest.approx(90.0)
    assert summary["pushes"][0]["mode"] == "impulse"
    assert summary["pushes"][0]["impulse_vec_ns"] == push["impulse_vec_ns"]

    ep = start(session, R, {"gait": "normal", "steps": 20, "clock": "realtime"})
    col.wait_for(lambda m: m.key.endswith("/state") and m.obj.get("episode") == ep and m.obj["seq"] >= 20, 30)
    [(ok, body)] = query(session, f"pushlab/{R}/control/push", json.dumps({"impulse_ns": 4.0, "angle_deg": 180}))
    assert ok and body["push"]["level"] == "impulse" and body["push"]["impulse_ns"] == 4.0, body
    m = col.wait_for(lambda m: m.key == f"pushlab/{R}/push" and m.obj.get("episode") == ep, 20, "impulse push")
    assert m.obj["mode"] == "impulse" and m.obj["angle_deg"] == 180.0
    assert m.obj["impulse_vec_ns"] == pytest.approx([-4.0, 0.0], abs=1e-6)
    assert abs(m.obj["delivered_angle_deg"]) == pytest.approx(180.0, abs=1e-6)
    for bad, words in (({"impulse_ns": 900}, ["impulse_ns", "500"]), ({"impulse_ns": 3, "speed_mps": 2},
                       ["speed_mps"]), ({"impulse_ns": "3"}, ["impulse_ns"])):
        [(ok, body)] = query(session, f"pushlab/{R}/control/push", json.dumps(bad))
        assert not ok and all(w in body["error"] for w in words), body
    [(ok, _)] = query(session, f"pushlab/{R}/control/stop", b"")
    assert ok
    [(ok, body)] = query(session, f"pushlab/{R}/control/start",
                         json.dumps({"gait": "normal", "pushes": [{**exact, "impulse_ns": -1}]}))
    assert not ok and "pushes.0" in body["error"] and "impulse_ns" in body["error"], body
