"""Child processes, read from /proc, and a pytest plugin that fails the run when a test leaves one.

As a plugin (``pytest_plugins = ["tests.helpers.child_guard"]`` in ``tests/conftest.py``): after
each test it notes the descendants of the pytest process still running (naming the test that
first left each), and when the session ends (every fixture torn down) it gives them
``GRACE_S`` to exit; any still running fail the run, listed with their command lines.
The interpreter's own helpers (multiprocessing's resource tracker and forkserver, which live
until pytest exits) are not counted. Under pytest-xdist each worker guards the processes its own
tests start; the controlling process (whose children are the workers) checks nothing. Without
/proc (not Linux) it checks nothing.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from tests.helpers.waiting import wait_until

GRACE_S = 5.0
#: Command-line fragments of the interpreter's own long-lived helpers.
IGNORED = ("multiprocessing.resource_tracker", "multiprocessing.forkserver")
PROC = Path("/proc")


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of a process, or None when it is gone."""
    try:
        raw = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    fields = raw[raw.rindex(")") + 2 :].split()  # the name may hold spaces and parentheses
    return fields[0], int(fields[1])


def running(pid: int) -> bool:
    """The process exists and is not a zombie (a zombie has ended; only its exit status is left)."""
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")


def cmdline(pid: int) -> str:
    try:
        return (PROC / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def descendants(pid: int) -> list[int]:
    """Running children, grandchildren, ... of ``pid`` (zombies left out)."""
    parent_of: dict[int, int] = {}
    for p in PROC.iterdir():
        if p.name.isdigit():
            st = _stat(int(p.name))
            if st is not None and st[0] not in ("Z", "X"):
                parent_of[int(p.name)] = st[1]
    out, frontier = [], {pid}
    while frontier:
        frontier = {c for c, par in parent_of.items() if par in frontier}
        out.extend(sorted(frontier))
    return out


def _counted(pid: int) -> bool:
    cmd = cmdline(pid)
    return running(pid) and not any(s in cmd for s in IGNORED)


def leftover_children(pid: int | None = None) -> list[int]:
    """The counted descendants of ``pid`` (default: this process) still running."""
    return [c for c in descendants(os.getpid() if pid is None else pid) if _counted(c)]


_first_left_by: dict[int, str] = {}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    yield
    if PROC.is_dir():
        for c in leftover_children():
            _first_left_by.setdefault(c, item.nodeid)


def _is_xdist_controller(config) -> bool:
    """The process that hands tests to pytest-xdist workers (it runs none itself)."""
    return not hasattr(config, "workerinput") and bool(getattr(config.option, "numprocesses", None))


def pytest_sessionfinish(session, exitstatus):
    if not PROC.is_dir() or _is_xdist_controller(session.config):
        return
    wait_until(lambda: not leftover_children(), timeout=GRACE_S)
    left = leftover_children()
    if not left:
        return
    lines = [f"  pid {c} (after {_first_left_by.get(c, 'the session fixtures')}): {cmdline(c)[:200]}" for c in left]
    sys.stderr.write(f"\nchild_guard: {len(left)} child process(es) still running after the tests:\n"
                     + "\n".join(lines) + "\n")
    session.exitstatus = pytest.ExitCode.TESTS_FAILED
