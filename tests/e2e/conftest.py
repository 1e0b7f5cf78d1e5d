"""Fixtures of the browser tests (tests/e2e/browser.py says what they give)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.e2e.browser import CHROMIUM_ARGS, LoopbackGate, require_chromium


@pytest.fixture(scope="session")
def chromium_browser():
    """A headless system chromium under playwright, for the whole session."""
    executable = require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, headless=True, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture
def loopback_page(chromium_browser, tmp_path, request):
    """A fresh 1280x900 page in its own context, gated to loopback (see the module docstring)."""
    root = os.environ.get("PUSHLAB_TEST_ARTIFACTS")
    artifacts = Path(root) / request.node.name if root else tmp_path / "artifacts"
    context = chromium_browser.new_context(viewport={"width": 1280, "height": 900}, service_workers="block")
    page = context.new_page()
    gate = LoopbackGate(page, artifacts)
    context.route("**/*", gate.route)
    page.on("websocket", gate.on_websocket)
    page.on("console", gate.on_console)
    page.on("requestfailed", gate.on_failed)
    yield gate
    context.close()
