"""Reading a recording back (``rerun.chunk.RrdReader``): rows per entity, for tests and the bench."""

from __future__ import annotations

from collections import Counter
from pathlib import Path


def entity_rows(path: str | Path, static: bool = False) -> dict[str, int]:
    """Rows per entity path (without the leading ``/``); temporal rows only unless ``static``."""
    from rerun.chunk import RrdReader

    rows: Counter[str] = Counter()
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if chunk.is_static != static:
            continue
        rows[str(chunk.entity_path).lstrip("/")] += chunk.num_rows
    return dict(rows)


def timelines(path: str | Path) -> set[str]:
    """Every timeline name used by a temporal chunk of the recording."""
    from rerun.chunk import RrdReader

    names: set[str] = set()
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if not chunk.is_static:
            names.update(chunk.timeline_names)
    return names


def column(path: str | Path, entity: str, component: str) -> list:
    """Every temporal value of one component column of an entity (e.g. ``TextLog:text``), in file order."""
    from rerun.chunk import RrdReader

    out: list = []
    want = "/" + entity.lstrip("/")
    for chunk in RrdReader(str(path)).stream().to_chunks():
        if str(chunk.entity_path) != want or chunk.is_static:
            continue
        rb = chunk.to_record_batch()
        if component in rb.schema.names:
            out.extend(rb.column(component).to_pylist())
    return out
