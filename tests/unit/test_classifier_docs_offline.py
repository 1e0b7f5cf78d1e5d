"""The classifier's API pages name no host: ``/docs`` and ``/redoc`` load Swagger UI and ReDoc from
the service itself (tests/e2e/test_docs_browser.py opens them in a real browser)."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from pushlab.classifier.api import create_app
from pushlab.classifier.settings import Settings

#: src= / href= / url: values in the pages (the OpenAPI URL and every script, style and icon).
_REFS = re.compile(r"""(?:src|href|spec-url)\s*=\s*["']([^"']+)["']|url\s*:\s*["']([^"']+)["']""")


@pytest.fixture
def client(tmp_path):
    with TestClient(create_app(Settings(models=tmp_path, zenoh=False))) as c:
        yield c


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_the_pages_load_everything_from_the_service(client, page):
    r = client.get(page)
    assert r.status_code == 200
    refs = [a or b for a, b in _REFS.findall(r.text)]
    assert any(ref.endswith(".js") for ref in refs), refs
    for ref in refs:
        assert ref.startswith("/"), f"{page} loads {ref} from elsewhere"
        assert client.get(ref).status_code == 200, ref
