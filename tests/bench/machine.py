"""The machine a benchmark ran on, as each bench's JSON reports it."""

from __future__ import annotations

import os
import platform

import mujoco


def machine() -> dict:
    """Cores, platform, Python, MuJoCo and the 1-minute load average when the bench started."""
    return {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "mujoco": mujoco.__version__, "loadavg_1m": round(os.getloadavg()[0], 2)}


class StealWatch:
    """Time the hypervisor took this virtual machine's CPUs away ("steal" in ``/proc/stat``), sampled
    every 5 ms by a thread while a bench runs: a vCPU taken for 100 ms stalls whatever runs on it,
    SCHED_FIFO or not, so a realtime loop's misses are read next to it. Empty on other systems."""

    BURST_TICKS = 5  # a sample that saw 50 ms or more of steal on one CPU counts as a burst

    def __init__(self, period_s: float = 0.005):
        import threading

        self.period_s = period_s
        self.ticks: dict[str, int] = {}
        self.bursts: list[tuple[float, str, int]] = []  # (seconds from the start, cpu, ticks)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="steal-watch", daemon=True)

    @staticmethod
    def read() -> dict[str, int]:
        """Each CPU's steal so far, in clock ticks (USER_HZ, 10 ms)."""
        try:
            with open("/proc/stat") as f:
                return {p[0]: int(p[8]) for p in (ln.split() for ln in f) if p[0][:3] == "cpu" and p[0][3:].isdigit()}
        except (OSError, IndexError, ValueError):
            return {}

    def _run(self) -> None:
        import time

        t0, prev = time.monotonic(), self.read()
        while not self._stop.wait(self.period_s):
            now = self.read()
            for cpu, v in now.items():
                d = v - prev.get(cpu, v)
                self.ticks[cpu] = self.ticks.get(cpu, 0) + d
                if d >= self.BURST_TICKS:
                    self.bursts.append((round(time.monotonic() - t0, 3), cpu, d))
            prev = now

    def __enter__(self) -> StealWatch:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def summary(self) -> dict:
        """Steal per CPU (ms) and the bursts of 50 ms or more (count, and the longest in ms)."""
        tick_ms = 1000.0 / os.sysconf("SC_CLK_TCK")
        return {"steal_ms": {c: round(t * tick_ms) for c, t in sorted(self.ticks.items())},
                "steal_bursts": len(self.bursts),
                "longest_burst_ms": round(max((b[2] for b in self.bursts), default=0) * tick_ms)}
