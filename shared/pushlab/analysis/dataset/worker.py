"""The pool initializer of local dataset workers: a worker dies with its parent.

Kept apart from the episode code, with nothing heavy imported, so a spawned worker arms it
within its interpreter's start-up: before numpy, MuJoCo or pyarrow load, and before any episode.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from contextlib import suppress

#: How often a worker checks that its parent is alive (s).
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Pool initializer: SIGKILL on the parent's death (``PR_SET_PDEATHSIG``, Linux), a thread
    that exits when the parent pid changes (everywhere), and SIGINT left to the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        with suppress(OSError, AttributeError):  # the watchdog below still ends it
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the death signal was armed
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()
