"""Running a push map's cells: a local process pool or a Dask cluster, with a progress bar.

The cells are independent (each its own bisection), so they are spread one per task; the
results come back in any order and ``push_map.assemble`` sorts them.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from pushlab.analysis.push_map import CellTask, MapSettings, assemble, measure_cell, plan_map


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
              on_done: Callable[[], None] | None = None) -> list[dict]:
    """Every task's ``measure_cell`` result: on the Dask scheduler at ``scheduler`` if given, else
    in a pool of ``workers`` processes (default ``os.cpu_count()``; 1 runs them in this process)."""
    results: Iterable[dict] = (_dask(tasks, scheduler) if scheduler
                               else _local(tasks, workers or os.cpu_count() or 1))
    out = []
    for r in results:
        out.append(r)
        if on_done is not None:
            on_done()
    return out


def push_map(settings: MapSettings, workers: int | None = None, scheduler: str | None = None,
             progress: bool | None = None) -> dict:
    """Measure a map (``push_map.assemble``'s object, with its wall time and where it ran)."""
    start = time.perf_counter()
    plan = plan_map(settings)
    bar = Progress(len(plan.tasks), enabled=progress)
    try:
        measured = run_cells(plan.tasks, workers, scheduler, bar.update)
    finally:
        bar.close()
    result = assemble(plan, measured)
    result["wall_time_s"] = time.perf_counter() - start
    result["ran_on"] = f"dask {scheduler}" if scheduler else f"{workers or os.cpu_count() or 1} local processes"
    return result


__all__ = ["Progress", "push_map", "run_cells"]
