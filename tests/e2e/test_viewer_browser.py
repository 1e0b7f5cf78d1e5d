"""A recording in Rerun's web viewer, in a real browser, on a machine with no internet.

``pushlab walk --record`` writes a short episode (2 steps, one push); ``pushlab view FILE --web``
serves it on 127.0.0.1; headless chromium (software GL, every request held to loopback: see
browser.py) opens the URL it prints. The viewer's page asks for two optional things elsewhere, the
Inter web font (fonts.googleapis.com) and the examples of its welcome screen (app.rerun.io): the
gate answers both in the browser with empty documents, so nothing is sent and nothing fails.

The viewer draws everything (panels and text too) into one WebGL canvas: the page has no text or
accessibility tree to read. So the test looks at the pixels: the recording is drawn when the
colours only its entities have (the push arrow's magenta, the COM trail's green, the measured ZMP's
red) appear on screen. Measured as a control: the loading screen has none of them, and neither has
the same viewer showing another recording (one point and one text line) after 150 s; the
reference ZMP's blue is no use, the viewer's own selection highlight has it. The screenshot's
standard deviation tells a blank page (about 7) from a drawn one (about 24 with that control
recording, 44 with this one).
"""

from __future__ import annotations

import contextlib
import io
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import numpy as np
import pytest

from pushlab.recorder.styles import COLORS
from tests.e2e.browser import LOOPBACK

pytestmark = pytest.mark.timeout(300)
#: Seconds the viewer may take to load its wasm, fetch the recording and draw it (30-40 s on 2
#: idle cores with software GL; several times that on a loaded machine).
DRAW_S = 200.0
POLL_S = 2.0
#: Hosts the viewer's page asks, and what the gate answers them with (in the browser).
ANSWERS = {"fonts.googleapis.com": ("text/css", ""), "app.rerun.io": ("application/json", "[]")}
#: Colours only the recording's entities have, and how many pixels of each make "drawn".
ENTITY_COLORS = {"push arrow": COLORS["push"], "COM trail": COLORS["com"], "ZMP measured": COLORS["zmp"]}
MIN_PIXELS = 30
COLOR_TOLERANCE = 40  # sum of absolute RGB differences (anti-aliasing, shading)
#: Console errors that are not about the recording: none are known today (add narrowly if needed).
HARMLESS_ERRORS: tuple[str, ...] = ()


def _pushlab(*argv: str) -> list[str]:
    return [sys.executable, "-m", "pushlab.cli", *argv]


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """``pushlab walk --steps 2 --push low@1.6 --record FILE`` (its ``main``, in this process)."""
    from pushlab.cli import main

    path = tmp_path_factory.mktemp("rec") / "walk.rrd"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["walk", "--steps", "2", "--push", "low@1.6", "--record", str(path)])
    assert code == 0 and f"recorded {path}" in out.getvalue(), out.getvalue()
    return path


def _lines(proc: subprocess.Popen) -> queue.SimpleQueue:
    q: queue.SimpleQueue = queue.SimpleQueue()

    def drain() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            q.put(line)

    threading.Thread(target=drain, daemon=True).start()
    return q


def _listening(port: int) -> bool:
    try:
        with socket.create_connection((LOOPBACK, port), timeout=1.0):
            return True
    except OSError:
        return False


@pytest.fixture(scope="module")
def viewer(recording) -> Iterator[dict]:
    """``pushlab view FILE --web --port 0``: the URL it prints and the ports in it (stopped with SIGTERM)."""
    proc = subprocess.Popen(_pushlab("view", str(recording), "--web", "--port", "0"), stdout=subprocess.PIPE,
                            text=True)
    try:
        line = _lines(proc).get(timeout=120)
        url = line.rsplit(" ", 1)[-1].strip()
        parts = urlsplit(url)
        [grpc] = parse_qs(parts.query)["url"]
        ports = [parts.port, urlsplit(grpc).port]
        yield {"url": url, "grpc": grpc, "ports": ports}
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _entity_pixels(rgb: np.ndarray) -> dict[str, int]:
    return {name: int((np.abs(rgb - np.array(c, dtype=np.int16)).sum(axis=2) < COLOR_TOLERANCE).sum())
            for name, c in ENTITY_COLORS.items()}


def test_view_web_serves_on_loopback_only(viewer):
    assert viewer["url"].startswith(f"http://{LOOPBACK}:") and viewer["grpc"] == (
        f"rerun+http://{LOOPBACK}:{viewer['ports'][1]}/proxy")
    assert all(_listening(p) for p in viewer["ports"])
    out = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, timeout=10).stdout
    for port in viewer["ports"]:
        binds = {row.split()[3].rsplit(":", 1)[0] for row in out.splitlines() if row.split()[3].endswith(f":{port}")}
        assert binds == {LOOPBACK}, (port, binds)


def test_the_web_viewer_draws_the_recording(viewer, loopback_page):
    gate, page = loopback_page, loopback_page.page
    for host, (content_type, body) in ANSWERS.items():
        gate.answer(host, content_type, body)
    t0 = time.monotonic()
    page.goto(viewer["url"])
    seen: dict[str, int] = {}
    while time.monotonic() - t0 < DRAW_S:
        rgb = _pixels(page.screenshot())
        seen = _entity_pixels(rgb)
        if min(seen.values()) >= MIN_PIXELS:
            break
        time.sleep(POLL_S)
    drawn_s = time.monotonic() - t0
    time.sleep(POLL_S)  # one more frame settled, then the artifact
    shot = gate.screenshot("viewer_walk_recording")
    rgb = _pixels(shot.read_bytes())
    print(f"viewer drew the recording after {drawn_s:.0f} s; entity colour pixels {seen}; "
          f"screenshot std {rgb.std():.1f}")
    assert min(seen.values()) >= MIN_PIXELS, f"not drawn within {DRAW_S:.0f} s: {seen}"
    assert rgb.std() > 15.0  # not a blank or one-colour page
    assert gate.left == [], f"requests past loopback: {gate.left}"
    assert {urlsplit(u).hostname for u in gate.answered} <= set(ANSWERS), gate.answered
    assert gate.failed == [], gate.failed
    errors = [e for e in gate.console_errors if not any(h in e for h in HARMLESS_ERRORS)]
    assert errors == [], errors
