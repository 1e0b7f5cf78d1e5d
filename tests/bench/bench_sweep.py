"""Sweep benchmark: the rate of push-map trials on one core and in a process pool on every core,
and the time a 10,000-push sweep would take at the pool's rate (prints one JSON object).

Run: ``python -m tests.bench.bench_sweep``. A trial is what ``pushlab map`` and ``pushlab
boundary`` run per push: a copy of the probe's walk taken just before the push
(``WalkFork``), an exact impulse, stopped once the robot walks ``STOP_STEPS`` footsteps after it
(``boundary.trial``). The same trials run one after another in this process (the single-core
rate, its CPU per trial) and then in a pool of ``every_core()`` spawned workers, each a probe
at a time as the map hands them out (the walk forked once per probe and worker). ``scaling`` is
the pool's rate over the single-core rate, measured in this run. No timing is asserted anywhere.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from datetime import UTC, datetime
from multiprocessing import get_context

from pushlab.analysis.boundary import Probe, trial
from pushlab.config import every_core
from tests.bench.machine import machine

#: Probes (direction, push time) across the gait cycle, each tried at a few impulses near its edge.
PROBES = tuple(Probe("normal", "ankle+hip+step", t, angle) for angle in (0.0, 90.0, 180.0, -90.0) for t in (2.0, 2.6))
IMPULSES_NS = (4.0, 8.0, 12.0)
SWEEP_PUSHES = 10_000


def _probe_trials(probe: Probe) -> tuple[int, float]:
    """(trials run, this process's CPU seconds) for every impulse of one probe."""
    c0 = time.process_time()
    for impulse in IMPULSES_NS:
        trial(probe, impulse)
    return len(IMPULSES_NS), time.process_time() - c0


def _warm(_: int) -> None:
    """Hold a worker a moment so that each of the pool's workers takes one (imports done here)."""
    time.sleep(1.0)


def run() -> dict:
    t0 = time.perf_counter()
    serial = [_probe_trials(p) for p in PROBES]
    serial_s = time.perf_counter() - t0
    n = sum(k for k, _ in serial)
    cpu_per_trial = sum(c for _, c in serial) / n
    workers = every_core()
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        list(pool.map(_warm, range(workers)))  # every worker started and its imports done, not timed
        t0 = time.perf_counter()
        pooled = list(pool.map(_probe_trials, PROBES))
        pool_s = time.perf_counter() - t0
    single_rate, pool_rate = n / serial_s, sum(k for k, _ in pooled) / pool_s
    return {
        "trials": n,
        "single_core": {"trials_per_s": round(single_rate, 3), "cpu_s_per_trial": round(cpu_per_trial, 3)},
        "pool": {"workers": workers, "trials_per_s": round(pool_rate, 3)},
        "scaling": round(pool_rate / single_rate, 2),
        "sweep_10k_estimate_min": round(SWEEP_PUSHES / pool_rate / 60.0, 1),
    }


def main() -> dict:
    out = {
        "bench": "sweep",
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        **run(),
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
