"""The API pages served by the service itself: ``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) load
nothing from a CDN, so they work on a lab network without internet.

fastapi-offline ships the scripts and styles. ReDoc's bundle still fetches its footer logo from
Redocly's CDN (an upstream limitation), so ``/redoc`` loads that bundle with the logo's URL
replaced by an inline blank image. tests/e2e/test_docs_browser.py opens both pages in a browser
that aborts every request past 127.0.0.1.
"""

from __future__ import annotations

from functools import cache
from importlib.resources import files
from typing import Any

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_redoc_html
from fastapi.responses import HTMLResponse, Response
from fastapi_offline import FastAPIOffline

#: Where fastapi-offline mounts its files, and where ReDoc's bundle is served without the logo's URL.
STATIC_URL = "/static-offline-docs"
REDOC_JS_URL = "/docs-assets/redoc.standalone.js"
_REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"
_BLANK_IMAGE = "data:image/svg+xml,<svg xmlns='http://www.w3.org/2000/svg' width='1' height='1'/>"


@cache
def redoc_js() -> bytes:
    """fastapi-offline's ReDoc bundle with the footer logo inlined (read once)."""
    text = (files("fastapi_offline") / "static" / "redoc.standalone.js").read_text(encoding="utf-8")
    return text.replace(_REDOC_LOGO, _BLANK_IMAGE).encode()


def offline_app(**kwargs: Any) -> FastAPI:
    """``FastAPI(**kwargs)`` whose ``/docs`` and ``/redoc`` are served from the package's files."""
    app = FastAPIOffline(redoc_url=None, static_url=STATIC_URL, **kwargs)

    @app.get(REDOC_JS_URL, include_in_schema=False)
    async def redoc_script() -> Response:
        return Response(redoc_js(), media_type="text/javascript")

    @app.get("/redoc", include_in_schema=False)
    async def redoc_page(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_redoc_html(
            openapi_url=f"{root}{app.openapi_url}", title=f"{app.title} - ReDoc", redoc_js_url=f"{root}{REDOC_JS_URL}",
            redoc_favicon_url=f"{root}{STATIC_URL}/favicon.png", with_google_fonts=False,
        )

    return app
