"""Run the trials of a dataset: in-process, on a local process pool, or on a dask cluster.

Workers only run episodes and return rows; the parent writes every file, so the output is the
same whichever runner produced it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from pushlab.dataset import store
from pushlab.dataset.conditions import KINDS, Trial, TrialSpace, draw_trials
from pushlab.dataset.episode_row import run_trial


def run_trial_dict(trial: dict[str, Any]) -> dict[str, Any]:
    """Picklable entry point for pools: a trial dict in, a row dict out."""
    return run_trial(Trial.from_dict(trial))


def _local(trials: list[dict], workers: int) -> Iterator[dict]:
    if workers <= 1:
        for t in trials:
            yield run_trial_dict(t)
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_trial_dict, t) for t in trials]
        for f in as_completed(futures):
            yield f.result()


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
    if old is not None and (old.get("kind"), old.get("seed")) != (kind, seed):
        raise ValueError(
            f"{out} holds a {old.get('kind')!r} dataset of seed {old.get('seed')}; "
            f"refusing to mix in kind {kind!r} seed {seed}"
        )
    space = space or TrialSpace()
    planned = draw_trials(kind, seed, trials, space)
    done = store.done_trials(out)
    todo = [t.to_dict() for t in planned if t.index not in done]
    manifest: dict[str, Any] = {
        "kind": kind,
        "seed": seed,
        "trials": max(trials, int((old or {}).get("trials", 0))),
        "space": _space_dict(space),
        "status": "running",
    }
    store.write_manifest(out, manifest)
    t0 = time.perf_counter()
    rows = _dask(todo, dask_scheduler) if dask_scheduler else _local(todo, workers)
    for row in _progress(rows, len(todo), kind, progress):
        store.write_row(out, row)
        if on_row is not None:
            on_row(row)
    elapsed = time.perf_counter() - t0
    rows_all = store.read_rows(out) if store.done_trials(out) else []
    manifest.update(
        status="complete",
        written=len(todo),
        skipped=len(planned) - len(todo),
        rows=len(rows_all),
        elapsed_s=round(elapsed, 3),
        trials_per_s=round(len(todo) / elapsed, 3) if todo and elapsed > 0 else None,
        dataset_hash=store.dataset_hash(out),
        labels={c: store.label_counts(rows_all, c) for c in ("gait", "push_level", "region")},
        runner=f"dask:{dask_scheduler}" if dask_scheduler else f"local:{max(workers, 1)}",
    )
    store.write_manifest(out, manifest)
    return manifest


def _space_dict(space: TrialSpace) -> dict[str, Any]:
    from dataclasses import asdict

    return asdict(space)


def _progress(rows: Iterable[dict], total: int, kind: str, enabled: bool | None) -> Iterable[dict]:
    from tqdm import tqdm

    disable = None if enabled is None else not enabled  # None: only on a terminal
    return tqdm(rows, total=total, desc=f"{kind} trials", unit="ep", disable=disable)
