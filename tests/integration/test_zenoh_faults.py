"""Faults across processes: a controller killed mid-walk, a sim killed, two robots at once."""

from __future__ import annotations

import json
import time

import pytest
import zenoh
from zenoh_client import Collector, Stack, client_config, query, wait_token

from tests.helpers.walk_reference import walk_json

pytestmark = pytest.mark.timeout(180)


def start(session, robot: str, request: dict) -> str:
    [(ok, body)] = query(session, f"pushlab/{robot}/control/start", json.dumps(request))
    assert ok, body
    return body["episode"]


def summary_of(col: Collector, robot: str, ep: str, timeout: float = 90.0) -> dict:
    return col.wait_for(lambda m: m.key == f"pushlab/{robot}/episode" and m.obj.get("episode_id") == ep,
                        timeout, f"episode {ep}").obj


def seqs(col: Collector, stream: str, ep: str, since: float = 0.0) -> list[int]:
    return [m.obj["seq"] for m in col.on(stream) if m.obj and m.obj.get("episode") == ep and m.wall >= since]


@pytest.fixture
def one_robot(tmp_path):
    st = Stack(str(tmp_path))
    st.router()
    st.sim("r1", "--lockstep-timeout", "1.0").ready()
    st.controller("ctl-a").ready()
    with zenoh.open(client_config(st.port)) as session:
        col = Collector()
        sub = session.declare_subscriber("pushlab/r1/**", col)
        wait_token(session, "pushlab/@live/sim/r1")
        wait_token(session, "pushlab/@live/controller/**")
        yield st, session, col
        sub.undeclare()
    st.close()


def test_controller_killed_mid_walk_degrades_then_resumes_and_finishes(one_robot):
    st, session, col = one_robot
    ep = start(session, "r1", {"gait": "normal", "steps": 6, "clock": "lockstep"})
    col.wait_for(lambda m: m.key.endswith("/state") and m.obj.get("episode") == ep and m.obj["seq"] >= 400,
                 30, "walking")
    before = time.monotonic()
    st.procs["ctl-a"].kill9()
    killed = time.monotonic()
    # the status of this degradation (an episode whose first command timed out degraded once already)
    deg = col.wait_for(lambda m: m.key.endswith("/status") and m.obj.get("episode") == ep and m.wall >= before
                       and m.obj.get("health") == "degraded", 10, "degraded status")
    assert deg.wall - killed < 3.0  # liveliness, not only the lockstep timeout
    assert deg.obj["state"] == "degraded" and deg.obj["degraded"] is True and deg.obj["degrade_reason"]

    time.sleep(1.0)  # degraded: the plant keeps running and publishing, holding the stand posture
    j = seqs(col, "joints", ep, since=deg.wall)
    z = seqs(col, "zmp", ep, since=deg.wall)
    assert len(j) >= 100 and j == sorted(j) and len(z) >= 100
    held = [m.obj for m in col.on("strategy") if m.obj and m.obj.get("episode") == ep]
    assert held[-1]["strategy"] == "hold"
    assert not [m for m in col.on("state") if m.obj and m.obj.get("episode") == ep and m.wall > deg.wall + 0.2]

    st.controller("ctl-b").ready()
    back = col.wait_for(lambda m: m.key.endswith("/status") and m.obj.get("episode") == ep
                        and m.wall > deg.wall and m.obj.get("health") == "ok", 15, "running again")
    assert back.obj["state"] == "running" and back.obj["segment"] == 1
    summary = summary_of(col, "r1", ep)
    assert summary["end_reason"] == "done" and summary["fell"] is False
    assert summary["steps_completed"] == 6
    assert summary["handovers"] == 1 and summary["segments"] == 2 and summary["degraded_events"] == 1
    assert summary["degraded_s"] > 0.9
    # the resumed segment's states carry the new segment, its origin and the steps still to walk
    resumed = [m.obj for m in col.on("state") if m.obj and m.obj.get("episode") == ep and m.obj["segment"] == 1]
    assert resumed and resumed[0]["config"]["steps"] < 6 and resumed[0]["origin"] != [0.0, 0.0, 0.0]
    assert all(p.alive() for n, p in st.procs.items() if n != "ctl-a")


@pytest.fixture
def two_robots(tmp_path):
    st = Stack(str(tmp_path))
    st.router()
    for r in ("r1", "r2"):
        st.sim(r)
    st.controller()
    for p in list(st.procs.values())[1:]:
        p.ready()
    with zenoh.open(client_config(st.port)) as session:
        col = Collector()
        sub = session.declare_subscriber("pushlab/**", col)
        for r in ("r1", "r2"):
            wait_token(session, f"pushlab/@live/sim/{r}")
        wait_token(session, "pushlab/@live/controller/**")
        yield st, session, col
        sub.undeclare()
    st.close()


def test_two_sims_one_controller_no_crosstalk_and_a_killed_sim(two_robots):
    st, session, col = two_robots
    ref1 = walk_json("--gait", "normal", "--steps", "4", "--push", "low@1.2")
    ref2 = walk_json("--gait", "crouch1", "--steps", "3", "--seed", "5")
    e1 = start(session, "r1", {"gait": "normal", "steps": 4, "pushes": [{"level": "low", "time_s": 1.2}]})
    e2 = start(session, "r2", {"gait": "crouch1", "steps": 3, "seed": 5})
    s1, s2 = summary_of(col, "r1", e1), summary_of(col, "r2", e2)
    assert s1["trajectory_sha256"] == ref1["trajectory_sha256"] and s1["robot"] == "r1"
    assert s2["trajectory_sha256"] == ref2["trajectory_sha256"] and s2["robot"] == "r2"
    assert s1["trajectory_sha256"] != s2["trajectory_sha256"]
    for robot, ep in (("r1", e1), ("r2", e2)):
        msgs = [m for m in col.msgs if m.key.startswith(f"pushlab/{robot}/") and m.obj and "episode" in m.obj]
        assert msgs and all(m.obj["robot"] == robot for m in msgs)
        assert {m.obj["episode"] for m in msgs if m.key.endswith(("/state", "/command"))} == {ep}
        assert s1["pushes"] and not s2["pushes"]

    # the sim of r1 dies mid-episode: the controller keeps serving r2
    e1 = start(session, "r1", {"gait": "normal", "steps": 6})
    e2 = start(session, "r2", {"gait": "crouch1", "steps": 3, "seed": 5})
    col.wait_for(lambda m: m.key == "pushlab/r1/state" and m.obj.get("episode") == e1 and m.obj["seq"] >= 100, 30)
    st.procs["sim-r1"].kill9()
    s2 = summary_of(col, "r2", e2)
    assert s2["trajectory_sha256"] == ref2["trajectory_sha256"]
    assert st.procs["controller"].alive()


def test_sigterm_mid_episode_closes_every_service_cleanly(one_robot):
    st, session, col = one_robot
    ep = start(session, "r1", {"gait": "normal", "steps": 20, "clock": "realtime"})
    col.wait_for(lambda m: m.key.endswith("/state") and m.obj.get("episode") == ep and m.obj["seq"] >= 50, 30)
    t0 = time.monotonic()
    assert st.procs.pop("ctl-a").stop() == 0
    col.wait_for(lambda m: m.key.endswith("/status") and m.obj.get("health") == "degraded"
                 and m.obj.get("degrade_reason", "").startswith("controller lost"), 5, "degraded")
    assert st.procs.pop("sim-r1").stop() == 0
    assert time.monotonic() - t0 < 8.0
    assert summary_of(col, "r1", ep, timeout=5)["end_reason"] == "interrupted"
    col.wait_for(lambda m: m.key.endswith("/status") and m.obj.get("state") == "stopped", 5, "stopped status")
    assert st.procs.pop("router").stop() == 0
