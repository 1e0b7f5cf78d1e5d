"""A local stack on loopback (router + sim workers + controller as subprocesses), an
``EpisodeClient`` (start an episode on a sim worker, read its summary) and ``run_via_zenoh``:
one episode through a local stack, for ``pushlab walk --via-zenoh``.
"""

from __future__ import annotations

import itertools
import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from pushlab.transport import keys
from pushlab.transport.codec import dumps, loads
from pushlab.transport.zenoh_config import ZenohOptions, build_config, free_port, loopback_endpoint
from pushlab.vocabulary import Clock

STOP_TIMEOUT_S = 5.0
_COUNTER = itertools.count()


class Service:
    """One ``pushlab serve ...`` subprocess; its first stdout line (JSON) says it is ready."""

    def __init__(self, name: str, argv: Sequence[str], env: dict[str, str] | None = None,
                 log_dir: str | None = None):
        self.name = name
        tag = f"{os.getpid()}-{next(_COUNTER)}"
        self.log_path = os.path.join(log_dir or tempfile.gettempdir(), f"pushlab-{name}-{tag}.log")
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        cmd = [sys.executable, "-m", "pushlab.cli", "serve", *argv]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self._log, env=env)
        self._lines: queue.SimpleQueue[str] = queue.SimpleQueue()
        threading.Thread(target=self._drain, daemon=True).start()
        self.info: dict[str, Any] = {}

    def _drain(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            self._lines.put(raw.decode(errors="replace"))

    def wait_ready(self, timeout: float = 30.0) -> dict:
        try:
            line = self._lines.get(timeout=timeout)
        except queue.Empty:
            raise RuntimeError(f"{self.name} did not start in {timeout} s:\n{self.log_tail()}") from None
        self.info = json.loads(line)
        return self.info

    def log_tail(self, n: int = 20) -> str:
        try:
            with open(self.log_path, "rb") as f:
                return b"".join(f.readlines()[-n:]).decode(errors="replace")
        except OSError:
            return ""

    def stop(self, sig: int = signal.SIGTERM) -> int | None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


class LocalStack:
    """Router on a free loopback port; sims and controller as peers connected to it."""

    def __init__(self, robots: Sequence[str] = ("walker",), controller: bool = True,
                 sim_args: Sequence[str] = (), log_dir: str | None = None,
                 role_env: Mapping[str, Mapping[str, str]] | None = None):
        self.robots = [keys.check_robot_id(r) for r in robots]
        self.with_controller = controller
        self.sim_args = list(sim_args)
        self.log_dir = log_dir
        self.role_env = dict(role_env or {})  # extra environment by role: "router", "sim", "controller"
        self.port = free_port()
        self.endpoint = loopback_endpoint(self.port)
        self.services: dict[str, Service] = {}

    def _start(self, name: str, argv: list[str]) -> Service:
        extra = self.role_env.get(argv[0])
        svc = Service(name, argv, env={**os.environ, **extra} if extra else None, log_dir=self.log_dir)
        self.services[name] = svc
        return svc

    def start_controller(self) -> Service:
        return self._start("controller", ["controller", "--all", "--connect", self.endpoint])

    def __enter__(self) -> LocalStack:
        try:
            self._start("router", ["router", "--listen", self.endpoint]).wait_ready()
            pending = [self._start(f"sim-{r}", ["sim", "--robot", r, "--connect", self.endpoint,
                                                *self.sim_args]) for r in self.robots]
            if self.with_controller:
                pending.append(self.start_controller())
            for svc in pending:
                svc.wait_ready()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        for name in [n for n in self.services if n != "router"] + ["router"]:
            svc = self.services.pop(name, None)
            if svc is not None:
                svc.stop()

    def client_options(self) -> ZenohOptions:
        return ZenohOptions(mode="client", connect=[self.endpoint])

    def exited(self) -> str | None:
        """Which of the stack's services exited, with the first one's log tail (None: all run)."""
        dead = [n for n, svc in self.services.items() if svc.proc.poll() is not None]
        return f"{dead} exited:\n{self.services[dead[0]].log_tail()}" if dead else None


def start_request(cfg: Any, clock: str = Clock.LOCKSTEP) -> dict:
    """The ``control/start`` request for an ``EpisodeConfig``."""
    d = cfg.to_dict()
    d["pushes"] = [{k: v for k, v in p.items() if v is not None} for p in d.get("pushes", [])]
    return {**d, "clock": clock}


class EpisodeClient:
    """Runs episodes on one sim worker through Zenoh: ``control/start``, then the summary the sim
    publishes on ``episode`` (the one whose ``episode_id`` the start reply named). One episode at a
    time per robot; the session may be shared with other threads' clients of other robots."""

    def __init__(self, session, robot: str):
        self.session = session
        self.robot = keys.check_robot_id(robot)
        self._episodes: queue.SimpleQueue = queue.SimpleQueue()
        self._sub = session.declare_subscriber(keys.episode_key(self.robot), self._episodes.put)

    def start(self, request: dict, timeout_s: float = 30.0) -> str:
        """Send ``control/start``; the episode id (``RuntimeError`` if refused or unanswered)."""
        import zenoh

        replies = list(self.session.get(keys.control_key(self.robot, "start"), payload=dumps(request),
                                        encoding=zenoh.Encoding.APPLICATION_JSON, timeout=timeout_s))
        if not replies:
            raise RuntimeError(f"the sim worker of {self.robot} did not answer control/start")
        rep = replies[0]
        if rep.ok is None:
            raise RuntimeError(f"control/start refused: {rep.err.payload.to_string()}")
        return str(loads(rep.ok.payload)["episode"])

    def summary(self, episode: str, timeout_s: float = 300.0,
                failed: Callable[[], str | None] = lambda: None) -> dict:
        """The summary of ``episode`` (without ``schema`` / ``robot``). ``failed()`` is asked every
        second while waiting; a reason it returns (e.g. a process that exited) is raised."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                sample = self._episodes.get(timeout=max(0.0, min(1.0, deadline - time.monotonic())))
            except queue.Empty:
                if time.monotonic() >= deadline:
                    raise TimeoutError(f"no episode summary from {self.robot} after {timeout_s} s") from None
                reason = failed()
                if reason:
                    raise RuntimeError(reason) from None
                continue
            summary = loads(sample.payload)
            if summary.get("episode_id") == episode:
                summary.pop("schema", None)
                summary.pop("robot", None)
                return summary

    def run(self, request: dict, timeout_s: float = 300.0, failed: Callable[[], str | None] = lambda: None) -> dict:
        """Start an episode and wait for its summary."""
        return self.summary(self.start(request), timeout_s, failed)

    def close(self) -> None:
        self._sub.undeclare()


def run_via_zenoh(cfg: Any, clock: str = Clock.LOCKSTEP, robot: str = "walker", timeout_s: float = 300.0,
                  log_dir: str | None = None, role_env: Mapping[str, Mapping[str, str]] | None = None) -> dict:
    """Run ``cfg`` (an ``EpisodeConfig``) through router + sim + controller subprocesses on
    loopback; return the episode summary the sim published (without ``schema`` / ``robot``).
    ``role_env``: extra environment by role (e.g. ``pushlab.transport.scheduling``'s)."""
    import zenoh

    with (LocalStack([robot], log_dir=log_dir, role_env=role_env) as stack,
          zenoh.open(build_config(stack.client_options())) as s):
        client = EpisodeClient(s, robot)
        wait_for_tokens(s, [keys.sim_live_key(robot)], [keys.controller_live_selector()])
        summary = client.run(start_request(cfg, clock), timeout_s, stack.exited)
        client.close()
    return summary


def wait_for_tokens(session, exact: Sequence[str], selectors: Sequence[str] = (), timeout: float = 30.0) -> None:
    """Block until each key in ``exact`` and at least one token under each selector is alive."""
    deadline = time.monotonic() + timeout
    for sel in [*exact, *selectors]:
        while True:
            if list(session.liveliness().get(sel, timeout=1.0)):
                break
            if time.monotonic() >= deadline:
                raise TimeoutError(f"no liveliness token on {sel} after {timeout} s")
            time.sleep(0.05)
