"""A test client for the pushlab services written against plain ``zenoh`` and ``json`` only.

No project imports: this is what any user's script sees. Services are started as separate
processes (``python -m pushlab.cli serve ...``) on loopback ports with multicast scouting off.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import zenoh

LOOPBACK = "127.0.0.1"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def endpoint(port: int) -> str:
    return f"tcp/{LOOPBACK}:{port}"


def client_config(port: int) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint(port)]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


class Proc:
    """A ``pushlab serve ...`` process; ready once it printed its JSON line."""

    def __init__(self, name: str, *args: str, log_dir: str):
        self.name = name
        self.log_path = os.path.join(log_dir, f"{name}.log")
        self._log = open(self.log_path, "wb")  # noqa: SIM115
        self.p = subprocess.Popen(
            [sys.executable, "-m", "pushlab.cli", "serve", *args],
            stdout=subprocess.PIPE, stderr=self._log,
        )
        self._lines: queue.SimpleQueue = queue.SimpleQueue()
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        for line in self.p.stdout:
            self._lines.put(line)

    def ready(self, timeout: float = 30.0) -> dict:
        try:
            return json.loads(self._lines.get(timeout=timeout))
        except queue.Empty:
            raise AssertionError(f"{self.name} not ready:\n{self.log()}") from None

    def log(self) -> str:
        with open(self.log_path, "rb") as f:
            return f.read().decode(errors="replace")[-3000:]

    def alive(self) -> bool:
        return self.p.poll() is None

    def kill9(self) -> None:
        self.p.send_signal(signal.SIGKILL)
        self.p.wait(10)

    def stop(self, timeout: float = 8.0) -> int:
        """SIGTERM; the return code (raises if the process hangs)."""
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
                raise AssertionError(f"{self.name} did not exit on SIGTERM:\n{self.log()}") from None
        self._log.close()
        return self.p.returncode


@dataclass
class Msg:
    key: str
    obj: dict | None
    raw: bytes
    encoding: str
    wall: float


@dataclass
class Collector:
    """Every sample under a key expression, decoded as JSON (``obj`` None unless a JSON object);
    samples above ``max_bytes`` (an attack's payloads) are only counted in ``skipped``."""

    msgs: list[Msg] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)
    max_bytes: int = 1 << 20
    skipped: int = 0

    def __call__(self, sample: zenoh.Sample) -> None:
        if len(sample.payload) > self.max_bytes:
            self.skipped += 1
            return
        raw = sample.payload.to_bytes()
        try:
            obj = json.loads(raw)
        except ValueError:
            obj = None
        if not isinstance(obj, dict):
            obj = None
        with self.lock:
            self.msgs.append(Msg(str(sample.key_expr), obj, raw, str(sample.encoding), time.monotonic()))

    def on(self, stream: str) -> list[Msg]:
        with self.lock:
            return [m for m in self.msgs if m.key.rsplit("/", 1)[-1] == stream]

    def wait_for(self, pred, timeout: float, what: str = "message") -> Msg:
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            with self.lock:
                new = self.msgs[seen:]
                seen = len(self.msgs)
            for m in new:
                if m.obj is not None and pred(m):
                    return m
            time.sleep(0.02)
        raise AssertionError(f"no {what} within {timeout} s")


def query(session: zenoh.Session, key: str, payload: bytes | str | None = None, timeout: float = 10.0):
    """``[(ok, json object)]`` of the replies to a ``get``."""
    kw = {"timeout": timeout}
    if payload is not None:
        kw["payload"] = payload
        kw["encoding"] = zenoh.Encoding.APPLICATION_JSON
    out = []
    for rep in session.get(key, **kw):
        if rep.ok is not None:
            out.append((True, json.loads(rep.ok.payload.to_bytes())))
        else:
            out.append((False, json.loads(rep.err.payload.to_bytes())))
    return out


def wait_token(session: zenoh.Session, selector: str, timeout: float = 20.0) -> list[str]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        keys = [str(r.ok.key_expr) for r in session.liveliness().get(selector, timeout=1.0) if r.ok]
        if keys:
            return keys
        time.sleep(0.05)
    raise AssertionError(f"no liveliness token on {selector}")


def walk_in_process(*args: str) -> dict:
    """The in-process reference: ``pushlab walk --json ...`` in a subprocess."""
    out = subprocess.run([sys.executable, "-m", "pushlab.cli", "walk", "--json", *args],
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(out.stdout)


class Stack:
    """Router on a free loopback port; sims and controllers connect to it as peers."""

    def __init__(self, log_dir: str):
        self.log_dir = log_dir
        self.port = free_port()
        self.procs: dict[str, Proc] = {}

    def start(self, name: str, *args: str, connect: bool = True) -> Proc:
        extra = ["--connect", endpoint(self.port)] if connect else []
        p = Proc(name, *args, *extra, log_dir=self.log_dir)
        self.procs[name] = p
        return p

    def router(self) -> Proc:
        p = self.start("router", "router", "--listen", endpoint(self.port), connect=False)
        p.ready()
        return p

    def sim(self, robot: str, *args: str) -> Proc:
        return self.start(f"sim-{robot}", "sim", "--robot", robot, *args)

    def controller(self, name: str = "controller", *args: str) -> Proc:
        return self.start(name, "controller", *(args or ("--all",)))

    def close(self) -> dict[str, int]:
        codes = {}
        for name in [n for n in self.procs if n != "router"] + (["router"] if "router" in self.procs else []):
            p = self.procs.pop(name)
            codes[name] = p.stop() if p.alive() else p.p.returncode
        return codes
