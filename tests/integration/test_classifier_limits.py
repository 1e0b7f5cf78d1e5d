"""The classifier's connection limits on a real server (``pushlab serve classifier`` on
loopback): a connection cap (503 past it), idle connections closed (new ones and keep-alive
ones), a request that trickles in (slowloris) cut off, and a client that hangs up mid-request
counted in ``/metrics`` as ``client_closed``, not as a 500."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

import httpx
import pytest

from pushlab.analysis.model_store import ModelStore
from pushlab.transport.zenoh_config import free_port
from tests.helpers.waiting import wait_until
from tests.unit.test_classifier_model import make_model

LIMIT = 4
REQUEST_TIMEOUT_S = 2.0


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    root = tmp_path_factory.mktemp("limits")
    store = ModelStore(root / "models")
    store.save(make_model())
    store.promote(store.load(make_model().id))
    port = free_port()
    env = os.environ | {"PUSHLAB_CLASSIFIER_LIMIT_CONCURRENCY": str(LIMIT),
                        "PUSHLAB_CLASSIFIER_TIMEOUT_KEEP_ALIVE": "1",
                        "PUSHLAB_CLASSIFIER_TIMEOUT_REQUEST": str(REQUEST_TIMEOUT_S)}
    proc = subprocess.Popen([sys.executable, "-m", "pushlab.cli", "serve", "classifier", "--port", str(port),
                             "--models", str(store.root), "--no-zenoh"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"

    def up() -> bool:
        assert proc.poll() is None, proc.stderr.read().decode()
        try:
            return httpx.get(url + "/livez", timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    try:
        assert wait_until(up, 60), "classifier did not start"
        yield port
    finally:
        proc.terminate()
        proc.wait(20)


def _get(port: int, path: str) -> httpx.Response:
    return httpx.get(f"http://127.0.0.1:{port}{path}", timeout=10)


def test_a_hang_up_is_counted_as_such(server):
    with socket.create_connection(("127.0.0.1", server)) as s:
        s.sendall(b"POST /v1/classify HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 1000\r\n\r\n{\"task\": \"gait\", ")
    line = 'pushlab_classifier_http_requests_total{method="POST",route="/v1/classify",status="client_closed"} 1.0'
    assert wait_until(lambda: line in _get(server, "/metrics").text), _get(server, "/metrics").text
    text = _get(server, "/metrics").text
    assert 'status="500"' not in text
    assert 'pushlab_classifier_requests_total{status="client_closed"} 1.0' in text


def test_the_connection_cap_answers_503(server):
    idle = [socket.create_connection(("127.0.0.1", server)) for _ in range(LIMIT + 2)]
    try:
        assert wait_until(lambda: _get(server, "/livez").status_code == 503)
    finally:
        for s in idle:
            s.close()
    assert wait_until(lambda: _get(server, "/livez").status_code == 200)


def test_an_idle_keep_alive_connection_is_closed(server):
    with socket.create_connection(("127.0.0.1", server)) as s:
        s.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n\r\n")
        s.settimeout(30)
        got = b""
        while b"\r\n\r\n" not in got or not got.endswith(b"}"):
            got += s.recv(4096)
        assert got.startswith(b"HTTP/1.1 200")
        assert s.recv(4096) == b""  # the server closed the idle connection (keep-alive 1 s)


def _closed_within(s: socket.socket, seconds: float) -> bool:
    """Whether the server closes ``s`` (recv gives b"") within ``seconds``; what it sent before is ignored."""
    s.settimeout(seconds)
    try:
        while s.recv(4096):
            pass
        return True
    except TimeoutError:
        return False


def test_a_new_connection_that_sends_nothing_is_closed(server):
    with socket.create_connection(("127.0.0.1", server)) as s:
        assert _closed_within(s, 15)


def test_a_request_trickling_in_is_cut_off(server):
    """One header byte every 0.25 s keeps a connection busy for ever without a request timeout."""
    with socket.create_connection(("127.0.0.1", server)) as s:
        t0 = time.monotonic()
        s.sendall(b"GET /livez HTTP/1.1\r\nHost: x\r\n")
        closed = False
        for byte in b"X-Slow: " + b"a" * 200:
            try:
                s.sendall(bytes([byte]))
            except OSError:  # the server closed it
                closed = True
                break
            time.sleep(0.25)
        elapsed = time.monotonic() - t0
        assert closed or _closed_within(s, 5), "a slowloris request was never cut off"
        assert elapsed < REQUEST_TIMEOUT_S + 10  # cut off near the timeout, not after all 208 bytes (52 s)


def test_a_body_trickling_in_is_cut_off(server):
    with socket.create_connection(("127.0.0.1", server)) as s:
        s.sendall(b"POST /v1/classify HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 100\r\n\r\n{")
        assert _closed_within(s, REQUEST_TIMEOUT_S + 10)
    assert _get(server, "/livez").status_code == 200  # and the server serves on
