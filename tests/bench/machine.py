"""The machine a benchmark ran on, as each bench's JSON reports it."""

from __future__ import annotations

import os
import platform

import mujoco


def machine() -> dict:
    """Cores, platform, Python, MuJoCo and the 1-minute load average when the bench started."""
    return {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "mujoco": mujoco.__version__, "loadavg_1m": round(os.getloadavg()[0], 2)}
