"""The classifier's API pages in a real browser on a machine with no internet: ``pushlab serve
classifier`` on loopback, ``/docs`` and ``/redoc`` opened in headless chromium with every request
past 127.0.0.1 aborted (tests/e2e/browser.py); Swagger UI and ReDoc must still draw the API."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.e2e.browser import LAB_HOST, LOOPBACK
from tests.helpers.classifier_server import running_classifier

pytestmark = pytest.mark.timeout(180)
#: Milliseconds the browser may take to fetch and draw a page (Swagger UI is a 1.5 MB script).
DRAW_MS = 60_000


@pytest.fixture(scope="module")
def classifier_url(tmp_path_factory) -> Iterator[str]:
    with running_classifier(tmp_path_factory.mktemp("models")) as url:
        yield url


def _assert_stayed_home(gate) -> None:
    assert gate.left == [], f"requests past loopback: {gate.left}"
    assert gate.failed == [], gate.failed
    assert gate.console_errors == [], gate.console_errors


@pytest.mark.parametrize("host", [LOOPBACK, LAB_HOST])
def test_swagger_ui_draws_the_api_offline(classifier_url, loopback_page, host):
    page = loopback_page.page
    page.goto(classifier_url.replace(LOOPBACK, host) + "/docs")
    page.wait_for_selector(".opblock-summary-path", timeout=DRAW_MS)
    paths = page.locator(".opblock-summary-path").all_inner_texts()
    loopback_page.screenshot(f"classifier_docs_{host}")
    assert "/v1/classify" in [p.strip() for p in paths], paths
    assert "pushlab classifier" in page.locator(".info .title").inner_text()
    _assert_stayed_home(loopback_page)


def test_redoc_draws_the_api_offline(classifier_url, loopback_page):
    page = loopback_page.page
    page.goto(classifier_url + "/redoc")
    page.wait_for_selector("h1:has-text('pushlab classifier')", timeout=DRAW_MS)
    page.get_by_text("/v1/classify").first.wait_for(state="attached", timeout=DRAW_MS)
    loopback_page.screenshot("classifier_redoc")
    _assert_stayed_home(loopback_page)


def test_the_gate_catches_a_page_that_reaches_out(loopback_page):
    """The check above is not vacuous: a page that loads a script from elsewhere is caught (the
    request is aborted in the browser, so nothing is sent)."""
    loopback_page.page.set_content('<script src="https://cdn.example.invalid/swagger-ui-bundle.js"></script>')
    assert loopback_page.left == ["https://cdn.example.invalid/swagger-ui-bundle.js"]
