"""The event inbox of a service loop, and clean stop on SIGTERM / SIGINT.

Zenoh callbacks only append to a ``queue.SimpleQueue`` (non-blocking, no zenoh call, safe from
any thread and from signal handlers); the service's one thread takes events with a timeout,
which a ``FifoChannel.recv()`` cannot do, so deadlines, resends and signals are all handled in
one plain loop.
"""

from __future__ import annotations

import queue
import signal
import threading
from collections.abc import Callable
from typing import Any

STOP = "stop"


class Inbox:
    """Events ``(kind, item)`` from zenoh callbacks, consumed by one service loop."""

    def __init__(self) -> None:
        self._q: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()

    def handler(self, kind: str) -> Callable[[Any], None]:
        """A zenoh callback that files each sample / query under ``kind``."""
        put = self._q.put

        def on_event(item: Any) -> None:
            put((kind, item))

        return on_event

    def put(self, kind: str, item: Any = None) -> None:
        self._q.put((kind, item))

    def get(self, timeout: float) -> tuple[str, Any] | None:
        """The next event, or ``None`` after ``timeout`` seconds (``<= 0``: do not wait)."""
        try:
            if timeout <= 0:
                return self._q.get_nowait()
            return self._q.get(timeout=timeout)
        except queue.Empty:
            return None

    def qsize(self) -> int:
        return self._q.qsize()


def stop_on_signals(inbox: Inbox | None = None) -> threading.Event:
    """An event set by SIGTERM / SIGINT (which also files a ``"stop"`` event in ``inbox``)."""
    stop = threading.Event()

    def handle(signum, frame) -> None:  # noqa: ARG001
        stop.set()
        if inbox is not None:
            inbox.put(STOP)

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handle)
        signal.signal(signal.SIGINT, handle)
    return stop
