"""The classifier's REST service (FastAPI): classify, train jobs, model listing, health, metrics.

``create_app(Settings(...))`` builds the app; the lifespan loads the model store and, when
Zenoh options are given, serves the same requests on ``pushlab/classifier/<task>``.
"""

from __future__ import annotations

import asyncio
import time
import uuid
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import asynccontextmanager, nullcontext
from dataclasses import dataclass, field
from datetime import UTC, datetime
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Literal

from fastapi import FastAPI, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel

from pushlab.analysis.features import TASKS
from pushlab.analysis.model_store import ModelStore
from pushlab.classifier.classify import RequestError, classify
from pushlab.classifier.limits import DEFAULT_MAX_BODY, BodyLimit
from pushlab.classifier.registry import ModelNotFound, ModelRegistry
from pushlab.transport import codec

#: Requests with more episodes than this compute features off the event loop.
INLINE_EPISODES = 1


@dataclass
class Settings:
    models: Path = Path("models")
    max_body: int = DEFAULT_MAX_BODY
    zenoh_conf: Any = None  # a zenoh.Config, or None for REST only
    executor: Executor | None = None  # training jobs (default: one spawned worker process)


class TrainRequest(BaseModel):
    task: Literal["gait", "push", "region"]
    dataset: str
    test_dataset: str | None = None
    ranking: Literal["anova", "mutual_info"] = "anova"


_CLASSIFY_BODY = {
    "required": True,
    "content": {
        "application/json": {
            "schema": {
                "type": "object",
                "required": ["task"],
                "properties": {
                    "task": {"type": "string", "enum": list(TASKS)},
                    "model_id": {"type": "string"},
                    "features": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                    "episodes": {
                        "type": "array",
                        "items": {"type": "object", "description": "a dataset row: per-tick arrays"},
                    },
                },
            }
        }
    },
}


@dataclass
class _Metrics:
    registry: Any
    requests: Any
    latency: Any
    predictions: Any
    models: Any
    _children: dict = field(default_factory=dict)

    def request(self, status: str):
        """The request counter's child for a status (cached: ``labels()`` takes a lock)."""
        key = ("r", status)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.requests.labels(status)
        return c

    def predicted(self, task: str):
        key = ("p", task)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.predictions.labels(task)
        return c

    @classmethod
    def create(cls) -> _Metrics:
        from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

        reg = CollectorRegistry()
        return cls(
            registry=reg,
            requests=Counter("pushlab_classifier_requests", "classify requests", ["status"], registry=reg),
            latency=Histogram(
                "pushlab_classifier_latency_seconds", "classify handling time", registry=reg,
                buckets=(1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 0.1, 1.0),
            ),
            predictions=Counter("pushlab_classifier_predictions", "predictions made", ["task"], registry=reg),
            models=Gauge("pushlab_classifier_models", "models loaded", registry=reg),
        )


@dataclass
class _Jobs:
    executor: Executor | None
    jobs: dict[str, dict] = field(default_factory=dict)

    def pool(self) -> Executor:
        if self.executor is None:
            self.executor = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
        return self.executor


def _json(obj: Any, status: int = 200) -> Response:
    return Response(codec.dumps(obj), status_code=status, media_type="application/json")


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    registry = ModelRegistry(ModelStore(settings.models))
    metrics = _Metrics.create()
    jobs = _Jobs(settings.executor)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        metrics.models.set(registry.reload())
        if settings.zenoh_conf is not None:
            from pushlab.classifier.zenoh_edge import queryables

            ctx = queryables(settings.zenoh_conf, registry, settings.max_body)
        else:
            ctx = nullcontext()
        with ctx:
            yield
        if jobs.executor is not None:
            jobs.executor.shutdown(wait=False, cancel_futures=True)

    app = FastAPI(title="pushlab classifier", version="1", lifespan=lifespan)
    app.state.registry = registry
    app.add_middleware(BodyLimit, max_body=settings.max_body)

    @app.post("/v1/classify", openapi_extra={"requestBody": _CLASSIFY_BODY}, tags=["classify"])
    async def classify_endpoint(request: Request) -> Response:
        """Predict labels for feature vectors or raw episodes (nearest K-means centroid)."""
        t0 = time.perf_counter()
        status = "200"
        try:
            try:
                body = codec.loads(await request.body())
            except (ValueError, UnicodeDecodeError):
                raise RequestError(422, "the body is not valid JSON") from None
            eps = body.get("episodes") if isinstance(body, dict) else None
            if isinstance(eps, list) and len(eps) > INLINE_EPISODES:
                out = await run_in_threadpool(classify, body, registry)
            else:
                out = classify(body, registry)
            metrics.predicted(out["task"]).inc(len(out["predictions"]))
            return _json(out)
        except RequestError as exc:
            status = str(exc.status)
            return _json({"detail": exc.detail}, exc.status)
        except Exception:
            status = "500"
            raise
        finally:
            metrics.request(status).inc()
            metrics.latency.observe(time.perf_counter() - t0)

    @app.post("/v1/ping", tags=["health"])
    async def ping(request: Request) -> Response:
        """Baseline for benchmarks: reads and parses the same body as classify, does nothing."""
        try:
            codec.loads(await request.body())
        except (ValueError, UnicodeDecodeError):
            return _json({"detail": "the body is not valid JSON"}, 422)
        return _json({"ok": True})

    @app.post("/v1/models", status_code=202, tags=["models"])
    async def train_model(req: TrainRequest) -> JSONResponse:
        """Start a training job in a worker process; poll ``/v1/jobs/{job_id}``."""
        from pushlab.analysis.training import train_job

        for p in (req.dataset, req.test_dataset):
            if p is not None and not (Path(p) / "trials").is_dir():
                raise HTTPException(422, f"no dataset at {p!r} (expected a folder with trials/)")
        job_id = uuid.uuid4().hex[:12]
        job = {"job_id": job_id, "status": "running", "task": req.task, "created": _now(), "model_id": None}
        jobs.jobs[job_id] = job
        loop = asyncio.get_running_loop()
        fut = loop.run_in_executor(
            jobs.pool(), train_job, req.task, req.dataset, str(settings.models), req.test_dataset, req.ranking
        )

        def done(f: asyncio.Future) -> None:
            if f.cancelled():
                job.update(status="cancelled")
            elif f.exception() is not None:
                job.update(status="failed", error=repr(f.exception()))
            else:
                job.update(status="done", model_id=f.result()["id"])
                metrics.models.set(registry.reload())
            job["finished"] = _now()

        fut.add_done_callback(done)
        return JSONResponse(job | {"location": f"/v1/jobs/{job_id}"}, status_code=202)

    @app.get("/v1/jobs/{job_id}", tags=["models"])
    async def get_job(job_id: str) -> dict:
        if job_id not in jobs.jobs:
            raise HTTPException(404, f"unknown job {job_id!r}")
        return jobs.jobs[job_id]

    @app.get("/v1/models", tags=["models"])
    async def list_models() -> dict:
        return {
            "defaults": registry.defaults(),
            "models": [
                {"id": m.id, "task": m.task, "created": m.created, "dataset_hash": m.dataset_hash,
                 "accuracy": m.metrics.get("held_out", {}).get("accuracy")}
                for m in registry.models()
            ],
        }

    @app.get("/v1/models/{model_id}", tags=["models"])
    async def get_model(model_id: str) -> dict:
        try:
            return registry.by_id(model_id).info()
        except ModelNotFound:
            raise HTTPException(404, f"unknown model {model_id!r}") from None

    @app.get("/livez", tags=["health"])
    async def livez() -> dict:
        return {"status": "ok"}

    @app.get("/readyz", tags=["health"])
    async def readyz() -> Response:
        ok = registry.ready
        return _json({"ready": ok, "models": registry.defaults()}, 200 if ok else 503)

    @app.get("/metrics", tags=["health"])
    async def prom() -> Response:
        from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

        return Response(generate_latest(metrics.registry), media_type=CONTENT_TYPE_LATEST)

    return app


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")
