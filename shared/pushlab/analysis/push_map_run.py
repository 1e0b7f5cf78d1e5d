"""Running a push map's cells: a local process pool, a Dask cluster or a ``CellRunner`` (e.g.
against a controller service over Zenoh, ``pushlab.map_remote``), with a progress bar.

The cells are independent (each its own bisection), so they are spread one per task; the
results come back in any order and ``push_map.assemble`` sorts them.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Protocol

from pushlab.analysis.push_map import CellTask, MapSettings, assemble, measure_cell, plan_map
from pushlab.config import every_core

#: ``map.json``'s ``controller`` when the cells ran in-process (``boundary.trial``).
BUILT_IN = "built-in"


class CellRunner(Protocol):
    """Measures cells somewhere else, each with its own trial function (``measure_cell(task, trial)``)."""

    controller: str  # what the map measured, for ``map.json`` (e.g. the controller service's endpoint)
    ran_on: str  # where the cells ran, for ``map.json``

    def __call__(self, tasks: list[CellTask]) -> Iterable[dict]:
        """Every task's ``measure_cell`` result, in any order."""
        ...


class Progress:
    """Cells done of all: tqdm when installed, else one rewritten stderr line; silent unless
    stderr is a terminal (or ``enabled`` says otherwise)."""

    def __init__(self, total: int, label: str = "map cells", enabled: bool | None = None):
        self.total, self.done, self.label = total, 0, label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._bar = None
        if self.enabled:
            try:
                from tqdm import tqdm
            except ModuleNotFoundError:
                tqdm = None
            if tqdm is not None:
                self._bar = tqdm(total=total, desc=label, unit="cell", file=sys.stderr)

    def update(self) -> None:
        self.done += 1
        if self._bar is not None:
            self._bar.update(1)
        elif self.enabled:
            print(f"\r{self.label}: {self.done}/{self.total}", end="" if self.done < self.total else "\n",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _local(tasks: list[CellTask], workers: int) -> Iterator[dict]:
    if workers <= 1:
        yield from map(measure_cell, tasks)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for fut in as_completed([pool.submit(measure_cell, t) for t in tasks]):
            yield fut.result()


def _dask(tasks: list[CellTask], address: str) -> Iterator[dict]:
    from dask.distributed import Client
    from dask.distributed import as_completed as dask_completed

    with Client(address, timeout="30s") as client:
        futures = client.map(measure_cell, tasks, pure=False)
        for fut in dask_completed(futures):
            yield fut.result()


def run_cells(tasks: list[CellTask], workers: int | None = None, scheduler: str | None = None,
              on_done: Callable[[], None] | None = None, runner: CellRunner | None = None) -> list[dict]:
    """Every task's ``measure_cell`` result: by ``runner`` if given, on the Dask scheduler at
    ``scheduler`` if given, else in a pool of ``workers`` processes (default ``config.every_core()``; 1
    runs them in this process)."""
    if runner is not None:
        results: Iterable[dict] = runner(tasks)
    elif scheduler:
        results = _dask(tasks, scheduler)
    else:
        results = _local(tasks, workers or every_core())
    out = []
    for r in results:
        out.append(r)
        if on_done is not None:
            on_done()
    return out


def push_map(settings: MapSettings, workers: int | None = None, scheduler: str | None = None,
             progress: bool | None = None, runner: CellRunner | None = None,
             edge_of: dict | None = None) -> dict:
    """Measure a map (``push_map.assemble``'s object, with its wall time, where it ran and which
    controller it measured: ``BUILT_IN``, or ``runner.controller``). ``edge_of``: another map
    whose cells' impulses the edge pushes are factors of (``push_map.plan_map``)."""
    start = time.perf_counter()
    plan = plan_map(settings, edge_of)
    bar = Progress(len(plan.tasks), enabled=progress)
    try:
        measured = run_cells(plan.tasks, workers, scheduler, bar.update, runner)
    finally:
        bar.close()
    result = assemble(plan, measured)
    result["wall_time_s"] = time.perf_counter() - start
    if runner is not None:
        result["controller"], result["ran_on"] = runner.controller, runner.ran_on
    else:
        result["controller"] = BUILT_IN
        result["ran_on"] = f"dask {scheduler}" if scheduler else f"{workers or every_core()} local processes"
    return result


__all__ = ["BUILT_IN", "CellRunner", "Progress", "push_map", "run_cells"]
