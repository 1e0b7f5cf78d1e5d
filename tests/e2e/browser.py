"""What the browser tests share: Debian's headless ``chromium`` driven by playwright (the system
browser; no ``playwright install``), every request held to loopback.

The ``loopback_page`` fixture (conftest.py) gives a fresh page behind a :class:`LoopbackGate`: a
request to any host but 127.0.0.1 (or ``LAB_HOST``, which this browser alone resolves to
127.0.0.1) is aborted before it is sent and listed in ``gate.left``; console errors and failed
loopback requests are listed too; ``gate.screenshot(name)`` saves a PNG under the artifacts
folder (``$PUSHLAB_TEST_ARTIFACTS``/test name, else the test's ``tmp_path``/artifacts) and
prints its path. Without chromium the tests are skipped, except in CI (``CI=true``), where that
fails them: ``.ci/run`` installs it.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import pytest

LOOPBACK = "127.0.0.1"
#: A lab machine's name, resolved to 127.0.0.1 by this browser alone: pages that behave differently
#: off localhost are opened under it too (Swagger UI shows its online validator badge, an image from
#: the validator.swagger.io site, only there; FastAPI's BaseLayout has none, and the test keeps it so).
LAB_HOST = "lab-pc.test"
#: Schemes that never reach a network (inline data, in-page objects).
_LOCAL_SCHEMES = frozenset({"data", "blob", "about"})
#: Software GL for pages that draw (Rerun's web viewer); DNS off for every host but loopback, so
#: not even the browser's own background requests can leave the machine.
CHROMIUM_ARGS = [
    "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
    f"--host-resolver-rules=MAP {LAB_HOST} {LOOPBACK}, MAP * ~NOTFOUND, EXCLUDE {LOOPBACK}", "--no-proxy-server",
]


def require_chromium() -> str:
    """The system chromium's path; skips the test without one (fails it under ``CI=true``)."""
    path = shutil.which("chromium")
    if path is None:
        reason = "Debian's chromium is not installed (apt-get install chromium; .ci/run does)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and {reason}")
        pytest.skip(reason)
    return path


@dataclass
class LoopbackGate:
    """What a page asked for past loopback (aborted), its console errors and its failed requests."""

    page: object
    artifacts: Path
    left: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    answered: list[str] = field(default_factory=list)
    answers: dict[str, tuple[str, str]] = field(default_factory=dict)  # host -> (content type, body)

    @staticmethod
    def is_loopback(url: str) -> bool:
        parts = urlsplit(url)
        return parts.scheme in _LOCAL_SCHEMES or parts.hostname in (LOOPBACK, LAB_HOST)

    def answer(self, host: str, content_type: str, body: str = "") -> None:
        """Fulfil every request to ``host`` here, in the browser, with ``body`` (nothing is sent)."""
        self.answers[host] = (content_type, body)

    def route(self, route) -> None:
        url = route.request.url
        if self.is_loopback(url):
            route.continue_()
        elif (answer := self.answers.get(urlsplit(url).hostname or "")) is not None:
            self.answered.append(url)
            route.fulfill(status=200, content_type=answer[0], body=answer[1],
                          headers={"Access-Control-Allow-Origin": "*"})
        else:
            self.left.append(url)
            route.abort("blockedbyclient")

    def on_websocket(self, ws) -> None:
        if not self.is_loopback(ws.url):
            self.left.append(ws.url)

    def on_console(self, msg) -> None:
        if msg.type == "error":
            self.console_errors.append(msg.text)

    def on_failed(self, request) -> None:
        if self.is_loopback(request.url):
            self.failed.append(f"{request.url}: {request.failure}")

    def screenshot(self, name: str) -> Path:
        self.artifacts.mkdir(parents=True, exist_ok=True)
        path = self.artifacts / f"{name}.png"
        self.page.screenshot(path=str(path), full_page=False)
        print(f"screenshot: {path}")
        return path


