"""Training jobs: each runs :func:`train_job` in a worker process; the service polls their state.

This module imports no web framework: a spawned worker imports it to find :func:`train_job`.
"""

from __future__ import annotations

import asyncio
import uuid
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from datetime import UTC, datetime
from multiprocessing import get_context
from pathlib import Path
from typing import Any


def train_job(task: str, dataset: str, models: str, test_dataset: str | None, ranking: str) -> dict[str, Any]:
    """Entry point of a training job in a worker process (returns the model's description)."""
    from pushlab.analysis.training import train
    from pushlab.classifier.figures import record_figures

    model, _ = train(task, dataset, models, test_dataset, ranking, figures=record_figures)
    return model.info()


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class TrainingJobs:
    """The jobs of one service, by id; ``on_done`` runs (on the event loop) after a job succeeds."""

    def __init__(self, models: Path, executor: Executor | None = None, on_done: Callable[[], None] | None = None):
        self.models = models
        self.executor = executor  # default: one spawned worker process, started on the first job
        self.on_done = on_done
        self.jobs: dict[str, dict] = {}

    def pool(self) -> Executor:
        if self.executor is None:
            self.executor = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
        return self.executor

    def get(self, job_id: str) -> dict | None:
        return self.jobs.get(job_id)

    def submit(self, task: str, dataset: str, test_dataset: str | None, ranking: str) -> dict:
        """Start a job on the running loop; its state dict (``status`` running)."""
        job_id = uuid.uuid4().hex[:12]
        job = {"job_id": job_id, "status": "running", "task": task, "created": _now(), "model_id": None}
        self.jobs[job_id] = job
        loop = asyncio.get_running_loop()
        fut = loop.run_in_executor(self.pool(), train_job, task, dataset, str(self.models), test_dataset, ranking)
        fut.add_done_callback(lambda f: self._finish(job, f))
        return job

    def _finish(self, job: dict, f: asyncio.Future) -> None:
        if f.cancelled():
            job.update(status="cancelled")
        elif f.exception() is not None:
            job.update(status="failed", error=repr(f.exception()))
        else:
            job.update(status="done", model_id=f.result()["id"])
            if self.on_done is not None:
                self.on_done()
        job["finished"] = _now()

    def shutdown(self) -> None:
        if self.executor is not None:
            self.executor.shutdown(wait=False, cancel_futures=True)
