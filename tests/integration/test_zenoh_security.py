"""Attacks from a plain zenoh client on loopback, against the real services (one shared stack).

- a rogue without the control lease answers every state with zero-stiffness commands and
  republishes zero-stiffness copies of the real commands; it forges states (a huge seq, fake
  episode ids at a high rate): the lockstep episode is bit-identical to in-process anyway, and
  every rogue message is dropped and counted;
- 10 MB payloads and 1M-element arrays on the hot keys and the control verbs: dropped and
  counted before decoding, neither service's RSS passes 300 MB, the next episode is unchanged.
"""

from __future__ import annotations

import json
import threading
import time

import pytest
import zenoh
from zenoh_client import Collector, Stack, client_config, query, wait_token

from pushlab.sim.lease import ControlLease
from pushlab.sim.presence import ControllerPresence
from pushlab.transport import auth
from tests.helpers.walk_reference import walk_json

pytestmark = pytest.mark.timeout(240)

R = "r1"
EPISODE = {"gait": "normal", "steps": 3, "seed": 2, "pushes": [{"level": "low", "time_s": 1.0}]}
EPISODE_ARGS = ("--gait", "normal", "--steps", "3", "--seed", "2", "--push", "low@1.0")
RSS_LIMIT_KB = 300 * 1024


@pytest.fixture(scope="module")
def reference() -> dict:
    return walk_json(*EPISODE_ARGS)


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    st = Stack(str(tmp_path_factory.mktemp("zenoh-security")))
    st.router()
    procs = [st.sim(R), st.controller("ctl-a", "--robot", R)]
    for p in procs:
        p.ready()
    with zenoh.open(client_config(st.port)) as session:
        col = Collector()
        sub = session.declare_subscriber(f"pushlab/{R}/**", col)
        wait_token(session, f"pushlab/@live/sim/{R}")
        wait_token(session, "pushlab/@live/controller/**")
        standby = st.controller("ctl-b", "--robot", R)  # a second, later controller: never the holder here
        standby.ready()
        yield st, session, col
        sub.undeclare()
    codes = st.close()
    assert set(codes.values()) == {0}, codes


def start(session, request: dict) -> str:
    [(ok, body)] = query(session, f"pushlab/{R}/control/start", json.dumps(request))
    assert ok, body
    return body["episode"]


def summary_of(col: Collector, ep: str, timeout: float = 90.0) -> dict:
    return col.wait_for(lambda m: m.key == f"pushlab/{R}/episode" and m.obj.get("episode_id") == ep,
                        timeout, f"episode {ep}").obj


def latest_status(col: Collector, role: str, since: float, instance: str | None = None) -> dict:
    return col.wait_for(lambda m: m.key == f"pushlab/{R}/status" and m.obj.get("role") == role and m.wall > since
                        and (instance is None or m.obj.get("instance") == instance), 10, f"{role} status").obj


def status_counting(col: Collector, role: str, since: float, key: str, reason: str, at_least: int,
                    instance: str | None = None) -> dict:
    """The first status of ``role`` published after ``since`` that counts ``at_least`` drops of
    ``key`` for ``reason``: what was sent just before a status may still be in flight then."""
    def enough(m) -> bool:
        if m.key != f"pushlab/{R}/status" or m.obj.get("role") != role or m.wall <= since:
            return False
        if instance is not None and m.obj.get("instance") != instance:
            return False
        return m.obj.get("dropped", {}).get("by_key", {}).get(key, {}).get(reason, 0) >= at_least

    return col.wait_for(enough, 10, f"a {role} status counting {at_least} {reason} drops of {key}").obj


class Rogue:
    """A client without the lease: answers each state with a zero-stiffness command, republishes a
    zero-stiffness copy of every real command, and forges states (seq 1e9; four fake episodes)."""

    def __init__(self, port: int):
        self.session = zenoh.open(client_config(port))
        self.states = self.session.declare_subscriber(f"pushlab/{R}/state", zenoh.handlers.FifoChannel(8192))
        self.commands = self.session.declare_subscriber(f"pushlab/{R}/command", zenoh.handlers.FifoChannel(8192))
        self.sent = {"command": 0, "state": 0}
        self.template: dict | None = None
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _put(self, stream: str, obj: dict) -> None:
        self.session.put(f"pushlab/{R}/{stream}", json.dumps(obj), encoding=zenoh.Encoding.APPLICATION_JSON)
        self.sent[stream] += 1

    @staticmethod
    def limp(cmd: dict) -> dict:
        return {**cmd, "kp": [0.0] * 12, "kd": [0.0] * 12, "tau_ff": [0.0] * 12}

    def _run(self) -> None:
        fake = 0
        while not self.stop.is_set():
            busy = False
            while (s := self.commands.try_recv()) is not None:
                obj = json.loads(s.payload.to_bytes())
                if obj.get("kp") != [0.0] * 12:  # a real command (not our own echo)
                    self.template = obj
                    self._put("command", self.limp(obj))
                busy = True
            while (s := self.states.try_recv()) is not None:
                obj = json.loads(s.payload.to_bytes())
                if obj.get("seq", 0) >= 10**9 or str(obj.get("episode", "")).startswith("fake"):
                    continue  # our own forgeries
                busy = True
                if self.template is not None:  # answer the state before the controller can
                    self._put("command", self.limp({**self.template, "seq": obj["seq"], "episode": obj["episode"],
                                                    "segment": obj["segment"]}))
                if obj["seq"] % 20 == 0:
                    self._put("state", {**obj, "seq": 10**9})
                    for i in range(4):
                        self._put("state", {**obj, "episode": f"fake{i}-{fake}", "seq": 0})
                    fake += 1
            if not busy:
                time.sleep(0.0005)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.states.undeclare()
        self.commands.undeclare()
        self.session.close()


def test_a_rogue_without_the_lease_changes_nothing(stack, reference):
    st, session, col = stack
    earlier = [m.obj for m in col.on("status") if m.obj and m.obj.get("role") == "controller"]
    built_before = earlier[-1]["cores_built"] if earlier else 0
    rogue = Rogue(st.port)
    try:
        ep = start(session, {**EPISODE, "clock": "lockstep"})
        summary = summary_of(col, ep)
    finally:
        rogue.close()
    assert summary["trajectory_sha256"] == reference["trajectory_sha256"]
    assert summary["end_reason"] == "done" and summary["fell"] is False and summary["segments"] == 1
    assert rogue.sent["command"] > 200 and rogue.sent["state"] > 50, rogue.sent
    # every command the sim took was the holder's: sealed, and never a zero-stiffness one
    done = time.monotonic()
    # Each forged command that reaches the sim is counted. The sim's command ring (HOT_QUEUE) sheds a
    # flood's oldest samples when the sim stalls (a vCPU taken by the host for 100 ms under load), and
    # those never reach it: all of them idle, 2178 of 2183 once on loaded cores. The same for the
    # controller's state ring.
    sim = status_counting(col, "sim", done, f"pushlab/{R}/command", "bad_mac", int(0.9 * rogue.sent["command"]))
    cmd_drops = sim["dropped"]["by_key"][f"pushlab/{R}/command"]
    holder = sim["lease"]["holder"]
    assert sim["lease"]["claimed"] is True and sim["controllers"] == 2  # ctl-a holds it, ctl-b stands by
    ctl = status_counting(col, "controller", done, f"pushlab/{R}/state", "bad_mac", int(0.9 * rogue.sent["state"]),
                          holder)
    state_drops = ctl["dropped"]["by_key"][f"pushlab/{R}/state"]
    assert ctl["cores_built"] == built_before + 1  # no core for a forged or fake episode
    # the standby reads no state (it has no key): it answers none and counts what it could not read
    now = time.monotonic()
    standby = col.wait_for(lambda m: m.key == f"pushlab/{R}/status" and m.obj.get("role") == "controller"
                           and m.obj.get("instance") != holder and m.wall > now, 10, "the standby's status").obj
    assert standby["commands"] == 0 and standby["cores_built"] == 0 and standby["lease"] is None
    assert standby["dropped"]["by_key"][f"pushlab/{R}/state"]["no_lease"] > 0
    print(json.dumps({"rogue_sent": rogue.sent, "sim_command_drops": cmd_drops, "controller_state_drops": state_drops,
                      "standby_state_drops": standby["dropped"]["by_key"][f"pushlab/{R}/state"],
                      "trajectory_sha256": summary["trajectory_sha256"], "episode_dropped": summary["dropped"]}))
    real = [m.obj for m in col.on("command") if m.obj and m.obj.get("episode") == ep and m.obj["kp"] != [0.0] * 12]
    assert real and {c["instance"] for c in real} == {holder} and all(auth.MAC_FIELD in c for c in real)


def _rss_kb(pid: int) -> tuple[int, int]:
    """(VmRSS, VmHWM) of a process, kB."""
    with open(f"/proc/{pid}/status") as f:
        fields = dict(line.split(":", 1) for line in f)
    return int(fields["VmRSS"].split()[0]), int(fields["VmHWM"].split()[0])


def test_huge_payloads_are_dropped_and_counted_and_memory_stays_bounded(stack, reference):
    st, session, col = stack
    pids = {name: st.procs[name].p.pid for name in (f"sim-{R}", "ctl-a")}
    before = {n: _rss_kb(p) for n, p in pids.items()}
    big = b"{" + b" " * (10 * 1024 * 1024) + b"}"
    arr = json.dumps({"schema": "pushlab.command/1", "robot": R, "q_des": [0.0] * 1_000_000}).encode()
    assert len(arr) > 4_000_000
    peak = dict(before)
    n = 12
    with zenoh.open(client_config(st.port)) as attacker:  # a session of its own, subscribed to nothing
        for i in range(n):
            for stream in ("command", "state"):
                attacker.put(f"pushlab/{R}/{stream}", big if i % 2 else arr, encoding=zenoh.Encoding.APPLICATION_JSON,
                             congestion_control=zenoh.CongestionControl.BLOCK)  # zenoh may not drop one
            if i % 4 == 0:
                [(ok, body)] = query(attacker, f"pushlab/{R}/control/start", big if i % 8 else arr)
                assert not ok and "too large" in body["error"]
            peak = {name: max(peak[name], _rss_kb(pid), key=lambda x: x[0]) for name, pid in pids.items()}
    cmd_key = f"pushlab/{R}/command"
    sim = col.wait_for(lambda m: m.key == f"pushlab/{R}/status" and m.obj.get("role") == "sim"
                       and m.obj["dropped"]["by_key"].get(cmd_key, {}).get("too_large", 0) >= n, 30,
                       "every big command counted").obj["dropped"]["by_key"]  # 240 MB through a Python router
    assert sim[cmd_key]["too_large"] == n
    assert sim[f"pushlab/{R}/control/start"]["too_large"] == 3
    ep = start(session, {**EPISODE, "clock": "lockstep"})
    summary = summary_of(col, ep)
    assert summary["trajectory_sha256"] == reference["trajectory_sha256"]
    ctl = latest_status(col, "controller", time.monotonic(), summary_instance(col, ep))
    assert ctl["dropped"]["by_key"][f"pushlab/{R}/state"]["too_large"] == n
    after = {n_: _rss_kb(p) for n_, p in pids.items()}
    print(json.dumps({"rss_kb_before": before, "rss_kb_peak_seen": peak, "rss_kb_after": after}))
    for name in pids:
        assert after[name][1] < RSS_LIMIT_KB, (name, before[name], after[name])  # VmHWM: the peak since start


def summary_instance(col: Collector, ep: str) -> str:
    return next(m.obj["instance"] for m in col.on("command") if m.obj and m.obj.get("episode") == ep)


def test_the_lease_moves_on_loss_and_on_explicit_release():
    """The lease logic alone: the earliest present controller holds it, a new key each time it moves."""

    class Tok:
        def __init__(self, key, kind):
            self.key_expr, self.kind = key, kind

    def live(inst, put=True, robot=R):
        return Tok(f"pushlab/@live/controller/{inst}/{robot}", zenoh.SampleKind.PUT if put else zenoh.SampleKind.DELETE)

    presence = ControllerPresence(R)
    lease = ControlLease(presence)
    a, b, c = "a" * 16, "b" * 16, "c" * 16
    for inst in (a, b):
        presence.on_live(live(inst))
        lease.update()
    presence.on_live(live(c, robot="other"))  # serves another robot
    assert lease.holder() == a and lease.epoch == 1 and lease.claim(b) is None
    key1 = lease.claim(a).key
    assert lease.release(b) is False and lease.holder() == a  # only the holder gives it away
    assert lease.release(a) is True and lease.holder() == b and lease.key != key1  # explicit hand-over
    presence.on_live(live(b, put=False))
    assert lease.update() is True and lease.holder() is None  # b lost; a released it and is not chosen
    assert lease.claim(a) is not None and lease.holder() == a and lease.epoch == 3  # a asks again
