"""The service inbox: callbacks never block, the loop waits with a timeout, signals wake it."""

import os
import signal
import threading
import time

from pushlab.transport.zenoh_loop import STOP, Inbox, stop_on_signals


def test_inbox_orders_events_and_times_out():
    box = Inbox()
    cb = box.handler("cmd")
    cb(1)
    box.put("query", 2)
    assert box.qsize() == 2
    assert box.get(0.1) == ("cmd", 1) and box.get(0) == ("query", 2)
    t0 = time.perf_counter()
    assert box.get(0.05) is None
    assert 0.04 < time.perf_counter() - t0 < 1.0
    assert box.get(0) is None


def test_events_from_other_threads_wake_the_loop():
    box = Inbox()
    threading.Timer(0.05, box.handler("cmd"), args=("late",)).start()
    t0 = time.perf_counter()
    assert box.get(5.0) == ("cmd", "late")
    assert time.perf_counter() - t0 < 2.0


def test_sigterm_sets_stop_and_files_a_stop_event():
    box = Inbox()
    old = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    try:
        stop = stop_on_signals(box)
        os.kill(os.getpid(), signal.SIGTERM)
        assert box.get(2.0) == (STOP, None)
        assert stop.is_set()
    finally:
        signal.signal(signal.SIGTERM, old[0])
        signal.signal(signal.SIGINT, old[1])
