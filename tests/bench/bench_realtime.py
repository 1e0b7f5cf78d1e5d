"""The realtime clock over Zenoh: deadline misses and control round trips of a long walk with pushes.

``python -m tests.bench.bench_realtime [--seconds 60] [--hz 200,500] [--loads idle,sweep]
[--schedulers ordinary,fifo]`` prints one JSON object. Each run is one episode (normal gait,
three medium pushes) through router + sim + controller processes on loopback under the realtime
clock (``pushlab.sim.local.run_via_zenoh``):

- ``idle``: nothing else runs; ``sweep``: a push dataset is generated beside it on every core
  (``pushlab dataset generate --workers <cpus>``), the machine's other work;
- ``ordinary``: the default scheduler (the loops spin briefly for a due answer);
- ``fifo``: router, sim and controller under SCHED_FIFO (``--realtime-priority``, via
  ``PUSHLAB_RT_PRIORITY``; their loops nap instead of spinning, ``pushlab.transport.scheduling``).

A deadline miss is a command that had not arrived 0.8 of a period after its state was sent (the
sim then holds the previous command). Each run also reports the time the hypervisor took the
virtual CPUs away (``steal_ms``, ``steal_bursts`` of 50 ms or more: ``machine.StealWatch``): a
vCPU taken for 100 ms stalls a SCHED_FIFO loop as much as any other. No timing is asserted
anywhere; this only measures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

from pushlab.numerics import pin_numeric_paths

pin_numeric_paths()

from tests.bench.bench_zenoh import _machine  # noqa: E402
from tests.bench.machine import StealWatch  # noqa: E402

RT_PRIORITY = 50
SCHEDULERS = ("ordinary", "fifo")
LOADS = ("idle", "sweep")


def walk_config(seconds: float, hz: int):
    from pushlab.config import GAITS
    from pushlab.episode.runner import EpisodeConfig
    from pushlab.world.pushes import PushSpec

    steps = math.ceil(seconds / GAITS["normal"].step_period)
    pushes = [PushSpec("medium", round(seconds * f, 2), 0.0) for f in (0.2, 0.5, 0.8)]
    return EpisodeConfig(gait="normal", steps=steps, control_hz=hz, pushes=pushes, seed=1)


def start_sweep(out_dir: str) -> subprocess.Popen:
    """A dataset generation on every core, in its own process group (stopped with ``stop_sweep``)."""
    argv = [sys.executable, "-m", "pushlab.cli", "dataset", "generate", "--kind", "push", "--trials", "100000",
            "--workers", str(os.cpu_count() or 1), "--out", out_dir]
    return subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def stop_sweep(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def one_run(seconds: float, hz: int, load: str, scheduler: str) -> dict:
    from pushlab.sim.local import run_via_zenoh
    from pushlab.transport.scheduling import Scheduling
    from pushlab.vocabulary import Clock

    env = Scheduling(RT_PRIORITY).to_env() if scheduler == "fifo" else {}
    role_env = {role: env for role in ("router", "sim", "controller")} if env else None
    cfg = walk_config(seconds, hz)
    with tempfile.TemporaryDirectory(prefix="bench-rt-") as tmp:
        sweep = start_sweep(os.path.join(tmp, "sweep")) if load == "sweep" else None
        try:
            if sweep is not None:
                time.sleep(3.0)  # its workers are busy before the walk starts
            with StealWatch() as steal:
                s = run_via_zenoh(cfg, clock=Clock.REALTIME, timeout_s=seconds * 2 + 30, role_env=role_env)
        except TimeoutError as exc:  # e.g. a controller slower than the period: degraded, back, degraded, ...
            return {"hz": hz, "load": load, "scheduler": scheduler, "end_reason": "no summary", "error": str(exc)}
        finally:
            if sweep is not None:
                stop_sweep(sweep)
    return {
        "hz": hz, "load": load, "scheduler": scheduler, "sim_time_s": s.get("sim_time_s"),
        "wall_time_s": s.get("wall_time_s"), "end_reason": s.get("end_reason"), "fell": s.get("fell"),
        "pushes_recovered": [p.get("recovered") for p in s.get("pushes", [])],
        "deadline_misses": s.get("deadline_misses"), "late_commands": s.get("late_commands"),
        "degraded_events": s.get("degraded_events"), "control_rtt_us": s.get("control_rtt_us"),
        "transport_rtt_us": s.get("transport_rtt_us"), "sim_tick_us": s.get("tick_us"), **steal.summary(),
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=float(os.environ.get("BENCH_RT_SECONDS", "60")))
    p.add_argument("--hz", default="200,500")
    p.add_argument("--loads", default=",".join(LOADS))
    p.add_argument("--schedulers", default=",".join(SCHEDULERS))
    a = p.parse_args(argv)
    runs = []
    for hz in (int(h) for h in a.hz.split(",")):
        for load in a.loads.split(","):
            for scheduler in a.schedulers.split(","):
                r = one_run(a.seconds, hz, load, scheduler)
                print(json.dumps(r), file=sys.stderr, flush=True)
                runs.append(r)
    print(json.dumps({"bench": "realtime", "machine": _machine(), "seconds": a.seconds, "runs": runs}))


if __name__ == "__main__":
    main(sys.argv[1:])
