"""The classifier's REST service (FastAPI): the app, its lifespan and the server.

``create_app(Settings(...))`` builds the app from the routers of :mod:`pushlab.classifier.routes`;
the lifespan loads the model store and, unless ``settings.zenoh`` is off, serves the same
requests on ``pushlab/classifier/<task>``. :func:`serve` runs an app the way
``pushlab serve classifier`` does.
"""

from __future__ import annotations

import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager, nullcontext

from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError

from pushlab.analysis.model_store import ModelStore
from pushlab.classifier.docs import offline_app
from pushlab.classifier.jobs import TrainingJobs
from pushlab.classifier.limits import add_limits
from pushlab.classifier.metrics import ServiceMetrics
from pushlab.classifier.registry import ModelRegistry, after_training
from pushlab.classifier.responses import method_not_allowed, validation_error
from pushlab.classifier.routes import ROUTERS
from pushlab.classifier.settings import Settings

TITLE = "pushlab classifier"
API_VERSION = "1"


def _zenoh_config(settings: Settings):
    """The Zenoh session config (built before the server starts, so a bad one fails fast), or None."""
    opts = settings.zenoh_options()
    if opts is None:
        return None
    from pushlab.transport.zenoh_config import build_config

    return build_config(opts)


def _lifespan(zenoh_conf):
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        state = app.state
        state.metrics.models.set(state.registry.reload())
        if zenoh_conf is not None:
            from pushlab.classifier.zenoh_edge import queryables

            edge = queryables(zenoh_conf, state.registry, state.settings.max_body, state.settings.max_json_depth,
                              state.metrics)
        else:
            edge = nullcontext()
        with edge:
            yield
        state.jobs.shutdown()

    return lifespan


def create_app(settings: Settings | None = None) -> FastAPI:
    """The service for ``settings``; training jobs run one at a time in a spawned worker process."""
    settings = settings or Settings()
    registry = ModelRegistry(ModelStore(settings.models))
    metrics = ServiceMetrics.create()
    app = offline_app(title=TITLE, version=API_VERSION, lifespan=_lifespan(_zenoh_config(settings)))
    app.state.settings = settings
    app.state.registry = registry
    app.state.metrics = metrics
    app.state.jobs = TrainingJobs(settings.models, settings.max_queued_jobs,
                                  on_done=lambda job: metrics.models.set(after_training(registry, job)))
    add_limits(app, settings, metrics)
    app.add_exception_handler(RequestValidationError, validation_error)
    app.add_exception_handler(405, method_not_allowed)
    for router in ROUTERS:
        app.include_router(router)
    return app


def serve(settings: Settings, app: FastAPI | None = None) -> None:
    """Run ``app`` (default: ``create_app(settings)``) in one uvicorn worker until interrupted."""
    import uvicorn

    from pushlab.classifier.http_protocol import guarded_protocol

    app = app if app is not None else create_app(settings)
    print(f"classifier on http://{settings.host}:{settings.port} (models: {settings.models})", file=sys.stderr)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level="warning", access_log=False,
                http=guarded_protocol(settings.timeout_request),
                h11_max_incomplete_event_size=settings.max_header_bytes,
                limit_concurrency=settings.limit_concurrency, timeout_keep_alive=settings.timeout_keep_alive)
