"""Realtime scheduling of the services (pushlab.transport.scheduling): parsing, refusal, and a real
router process put under SCHED_FIFO on the CPUs asked for."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pushlab.transport.scheduling import ENV_CPUS, ENV_PRIORITY, Scheduling, add_scheduling_args, parse_cpus
from pushlab.transport.zenoh_config import free_port, loopback_endpoint
from pushlab.transport.zenoh_loop import NAP_MIN_S, Inbox, set_default_wait
from tests.helpers.waiting import wait_until


def _fifo_allowed() -> bool:
    """Whether this process may use SCHED_FIFO (tried in a child, which then exits)."""
    code = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0


def test_cpu_lists_parse_and_bad_ones_are_refused():
    assert parse_cpus("") == ()
    assert parse_cpus("1") == (1,)
    assert parse_cpus("0-2,5, 3") == (0, 1, 2, 3, 5)
    for bad in ("x", "3-1", "-1", "1-a"):
        with pytest.raises(ValueError):
            parse_cpus(bad)


def test_priority_comes_from_the_option_or_the_environment_and_is_bounded():
    p = argparse.ArgumentParser()
    add_scheduling_args(p)
    assert Scheduling.from_args(p.parse_args([]), env={}) == Scheduling(0, ())
    env = {ENV_PRIORITY: "40", ENV_CPUS: "1"}
    assert Scheduling.from_args(p.parse_args([]), env=env) == Scheduling(40, (1,))
    options = p.parse_args(["--realtime-priority", "7", "--cpus", "0"])
    assert Scheduling.from_args(options, env=env) == Scheduling(7, (0,))  # the options win
    assert Scheduling(40, (1,)).to_env() == env
    for bad in (-1, 100):
        with pytest.raises(ValueError):
            Scheduling(bad)
    with pytest.raises(ValueError):
        Scheduling.from_args(p.parse_args([]), env={ENV_PRIORITY: "high"})


def test_the_default_wait_applies_to_inboxes_made_after_it():
    before = Inbox()
    set_default_wait(0.0, NAP_MIN_S)
    try:
        after = Inbox()
        assert (after.spin_s, after.nap_max_s) == (0.0, NAP_MIN_S)
        assert before.spin_s > 0.0 and before.nap_max_s > NAP_MIN_S
    finally:
        set_default_wait(before.spin_s, before.nap_max_s)


def test_a_router_runs_under_sched_fifo_on_the_cpus_asked_or_refuses_with_the_reason():
    argv = [sys.executable, "-m", "pushlab.cli", "serve", "router", "--listen", loopback_endpoint(free_port()),
            "--realtime-priority", "10", "--cpus", "0"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        if not _fifo_allowed():  # no CAP_SYS_NICE here: a clear refusal, nothing started
            assert proc.wait(30) == 2
            assert "SCHED_FIFO priority 10 needs CAP_SYS_NICE" in proc.stderr.read()
            return
        assert proc.stdout.readline().startswith("{")  # ready: its session is open
        assert os.sched_getscheduler(proc.pid) == os.SCHED_FIFO
        assert os.sched_getparam(proc.pid).sched_priority == 10
        assert os.sched_getaffinity(proc.pid) == {0}
        # Zenoh's runtime threads (app-*, net-*, acc-*, ...) started after it and inherit it; the
        # pool numpy's BLAS started on import, before the option was read, stays ordinary
        zenoh_threads = [int(t) for t in os.listdir(f"/proc/{proc.pid}/task")
                         if not Path(f"/proc/{proc.pid}/task/{t}/comm").read_text().startswith(("pushlab", "python"))]
        assert zenoh_threads and all(os.sched_getscheduler(t) == os.SCHED_FIFO for t in zenoh_threads)
    finally:
        proc.terminate()
        wait_until(lambda: proc.poll() is not None, timeout=10)
        if proc.poll() is None:
            proc.kill()
        proc.wait()
