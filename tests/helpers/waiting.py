"""Polling for a condition in tests that wait on other processes."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait_until(cond: Callable[[], bool], timeout: float = 30.0) -> bool:
    """True once ``cond()`` holds, polling every 0.1 s for at most ``timeout`` seconds."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return True
        time.sleep(0.1)
    return cond()
