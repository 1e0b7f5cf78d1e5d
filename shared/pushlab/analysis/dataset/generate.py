"""Run the trials of a dataset: in-process, on a local process pool, or on a dask cluster.

Workers only run episodes and return rows; the parent writes every file, so the output is the
same whichever runner produced it. The manifest says ``running`` while it runs, then
``complete`` or ``failed`` (with the error; SIGTERM and SIGINT included).

Local workers die with the parent: an interrupted or failed run terminates them, and each
worker watches its parent (``PR_SET_PDEATHSIG`` on Linux, and a thread that polls the parent
pid everywhere; ``dataset.worker``), so a SIGKILLed ``dataset generate`` leaves no episode running.
"""

from __future__ import annotations

import itertools
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from pushlab.analysis.dataset import store
from pushlab.analysis.dataset.conditions import KINDS, Trial, TrialSpace, draw_trials
from pushlab.analysis.dataset.episode_row import run_trial
from pushlab.analysis.dataset.worker import die_with_parent
from pushlab.analysis.features import PUSH_DETECTOR


def run_trial_dict(trial: dict[str, Any]) -> dict[str, Any]:
    """Picklable entry point for pools: a trial dict in, a row dict out."""
    return run_trial(Trial.from_dict(trial))


#: The label columns the manifest counts.
LABELS_COUNTED: tuple[str, ...] = ("gait", "push_level", "region", "strategy_need")
#: How long a terminated worker gets before it is killed (s).
TERMINATE_GRACE_S = 2.0


class Interrupted(SystemExit):
    """SIGTERM during a run: exits with 128 + the signal number, like the default action."""

    def __init__(self, signum: int):
        super().__init__(128 + signum)
        self.signum = signum

    def __str__(self) -> str:
        return f"interrupted by {signal.Signals(self.signum).name}"


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's workers now (running episodes are lost) and let the pool go."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + TERMINATE_GRACE_S
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(1.0)


#: Trials handed to the pool ahead of the results, per worker: enough to keep every worker busy,
#: few enough that the parent does not spend a core queueing a whole sweep (100,000 futures
#: submitted at once kept it at half a core).
QUEUED_PER_WORKER = 4


def _bounded(pool: ProcessPoolExecutor, trials: list[dict], ahead: int) -> Iterator[dict]:
    """The rows of ``trials`` as they finish, with at most ``ahead`` of them queued or running."""
    todo = iter(trials)
    pending = {pool.submit(run_trial_dict, t) for t in itertools.islice(todo, ahead)}
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for _ in done:  # refill first: the workers go on while the rows are written
            nxt = next(todo, None)
            if nxt is not None:
                pending.add(pool.submit(run_trial_dict, nxt))
        for f in done:
            yield f.result()


def _local(trials: list[dict], workers: int) -> Iterator[dict]:
    if workers <= 1:
        for t in trials:
            yield run_trial_dict(t)
        return
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=die_with_parent, initargs=(os.getpid(),)
    )
    finished = False
    try:
        yield from _bounded(pool, trials, QUEUED_PER_WORKER * workers)
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:  # an error, an interrupt, or the consumer gave up: no worker outlives the run
            _stop_pool(pool)


@contextmanager
def _sigterm_raises() -> Iterator[None]:
    """Within the block SIGTERM raises :class:`Interrupted` (main thread only; SIGINT already
    raises KeyboardInterrupt), so the run can stop its workers and mark its manifest."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Interrupted(signum)

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _dask(trials: list[dict], address: str) -> Iterator[dict]:
    from distributed import Client
    from distributed import as_completed as dask_completed

    with Client(address, timeout="10s") as client:
        futures = client.map(run_trial_dict, trials, pure=False)
        for f in dask_completed(futures):
            yield f.result()


def generate(
    kind: str,
    out: Path,
    trials: int,
    seed: int = 0,
    workers: int = 1,
    dask_scheduler: str | None = None,
    space: TrialSpace | None = None,
    progress: bool | None = None,
    on_row: Callable[[dict], None] | None = None,
) -> dict[str, Any]:
    """Write ``trials`` episodes of ``kind`` under ``out`` (resuming); returns the manifest."""
    if kind not in KINDS:
        raise ValueError(f"unknown dataset kind {kind!r}; one of {KINDS}")
    out = Path(out)
    old = store.read_manifest(out)
    space = space or TrialSpace()
    _refuse_mixing(out, old, kind, seed, space)
    planned = draw_trials(kind, seed, trials, space)
    bad = _check_existing(out)
    done = store.done_trials(out)
    todo = [t.to_dict() for t in planned if t.index not in done]
    manifest = _start_manifest(out, old, kind, seed, trials, space, bad)
    store.write_manifest(out, manifest)
    t0 = time.perf_counter()
    written = 0
    rows = _dask(todo, dask_scheduler) if dask_scheduler else _local(todo, workers)
    try:
        with _sigterm_raises():
            for row in _progress(rows, len(todo), kind, progress):
                store.write_row(out, row)
                written += 1
                if on_row is not None:
                    on_row(row)
            rows.close()
    except BaseException as exc:
        rows.close()  # stops the workers
        manifest.update(status="failed", error=str(exc) or type(exc).__name__, written=written)
        store.write_manifest(out, manifest)
        raise
    _finish_manifest(manifest, out, time.perf_counter() - t0, len(todo), len(planned), workers, dask_scheduler)
    store.write_manifest(out, manifest)
    return manifest


def _start_manifest(out: Path, old: dict | None, kind: str, seed: int, trials: int,
                    space: TrialSpace, bad: list[int]) -> dict[str, Any]:
    """The manifest of a run that starts now (``running``); ``bad``: the trials found damaged."""
    manifest: dict[str, Any] = {
        "kind": kind,
        "seed": seed,
        "trials": max(trials, int((old or {}).get("trials", 0))),
        "space": _space_dict(space),
        "protocol": space.protocol,
        "status": "running",
        "core_sha256": core_fingerprint(),
        "push_detector": PUSH_DETECTOR,  # the region labels count from the push it detects
        "rerun": bad,  # trial files found damaged on resume, run again
        "ignored_files": store.foreign_files(out),
    }
    if old is not None and (
        old.get("core_sha256_mixed") or old.get("core_sha256") not in (None, manifest["core_sha256"])
    ):
        manifest["core_sha256_mixed"] = True  # resumed with other code: rows differ in origin
    return manifest


def _finish_manifest(manifest: dict[str, Any], out: Path, elapsed: float, n_todo: int, n_planned: int,
                     workers: int, dask_scheduler: str | None) -> None:
    """Mark ``manifest`` complete with the run's figures and the dataset's labels and hash."""
    rows_all = store.read_scalars(out, ("trial", *LABELS_COUNTED))
    manifest.update(
        status="complete",
        written=n_todo,
        skipped=n_planned - n_todo,
        rows=len(rows_all),
        elapsed_s=round(elapsed, 3),
        trials_per_s=round(n_todo / elapsed, 3) if n_todo and elapsed > 0 else None,
        dataset_hash=store.dataset_hash(out),
        labels={c: store.label_counts(rows_all, c) for c in LABELS_COUNTED},
        runner=f"dask:{dask_scheduler}" if dask_scheduler else f"local:{max(workers, 1)}",
    )


def _check_existing(out: Path) -> list[int]:
    """Read every trial file through; delete the damaged ones (and stale temporary files of an
    interrupted write) so they run again. Returns the damaged trials' indices."""
    bad = []
    for p in store.trial_files(out):
        if store.verify_trial(p) is not None:
            bad.append(int(store.TRIAL_FILE.fullmatch(p.name).group(1)))
            p.unlink()
    for p in (Path(out) / store.TRIALS_DIR).glob(".trial-*.parquet.*.tmp"):
        p.unlink(missing_ok=True)
    return bad


def _refuse_mixing(out: Path, old: dict | None, kind: str, seed: int, space: TrialSpace) -> None:
    """A resumed dataset keeps its kind, seed and sensor profile."""
    if old is None:
        return
    if (old.get("kind"), old.get("seed")) != (kind, seed):
        raise ValueError(
            f"{out} holds a {old.get('kind')!r} dataset of seed {old.get('seed')}; "
            f"refusing to mix in kind {kind!r} seed {seed}"
        )
    old_protocol = (old.get("space") or {}).get("protocol", "paper")
    if old_protocol != space.protocol:
        raise ValueError(f"{out} holds the {old_protocol!r} protocol; refusing to mix in {space.protocol!r}")
    if kind == "push" and old.get("push_detector") != PUSH_DETECTOR:
        raise ValueError(f"{out} was labelled from the push detector {old.get('push_detector') or 'before it'!r}; "
                         f"refusing to mix in rows labelled from {PUSH_DETECTOR!r} (generate into a new folder)")
    old_sensors = (old.get("space") or {}).get("sensors", space.sensors)
    if old_sensors != space.sensors:
        raise ValueError(f"{out} holds episodes of {old_sensors!r} sensors; refusing to mix in {str(space.sensors)!r}")


def core_fingerprint() -> str:
    """sha256 of the domain core's source (``shared/pushlab``: plant, controller, episode, robot
    model): datasets generated by different code carry different fingerprints."""
    import hashlib

    import pushlab.config

    root = Path(pushlab.config.__file__).parent  # shared/pushlab, the whole domain core
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.suffix in (".py", ".xml") and "__pycache__" not in p.parts:
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def _space_dict(space: TrialSpace) -> dict[str, Any]:
    from dataclasses import asdict

    return asdict(space)


def _progress(rows: Iterable[dict], total: int, kind: str, enabled: bool | None) -> Iterable[dict]:
    from tqdm import tqdm

    disable = None if enabled is None else not enabled  # None: only on a terminal
    return tqdm(rows, total=total, desc=f"{kind} trials", unit="ep", disable=disable)
