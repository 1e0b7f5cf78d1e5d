"""The demo's processes on loopback: a Zenoh router, the sim, the controller, the classifier and
the recorder, each ``pushlab serve ...`` in its own process with explicit ``tcp/127.0.0.1``
endpoints and multicast scouting off (the default of ``pushlab.transport.zenoh_config``).

Optional services (classifier, recorder) that fail to start are reported and left out; the
stack stops every process it started, recorder last so it drains what the others published.
"""

from __future__ import annotations

import signal
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from pathlib import Path

from pushlab.sim.local import Service
from pushlab.transport.zenoh_config import LOOPBACK, free_port, loopback_endpoint

READY_TIMEOUT_S = 60.0


def wait_ready(svc: Service, timeout: float = READY_TIMEOUT_S) -> dict:
    """The service's ready line; fails at once if its process exits first."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return svc.wait_ready(min(0.5, max(0.01, deadline - time.monotonic())))
        except RuntimeError:
            if svc.proc.poll() is not None:
                tail = svc.log_tail(5).strip()
                raise RuntimeError(f"{svc.name} exited with {svc.proc.returncode}:\n{tail}") from None
            if time.monotonic() >= deadline:
                raise


class DemoStack:
    def __init__(self, robot: str, log_dir: Path, recordings: Path | None, models: Path | None,
                 progress: Callable[[str], None] = print, bodies_hz: float | None = None):
        self.robot = robot
        self.log_dir = log_dir
        self.recordings = recordings
        self.models = models
        self.progress = progress
        self.bodies_hz = bodies_hz
        self.router_port = free_port()
        self.endpoint = loopback_endpoint(self.router_port)
        self.services: dict[str, Service] = {}
        self.missing: dict[str, str] = {}  # optional service -> why it is not running
        self.classifier_url: str | None = None

    def _argv(self, *extra: str) -> list[str]:
        """A peer with its own loopback listener, connected to the router."""
        return [*extra, "--listen", loopback_endpoint(free_port()), "--connect", self.endpoint]

    def _start(self, name: str, argv: list[str]) -> Service:
        svc = Service(name, argv, log_dir=str(self.log_dir))
        self.services[name] = svc
        return svc

    def start(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.progress(f"starting zenoh router on {self.endpoint}")
        wait_ready(self._start("router", ["router", "--listen", self.endpoint]))
        sim_extra = ["--bodies-hz", str(self.bodies_hz)] if self.bodies_hz is not None else []
        pending = [self._start("sim", ["sim", *self._argv("--robot", self.robot, *sim_extra)]),
                   self._start("controller", ["controller", *self._argv("--robot", self.robot)])]
        if self.recordings is not None:
            pending.append(self._start_recorder(self.recordings))
        if self.models is not None:
            self._start_classifier()
        self.progress("starting sim, controller" + (", recorder" if self.recordings else "")
                      + (", classifier" if self.models else "") + " (separate processes)")
        for svc in pending:
            try:
                wait_ready(svc)
            except (RuntimeError, ValueError) as exc:
                if svc.name != "recorder":
                    raise
                self._drop(svc.name, f"did not start: {str(exc).splitlines()[0]}")
        if "classifier" in self.services:
            self._wait_classifier()

    def _start_recorder(self, out: Path, *extra: str) -> Service:
        return self._start("recorder", ["recorder", *self._argv("--out", str(out), *extra)])

    def start_recorder(self, out: Path, *extra: str) -> Service:
        """Start (another) recorder into ``out`` and wait until it subscribes."""
        svc = self._start_recorder(out, *extra)
        wait_ready(svc)
        return svc

    def stop_service(self, name: str) -> int | None:
        """Stop one service (SIGTERM); its exit code."""
        return self.services.pop(name).stop()

    def _start_classifier(self) -> None:
        port = free_port()
        self.classifier_url = f"http://{LOOPBACK}:{port}"
        self._start("classifier", ["classifier", "--host", LOOPBACK, "--port", str(port),
                                   "--models", str(self.models), *self._argv()])

    def _wait_classifier(self) -> None:
        svc = self.services["classifier"]
        deadline = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < deadline:
            if svc.proc.poll() is not None:
                tail = svc.log_tail(3).strip().splitlines()
                self._drop("classifier", f"exited ({tail[-1] if tail else 'no output'})")
                return
            try:
                with urllib.request.urlopen(f"{self.classifier_url}/livez", timeout=1.0) as r:
                    if r.status == 200:
                        return
            except (urllib.error.URLError, OSError):
                pass
            time.sleep(0.2)
        self._drop("classifier", f"not live after {READY_TIMEOUT_S:.0f} s")

    def _drop(self, name: str, why: str) -> None:
        self.missing[name] = why
        svc = self.services.pop(name, None)
        if svc is not None:
            svc.stop()
        self.progress(f"{name} unavailable: {why}; continuing without it")

    def has(self, name: str) -> bool:
        return name in self.services and self.services[name].proc.poll() is None

    def dead(self) -> list[str]:
        return [n for n, s in self.services.items() if s.proc.poll() is not None]

    def stop(self) -> dict[str, int | None]:
        """Stop every process (sim and controller first, recorder and router last); exit codes.

        SIGTERM, except SIGINT for the classifier (uvicorn's graceful shutdown).
        """
        order = [n for n in ("sim", "controller", "classifier", "recorder", "router") if n in self.services]
        codes = {}
        for name in order:
            sig = signal.SIGINT if name == "classifier" else signal.SIGTERM
            codes[name] = self.services.pop(name).stop(sig)
        return codes

    def __enter__(self) -> DemoStack:
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
