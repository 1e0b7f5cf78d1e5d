"""A real classifier service on loopback for the tests that talk HTTP to it."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

from pushlab.transport.zenoh_config import free_port


@contextmanager
def running_classifier(models: Path, env: dict | None = None, start_timeout_s: float = 60.0) -> Iterator[str]:
    """``pushlab serve classifier`` on 127.0.0.1 (no Zenoh) until the block ends; yields its URL."""
    port = free_port()
    cmd = [sys.executable, "-m", "pushlab.cli", "serve", "classifier", "--host", "127.0.0.1", "--port", str(port),
           "--models", str(models), "--no-zenoh"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    try:
        t_end = time.monotonic() + start_timeout_s
        while True:
            assert proc.poll() is None, proc.stderr.read().decode()
            try:
                httpx.get(url + "/livez", timeout=1)
                break
            except httpx.HTTPError:
                assert time.monotonic() < t_end, "classifier did not start"
                time.sleep(0.2)
        yield url
    finally:
        proc.terminate()
        proc.wait(20)
