"""Training jobs: one at a time, each in a spawned worker process that dies with the service, in
a bounded queue; each job's state is a small JSON file (``<models>/.jobs/<id>.json``, replaced
atomically), so a restarted service still answers for the jobs it knew.

This module imports no web framework: a spawned worker imports it to find :func:`train_job`.
"""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import tempfile
import threading
import uuid
from collections.abc import Callable
from datetime import UTC, datetime
from multiprocessing import get_context
from pathlib import Path
from typing import Any

JOBS_DIR = ".jobs"
JOB_ID = re.compile(r"^[0-9a-f]{12}$")
#: Seconds a stopping service gives a worker after SIGTERM before SIGKILL.
STOP_GRACE_S = 2.0
#: How often a worker checks that the service that started it is still its parent.
WATCHDOG_S = 0.5
PENDING = ("queued", "running")
STOPPED = "the service stopped before the job finished"


class QueueFull(RuntimeError):
    """As many jobs are waiting as the queue holds (the service answers 429)."""


def _die_with_parent(parent: int) -> None:
    """Exit when ``parent`` goes: PR_SET_PDEATHSIG on Linux, and a watchdog thread everywhere."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            threading.Event().wait(WATCHDOG_S)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="parent-watchdog").start()


def train_job(task: str, dataset: str, models: str, test_dataset: str | None, ranking: str) -> dict[str, Any]:
    """Train one model into the store (in the worker); returns the model's description."""
    from pushlab.analysis.training import train
    from pushlab.classifier.figures import record_figures

    model, _ = train(task, dataset, models, test_dataset, ranking, figures=record_figures)
    return model.info()


def _worker(parent: int, conn, target: Callable[..., dict], args: tuple) -> None:
    _die_with_parent(parent)
    try:
        conn.send(("done", target(*args)["id"]))
    except BaseException as exc:  # noqa: BLE001 - the job's failure is its state, reported to the service
        conn.send(("failed", repr(exc)[:2000]))
    finally:
        conn.close()


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _read_job(path: Path) -> dict | None:
    """A stored job's state, or None when the file is not one (the folder is untrusted too)."""
    try:
        if path.is_symlink() or path.stat().st_size > 65536:
            return None
        job = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return None
    ok = isinstance(job, dict) and job.get("job_id") == path.stem and isinstance(job.get("status"), str)
    return job if ok else None


class TrainingJobs:
    """The jobs of one service, by id. ``on_done(job)`` runs (on the runner thread) after a job
    succeeds; at most ``max_queued`` jobs wait behind the running one."""

    def __init__(self, models: Path, max_queued: int = 2, on_done: Callable[[dict], None] | None = None):
        self.models = Path(models)
        self.dir = self.models / JOBS_DIR
        self.max_queued = max_queued
        self.on_done = on_done
        self.target: Callable[..., dict] = train_job  # a module-level function (the worker is spawned)
        self.jobs: dict[str, dict] = {}
        self._queue: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._proc = None
        self._runner: threading.Thread | None = None
        self._restore()

    def _restore(self) -> None:
        """Jobs of earlier runs; those that were pending died with that run."""
        if not self.dir.is_dir() or self.dir.is_symlink():
            return
        for p in sorted(self.dir.glob("*.json")):
            job = _read_job(p) if JOB_ID.match(p.stem) else None
            if job is None:
                continue
            if job["status"] in PENDING:
                job.update(status="failed", error=STOPPED, finished=_now())
                self._write(job)
            self.jobs[job["job_id"]] = job

    def _write(self, job: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".tmp-")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(job, f)
            os.replace(tmp, self.dir / f"{job['job_id']}.json")
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def _update(self, job: dict, **changes: Any) -> None:
        with self._lock:
            job.update(changes)
            self._write(job)

    def get(self, job_id: str) -> dict | None:
        return self.jobs.get(job_id) if isinstance(job_id, str) and JOB_ID.match(job_id) else None

    def pending(self) -> int:
        return sum(1 for j in self.jobs.values() if j["status"] in PENDING)

    def submit(self, task: str, dataset: str, test_dataset: str | None, ranking: str, promote: bool = False) -> dict:
        """Queue a job; its state dict (``status`` queued). Raises :class:`QueueFull`."""
        with self._lock:
            if self.pending() > self.max_queued:
                raise QueueFull(f"{self.pending()} training jobs are pending (at most {self.max_queued + 1})")
            job_id = uuid.uuid4().hex[:12]
            job = {"job_id": job_id, "status": "queued", "task": task, "created": _now(), "model_id": None,
                   "promote": bool(promote)}
            self.jobs[job_id] = job
            self._write(job)
        self._queue.put((job, (task, dataset, str(self.models), test_dataset, ranking)))
        if self._runner is None:
            self._runner = threading.Thread(target=self._run, daemon=True, name="training-jobs")
            self._runner.start()
        return job

    def _run(self) -> None:
        while not self._stopping.is_set():
            item = self._queue.get()
            if item is None or self._stopping.is_set():
                return
            job, args = item
            status, value = self._run_one(job, args)
            if status == "done":
                self._update(job, status="done", model_id=value, finished=_now())
                if self.on_done is not None:
                    self.on_done(job)
            else:
                self._update(job, status="failed", error=STOPPED if self._stopping.is_set() else value,
                             finished=_now())

    def _run_one(self, job: dict, args: tuple) -> tuple[str, str]:
        ctx = get_context("spawn")
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_worker, args=(os.getpid(), send, self.target, args), daemon=True,
                           name="training-job")
        self._proc = proc
        proc.start()
        send.close()
        self._update(job, status="running", started=_now(), worker_pid=proc.pid)
        try:
            return recv.recv()
        except EOFError:
            proc.join()
            return "failed", f"the training worker exited with code {proc.exitcode}"
        finally:
            proc.join()
            recv.close()
            self._proc = None

    def shutdown(self) -> None:
        """Stop the worker (SIGTERM, then SIGKILL after a grace) and fail what was pending."""
        self._stopping.set()
        self._queue.put(None)
        proc = self._proc
        if proc is not None and proc.is_alive():
            proc.terminate()
            proc.join(STOP_GRACE_S)
            if proc.is_alive():
                proc.kill()
                proc.join()
        for job in list(self.jobs.values()):
            if job["status"] in PENDING:
                self._update(job, status="failed", error=STOPPED, finished=_now())
