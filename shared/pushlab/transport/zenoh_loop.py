"""The event inbox of a service loop, and clean stop on SIGTERM / SIGINT.

Two kinds of sources feed one loop thread:

- callbacks (queries, liveliness, signals) only append to a ``queue.SimpleQueue``: non-blocking,
  no zenoh call, safe from any thread and from signal handlers;
- the hot streams (``state`` for the controller, ``command`` for the sim) arrive in
  ``zenoh.handlers.FifoChannel``s, which zenoh fills without Python's GIL; the loop polls them
  with ``try_recv()``.

``get(timeout)`` polls both. Where an event is due soon it spins (``sched_yield`` between polls)
for up to ``SPIN_S``, so it is taken at once instead of after a sleeping thread's wake-up (on
these 2-vCPU machines that halves the lockstep round trip): ``spin=True`` when the caller knows
(the sim has just sent a state), or by rhythm: when events come at a steady rate (the mean gap
under ``RHYTHM_S``, e.g. a realtime controller at 200 Hz) it naps until ``SPIN_LEAD_S`` before
the next is due and spins from there. Otherwise it naps, at most ``NAP_MAX_S`` while traffic is
recent and ``NAP_IDLE_S`` when idle. (A ``FifoChannel.recv()`` would block with no timeout: no
deadlines, no signals.)
"""

from __future__ import annotations

import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

STOP = "stop"
SPIN_S = float(os.environ.get("PUSHLAB_SPIN_S", "0.003"))  # 0 disables spinning
RHYTHM_S = 0.025  # events this close (on average) are expected: spin shortly before the next
SPIN_LEAD_S = 1e-3
NAP_MIN_S = 50e-6
NAP_MAX_S = 0.5e-3
NAP_IDLE_S = 5e-3  # after IDLE_S without events
IDLE_S = 1.0


_default_wait = (SPIN_S, NAP_MAX_S)


def set_default_wait(spin_s: float, nap_max_s: float = NAP_MAX_S) -> None:
    """How every ``Inbox`` made from now on in this process waits: its spin (0: never) and its
    longest nap while traffic is recent (under SCHED_FIFO, ``pushlab.transport.scheduling``: no
    spin, ``NAP_MIN_S`` naps, so a due answer waits at most that long)."""
    global _default_wait
    _default_wait = (spin_s, nap_max_s)


class Inbox:
    """Events ``(kind, item)`` from zenoh callbacks and polled channels, for one service loop."""

    def __init__(self, spin_s: float | None = None, nap_max_s: float | None = None) -> None:
        self._q: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._polled: list[tuple[str, Any]] = []
        self.spin_s = _default_wait[0] if spin_s is None else spin_s
        self.nap_max_s = _default_wait[1] if nap_max_s is None else nap_max_s
        self._last_event = 0.0
        self._gap = 1.0  # moving average of the time between events, s

    def handler(self, kind: str) -> Callable[[Any], None]:
        """A zenoh callback that files each sample / query under ``kind``."""
        put = self._q.put

        def on_event(item: Any) -> None:
            put((kind, item))

        return on_event

    def poll(self, kind: str, source: Any) -> None:
        """Also take events from ``source.try_recv()`` (a subscriber declared with a FifoChannel)."""
        self._polled.append((kind, source))

    def put(self, kind: str, item: Any = None) -> None:
        self._q.put((kind, item))

    def _take(self) -> tuple[str, Any] | None:
        for kind, src in self._polled:
            item = src.try_recv()
            if item is not None:
                return kind, item
        try:
            return self._q.get_nowait()
        except queue.Empty:
            return None

    def get(self, timeout: float, spin: bool | None = None) -> tuple[str, Any] | None:
        """The next event, or ``None`` after ``timeout`` seconds (``<= 0``: do not wait).

        ``spin``: True to spin at once (a reply is due), False never, None by rhythm.
        """
        ev = self._take()
        if ev is not None or timeout <= 0:
            return self._seen(ev)
        if not self._polled:
            try:
                return self._seen(self._q.get(timeout=timeout))
            except queue.Empty:
                return None
        now = time.perf_counter()
        deadline = now + timeout
        recent = now - self._last_event < IDLE_S
        if spin is None:
            spin = recent and self._gap < RHYTHM_S
            spin_from = max(now, self._last_event + self._gap - SPIN_LEAD_S)
        else:
            spin_from = now
        spin_until = min(deadline, spin_from + self.spin_s) if spin and self.spin_s > 0 else now
        nap_max = self.nap_max_s if recent else NAP_IDLE_S
        nap = NAP_MIN_S
        while True:
            ev = self._take()
            if ev is not None:
                return self._seen(ev)
            now = time.perf_counter()
            if now >= deadline:
                return None
            if spin_from <= now < spin_until:
                os.sched_yield()
                continue
            wake = deadline if now >= spin_until else spin_from
            time.sleep(max(0.0, min(nap, wake - now)))
            nap = min(2 * nap, nap_max)

    def _seen(self, ev: tuple[str, Any] | None) -> tuple[str, Any] | None:
        if ev is not None:
            now = time.perf_counter()
            self._gap = 0.8 * self._gap + 0.2 * min(now - self._last_event, 1.0)
            self._last_event = now
        return ev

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


def run_service(conf: Any, make_service: Callable[[Any], Any], stop: threading.Event | None = None) -> None:
    """Open a Zenoh session with ``conf``, build the service in it, declare it and run it until
    ``stop`` is set (default: SIGTERM / SIGINT); the service is closed and the session with it."""
    import zenoh

    with zenoh.open(conf) as session:
        svc = make_service(session)
        stop = stop or stop_on_signals(svc.inbox)
        svc.declare()
        try:
            svc.run(stop)
        finally:
            svc.close()
