"""Recorder benchmark: prints one JSON object (run: ``python -m tests.bench.bench_recorder``).

- the demo's episodes over Zenoh (router, sim, controller as processes, lockstep, the demo's own
  collector subscribed as in ``pushlab demo``) with and without the recorder process, alternating
  rounds in one run: wall time per simulated second and the ratio (aim <= 1.15);
- the recorder's CPU while it records (cores, from /proc), and whether it dropped anything
  (every tick's row is in its file);
- the sim's own split of a tick (``tick_us`` of its summaries) with and without: ``telemetry``
  grows by the joints / bodies encoding that only happens for a subscriber, ``await_command``
  by the CPU the recorder takes from the sim and the controller on a shared machine;
- ``.rrd`` megabytes per simulated minute;
- the recorder core alone fed an in-process episode: microseconds per tick, ticks/s on one core;
- the recorder process fed over Zenoh at fixed rates above lockstep (an episode's messages
  replayed by a publisher with the sim's congestion control): ticks/s offered, kept, CPU.

No assertions: numbers only. ``BENCH_ROUNDS`` (default 2) rounds of each condition.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

ROUNDS = int(os.environ.get("BENCH_ROUNDS", "2"))
LEVELS = ("low", "medium")
STEPS = 6


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _round(session, inbox, stack, episodes, phases: dict | None = None) -> tuple[float, float, list]:
    """Run the episodes; wall and sim seconds, (episode id, sim time) each; the sim's per-tick
    phase times (``tick_us``, weighted by ticks) are summed into ``phases``."""
    from pushlab.demo.run import play_episode

    wall = sim = 0.0
    done = []
    for ep in episodes:
        col, summary, w = play_episode(session, inbox, stack, ep, 120.0)
        wall += w
        sim += float(summary["sim_time_s"])
        done.append((summary["episode_id"], summary["sim_time_s"]))
        if phases is not None:
            n = len(col.ticks())
            phases["ticks"] = phases.get("ticks", 0) + n
            for k, v in (summary.get("tick_us") or {}).items():
                phases[k] = phases.get(k, 0.0) + v * n
    return wall, sim, done


def _per_tick(phases: dict) -> dict:
    n = max(phases.pop("ticks", 1), 1)
    return {k: round(v / n, 1) for k, v in phases.items()}


def over_zenoh(tmp: Path) -> dict:
    import zenoh

    from pushlab.config import CONTROL_HZ
    from pushlab.demo.scenario import ROBOT, scenario
    from pushlab.demo.stack import DemoStack
    from pushlab.recorder import layout as L
    from pushlab.recorder.readback import entity_rows
    from pushlab.sim.local import wait_for_tokens
    from pushlab.transport import keys
    from pushlab.transport.zenoh_config import ZenohOptions, build_config, free_port, loopback_endpoint
    from pushlab.transport.zenoh_loop import Inbox

    episodes = scenario(LEVELS, STEPS, crouch=True)
    out = tmp / "recordings"
    res: dict = {"without": [], "with": [], "recorder_cpu_cores": [], "episodes_per_round": len(episodes)}
    recorded: list = []
    phases_without: dict = {}
    phases_with: dict = {}
    with DemoStack(ROBOT, tmp / "logs", None, None, lambda m: None) as stack:
        zopts = ZenohOptions(mode="peer", listen=[loopback_endpoint(free_port())], connect=[stack.endpoint])
        with zenoh.open(build_config(zopts)) as session:
            inbox = Inbox()
            subs = [session.declare_subscriber(keys.robot_key(ROBOT, s), inbox.handler(s))
                    for s in (keys.STATE, keys.ZMP, keys.COMMAND, keys.EPISODE)]
            wait_for_tokens(session, [keys.sim_live_key(ROBOT)], [keys.controller_live_selector()])
            _round(session, inbox, stack, episodes[:1])  # warm-up
            for _ in range(ROUNDS):
                wall, sim, _ = _round(session, inbox, stack, episodes, phases_without)
                res["without"].append(wall / sim)
                rec = stack.start_recorder(out)
                time.sleep(0.5)
                c0, t0 = _cpu_s(rec.proc.pid), time.perf_counter()
                wall, sim, done = _round(session, inbox, stack, episodes, phases_with)
                res["recorder_cpu_cores"].append((_cpu_s(rec.proc.pid) - c0) / (time.perf_counter() - t0))
                res["with"].append(wall / sim)
                recorded += done
                stack.stop_service("recorder")
            for s in subs:
                s.undeclare()
    files = sorted(out.glob("*.rrd"))
    sim_total = sum(t for _, t in recorded)
    missing = 0
    for ep_id, t in recorded:
        [f] = [p for p in files if p.name.endswith(f"-{ep_id}.rrd")]
        rows = entity_rows(f)
        missing += (round(t * CONTROL_HZ) + 1) - rows.get(L.joint("left_knee"), 0)
    w, r = min(res["without"]), min(res["with"])
    return {
        "wall_per_sim_s_without": [round(x, 4) for x in res["without"]],
        "wall_per_sim_s_with": [round(x, 4) for x in res["with"]],
        "ratio_best": round(r / w, 3),
        "ratio_mean": round(sum(res["with"]) / sum(res["without"]), 3),
        "ticks_per_wall_s_without": round(CONTROL_HZ / w),
        "ticks_per_wall_s_with": round(CONTROL_HZ / r),
        "sim_tick_us_without": _per_tick(phases_without),
        "sim_tick_us_with": _per_tick(phases_with),
        "recorder_cpu_cores": [round(x, 3) for x in res["recorder_cpu_cores"]],
        "recorded_episodes": len(recorded),
        "missing_ticks": missing,
        "rrd_mb_per_sim_minute": round(sum(f.stat().st_size for f in files) / 1e6 / sim_total * 60.0, 2),
    }


def core_alone(tmp: Path) -> dict:
    from pushlab.episode.config import EpisodeConfig
    from pushlab.recorder.core import RecorderCore
    from pushlab.recorder.model import shipped
    from pushlab.recorder.replay import episode_events
    from pushlab.world.pushes import PushSpec

    cfg = EpisodeConfig(gait="normal", steps=STEPS, pushes=[PushSpec("low", 2.5)])
    events = list(episode_events(cfg))
    ticks = sum(1 for k, _ in events if k.endswith("/joints"))
    best = float("inf")
    for i in range(3):
        core = RecorderCore(tmp / f"core{i}", models=lambda r: shipped(), linger_s=0)
        t0 = time.perf_counter()
        for k, p in events:
            core.handle(k, p)
        core.close_all()
        best = min(best, time.perf_counter() - t0)
    return {"ticks": ticks, "messages": len(events), "us_per_tick": round(best / ticks * 1e6, 1),
            "ticks_per_core_s": round(ticks / best)}


def paced(tmp: Path, rates: tuple[int, ...] = (1000, 2000, 4000, 8000), tick_cc: str = "drop") -> list[dict]:
    """Replay one episode's messages at ``rate`` ticks per wall second into a recorder process.

    ``tick_cc`` is the congestion control of the tick streams (joints, zmp, bodies): ``drop`` as
    the sim publishes them today (a full queue anywhere on the way drops), or ``block``."""
    import zenoh

    from pushlab.config import CONTROL_HZ
    from pushlab.demo.stack import wait_ready
    from pushlab.episode.config import EpisodeConfig
    from pushlab.recorder import layout as L
    from pushlab.recorder.readback import entity_rows
    from pushlab.recorder.replay import episode_events
    from pushlab.sim.local import Service
    from pushlab.transport import keys
    from pushlab.transport.zenoh_config import ZenohOptions, build_config, free_port, loopback_endpoint
    from pushlab.world.pushes import PushSpec

    tmp.mkdir(parents=True, exist_ok=True)
    cfg = EpisodeConfig(gait="normal", steps=STEPS, pushes=[PushSpec("low", 2.5)])
    base = list(episode_events(cfg, episode="paced0000000"))
    ticks = sum(1 for k, _ in base if k.endswith("/joints"))
    router = loopback_endpoint(free_port())
    out = []
    r = Service("bench-router", ["router", "--listen", router], log_dir=str(tmp))
    try:
        wait_ready(r)
        rec = Service("bench-recorder", ["recorder", "--out", str(tmp / "paced"), "--linger", "0.5",
                                         "--listen", loopback_endpoint(free_port()), "--connect", router],
                      log_dir=str(tmp))
        wait_ready(rec)
        opts = ZenohOptions(listen=[loopback_endpoint(free_port())], connect=[router])
        with zenoh.open(build_config(opts)) as s:
            tick_streams = {keys.JOINTS, keys.ZMP, keys.BODIES}
            tick = zenoh.CongestionControl.DROP if tick_cc == "drop" else zenoh.CongestionControl.BLOCK
            pubs = {}
            for k, _ in base:
                if k not in pubs:
                    cc = tick if k.rsplit("/", 1)[1] in tick_streams else zenoh.CongestionControl.BLOCK
                    pubs[k] = s.declare_publisher(k, encoding=zenoh.Encoding.APPLICATION_JSON, congestion_control=cc)
            time.sleep(1.0)
            for i, rate in enumerate(rates):
                ep = f"paced{tick_cc[0]}{i:06d}".encode()
                events = [(k, p.replace(b"paced0000000", ep)) for k, p in base]
                c0, t0 = _cpu_s(rec.proc.pid), time.perf_counter()
                n = 0
                for k, p in events:
                    pubs[k].put(p)
                    if k.endswith("/joints"):
                        n += 1
                        ahead = n / rate - (time.perf_counter() - t0)
                        if ahead > 0.002:  # sleep, do not spin: the publisher shares the 2 cores
                            time.sleep(ahead)
                wall = time.perf_counter() - t0
                time.sleep(2.0)  # linger, close
                cpu = _cpu_s(rec.proc.pid) - c0
                [f] = sorted((tmp / "paced").glob(f"*-{ep.decode()}.rrd"))
                rows = entity_rows(f).get(L.joint("left_knee"), 0)
                out.append({"offered_ticks_per_s": round(ticks / wall), "ticks": ticks, "recorded": rows,
                            "missing": ticks - rows, "recorder_cpu_s_per_1000_ticks": round(cpu / ticks * 1000, 3),
                            "sim_s_per_wall_s": round(ticks / CONTROL_HZ / wall, 1)})
        rec.stop()
    finally:
        r.stop()
    return out


def main() -> None:
    tmp = Path(tempfile.mkdtemp(prefix="pushlab-bench-recorder-"))
    try:
        out = {
            "bench": "recorder",
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()},
            "rounds": ROUNDS,
            "scenario": {"levels": list(LEVELS), "crouch": True, "steps": STEPS, "clock": "lockstep"},
            "over_zenoh": over_zenoh(tmp),
            "core_alone": core_alone(tmp),
            "paced_over_zenoh_drop": paced(tmp / "drop", tick_cc="drop"),
            "paced_over_zenoh_block": paced(tmp / "block", tick_cc="block"),
        }
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
