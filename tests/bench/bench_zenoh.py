"""Zenoh services benchmark: prints one JSON object (run: ``python -m tests.bench.bench_zenoh``).

- ``raw_pingpong``: two plain zenoh processes (peers through a router on loopback, express,
  callback + queue like the services) bouncing payloads of the sizes of a real state and command;
- ``control_round_trip``: this process plays the sim and sends the states of a real episode, one
  at a time, to the controller service (``pushlab serve controller``), waiting for each command;
  the controller reports its own time per answer (decode + controller core), so the round trip
  is also given without it; ``control_round_trip_echo_core`` is the same with ``--core echo`` (a
  null core): the service's whole transport path (JSON both ways, dispatch) next to the raw
  ping-pong;
- ``lockstep``: the same episode in-process and through router + sim + controller processes
  (``run_via_zenoh``): real-time factors, the sim's loop split and its measured round trip.

No timing is asserted anywhere; this only measures.
"""

from __future__ import annotations

import json
import os
import platform
import queue
import subprocess
import sys
import time
from datetime import UTC, datetime
from importlib import metadata

import numpy as np

N_PINGS = int(os.environ.get("BENCH_PINGS", "2000"))
STEPS = int(os.environ.get("BENCH_STEPS", "6"))


def _pct(xs) -> dict:
    a = np.asarray(xs, dtype=float) * 1e6
    return {"p50_us": round(float(np.percentile(a, 50)), 1), "p99_us": round(float(np.percentile(a, 99)), 1),
            "n": int(a.size)}


def _machine() -> dict:
    model = ""
    try:
        with open("/proc/cpuinfo") as f:
            model = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "")
    except OSError:
        pass
    return {"date": datetime.now(UTC).strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "cpu": model,
            "python": platform.python_version(), "zenoh": metadata.version("eclipse-zenoh"),
            "mujoco": metadata.version("mujoco")}


def _session(endpoint: str):
    import zenoh

    from pushlab.transport.zenoh_config import ZenohOptions, build_config

    return zenoh.open(build_config(ZenohOptions(connect=[endpoint])))


# ----------------------------------------------------------------------------- raw ping-pong

def pong(endpoint: str, reply_size: int, count: int) -> None:
    """The echo side of the raw ping-pong (run in its own process)."""
    import zenoh

    with _session(endpoint) as s:
        q: queue.SimpleQueue = queue.SimpleQueue()
        pub = s.declare_publisher("bench/pong", express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        sub = s.declare_subscriber("bench/ping", q.put)
        token = s.liveliness().declare_token("bench/@live/pong")
        reply = b"r" * reply_size
        for _ in range(count):
            q.get(timeout=30)
            pub.put(reply)
        time.sleep(0.3)
        token.undeclare()
        sub.undeclare()


def raw_pingpong(endpoint: str, ping_size: int, reply_size: int) -> dict:
    import zenoh

    warm = 200
    proc = subprocess.Popen([sys.executable, __file__, "--pong", endpoint, str(reply_size), str(N_PINGS + warm)])
    try:
        with _session(endpoint) as s:
            q: queue.SimpleQueue = queue.SimpleQueue()
            pub = s.declare_publisher("bench/ping", express=True,
                                      congestion_control=zenoh.CongestionControl.BLOCK)
            sub = s.declare_subscriber("bench/pong", q.put)
            while not list(s.liveliness().get("bench/@live/pong", timeout=1.0)):
                time.sleep(0.05)
            time.sleep(0.3)
            payload = b"p" * ping_size
            ts = []
            for _ in range(N_PINGS + warm):
                t0 = time.perf_counter()
                pub.put(payload)
                q.get(timeout=30)
                ts.append(time.perf_counter() - t0)
            sub.undeclare()
    finally:
        proc.wait(30)
    return {**_pct(ts[warm:]), "ping_bytes": ping_size, "reply_bytes": reply_size}


# ----------------------------------------------------------------------------- control round trip

def episode_states(cfg) -> list:
    """The states of an in-process episode, in order (what a lockstep sim would send)."""
    from pushlab.episode.runner import Episode

    ep = Episode(cfg)
    states = [ep.state]
    while ep.tick():
        states.append(ep.state)
    return states[:-1]


def control_round_trip(endpoint: str, cfg, states: list, core: str = "walking") -> dict:
    from pushlab.sim.local import Service, wait_for_tokens
    from pushlab.transport import auth, keys, messages

    ctl = Service(f"bench-controller-{core}",
                  ["controller", "--robot", "bench", "--core", core, "--connect", endpoint])
    try:
        ctl.wait_ready()
        with _session(endpoint) as s:
            q: queue.SimpleQueue = queue.SimpleQueue()
            sub = s.declare_subscriber(keys.command_key("bench"), q.put)
            pub = s.declare_publisher(keys.state_key("bench"), express=True, encoding="application/json")
            key = auth.new_key()  # this process plays the sim: it grants the lease and seals the states
            granted: queue.SimpleQueue = queue.SimpleQueue()

            def lease(query) -> None:
                req = json.loads(query.payload.to_bytes())
                if auth.proves(req.get("instance", ""), req.get("secret")):
                    query.reply(query.key_expr, json.dumps({"holder": True, "holder_instance": req["instance"],
                                                            "lease": 1, "key": key.hex()}))
                    granted.put(True)

            lease_q = s.declare_queryable(keys.lease_key("bench"), lease)
            token = s.liveliness().declare_token(keys.sim_live_key("bench"))
            wait_for_tokens(s, [], [keys.controller_live_selector()])
            granted.get(timeout=30)
            time.sleep(0.3)
            config = cfg.to_dict()
            rtt, ctrl = [], []
            for st in states:
                t0 = time.perf_counter()
                pub.put(auth.seal(key, messages.encode_state("bench", f"bench-{core}", config, st, lease=1)))
                msg = messages.decode_command(q.get(timeout=30).payload)
                rtt.append(time.perf_counter() - t0)
                assert msg.command.seq == st.seq
                ctrl.append(1e-6 * (msg.ctrl_us or 0.0))
            sub.undeclare()
            token.undeclare()
            lease_q.undeclare()
            size_state = len(auth.seal(key, messages.encode_state("bench", "bench-ep", config,
                                                                  states[len(states) // 2], lease=1)))
    finally:
        ctl.stop()
    rtt_a, ctrl_a = np.asarray(rtt), np.asarray(ctrl)
    return {"with_controller": _pct(rtt_a), "controller_time": _pct(ctrl_a),
            "without_controller_time": _pct(rtt_a - ctrl_a), "state_bytes": size_state}


# ----------------------------------------------------------------------------- lockstep RTF

def lockstep(cfg) -> dict:
    from pushlab.episode.runner import run_episode
    from pushlab.sim.local import run_via_zenoh

    a = run_episode(cfg).summary()
    b = run_via_zenoh(cfg)
    rtf_in = a["sim_time_s"] / a["wall_time_s"]
    rtf_z = b["sim_time_s"] / b["wall_time_s"]
    return {
        "steps": cfg.steps, "sim_time_s": a["sim_time_s"], "ticks": round(a["sim_time_s"] * cfg.control_hz),
        "same_hash": a["trajectory_sha256"] == b["trajectory_sha256"],
        "rtf_in_process": round(rtf_in, 2), "rtf_zenoh": round(rtf_z, 2), "ratio": round(rtf_z / rtf_in, 3),
        "sim_control_rtt_us": b.get("control_rtt_us"), "sim_transport_rtt_us": b.get("transport_rtt_us"),
        "sim_tick_us": b.get("tick_us"),
    }


def main() -> None:
    from pushlab.episode.runner import EpisodeConfig, make_controller
    from pushlab.sim.local import Service
    from pushlab.transport import codec, messages
    from pushlab.transport.zenoh_config import free_port, loopback_endpoint
    from pushlab.world.pushes import PushSpec

    cfg = EpisodeConfig(gait="normal", steps=STEPS, pushes=[PushSpec("medium", 1.5)])
    states = episode_states(cfg)
    mid = states[len(states) // 2]
    cmd = make_controller(cfg).step(states[0])
    state_bytes = len(messages.encode_state("bench", "bench-ep", cfg.to_dict(), mid))
    cmd_bytes = len(messages.encode_command("bench", "bench-ep", cmd, ctrl_us=123.4))

    endpoint = loopback_endpoint(free_port())
    router = Service("bench-router", ["router", "--listen", endpoint])
    try:
        router.wait_ready()
        # the machine is shared: measure the raw baseline before and after the service paths
        raw_a = raw_pingpong(endpoint, state_bytes, cmd_bytes)
        echo = control_round_trip(endpoint, cfg, states, "echo")
        ctl = control_round_trip(endpoint, cfg, states)
        raw_b = raw_pingpong(endpoint, state_bytes, cmd_bytes)
    finally:
        router.stop()
    ls = lockstep(cfg)
    raw = {k: round((raw_a[k] + raw_b[k]) / 2, 1) for k in ("p50_us", "p99_us")}
    raw.update(runs=[raw_a, raw_b], ping_bytes=state_bytes, reply_bytes=cmd_bytes)
    out = {
        "bench": "zenoh", "machine": _machine(), "json_codec": "orjson" if codec._orjson else "stdlib",
        "raw_pingpong": raw,
        "control_round_trip_echo_core": echo,
        "control_round_trip": ctl,
        "ratio_p50_echo_core": round(echo["with_controller"]["p50_us"] / raw["p50_us"], 2),
        "ratio_p50_walking_core_minus_its_time": round(ctl["without_controller_time"]["p50_us"] / raw["p50_us"], 2),
        "lockstep": ls,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--pong":
        pong(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    else:
        main()
