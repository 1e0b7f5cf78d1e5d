"""Dataset files: one Parquet file per trial under ``DIR/trials/``, a manifest, CSV export.

Every file is written to a temporary name in the same folder and moved into place with
``os.replace``, so a killed sweep leaves only whole files; resuming still reads every trial file
through (:func:`verify_trial`) and runs a damaged one again. Only ``trial-NNNNNN.parquet`` files
are the dataset's own: anything else in ``trials/`` is ignored by every reader here and reported
(:func:`foreign_files`).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pushlab.analysis.dataset.schema import (
    FLOAT_TICK_COLUMNS,
    LABEL_COLUMNS,
    SCHEMA_VERSION,
    STR_TICK_COLUMNS,
)
from pushlab.robot import CLASSIFIED_JOINTS

#: The manifest's name starts with "_", so Parquet readers (pyarrow.dataset, pandas, polars, duckdb) skip
#: it and a dataset folder opens as it is; folders written before read their old "manifest.json".
MANIFEST = "_manifest.json"
LEGACY_MANIFEST = "manifest.json"
TRIALS_DIR = "trials"
#: The name of a trial file (six-digit trial index).
TRIAL_FILE = re.compile(r"trial-(\d{6})\.parquet")

_SCALARS: dict[str, pa.DataType] = {
    "trial": pa.int64(),
    "seed": pa.int64(),
    "kind": pa.string(),
    "gait": pa.string(),
    "speed": pa.float64(),
    "steps": pa.int64(),
    "control_hz": pa.int64(),
    "config": pa.string(),
    "push_level": pa.string(),
    "region": pa.string(),
    "impulse": pa.float64(),
    "push_time": pa.float64(),
    "phase": pa.float64(),
    "direction": pa.float64(),
    "strategy": pa.string(),
    "strategy_need": pa.string(),  # null in datasets written before it
    "ball_speed": pa.float64(),
    "recovered": pa.bool_(),
    "fallen": pa.bool_(),
    "n_ticks": pa.int64(),
}
ROW_SCHEMA = pa.schema(
    [pa.field(k, v) for k, v in _SCALARS.items()]
    + [pa.field(k, pa.list_(pa.float64())) for k in FLOAT_TICK_COLUMNS]
    + [pa.field(k, pa.list_(pa.string())) for k in STR_TICK_COLUMNS]
)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True) + "\n").encode())


def trial_path(root: Path, index: int) -> Path:
    return Path(root) / TRIALS_DIR / f"trial-{index:06d}.parquet"


def write_row(root: Path, row: dict[str, Any]) -> Path:
    """Write one episode row atomically; returns its path."""
    table = pa.Table.from_pylist([_arrow_ready(row)], schema=ROW_SCHEMA)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    path = trial_path(root, int(row["trial"]))
    atomic_write_bytes(path, sink.getvalue().to_pybytes())
    return path


def _arrow_ready(row: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k in ROW_SCHEMA.names:
        v = row.get(k)
        out[k] = v.tolist() if isinstance(v, np.ndarray) else v
    return out


def done_trials(root: Path) -> set[int]:
    """Indices of the trial files present (not checked: see :func:`verify_trial`)."""
    return {int(TRIAL_FILE.fullmatch(p.name).group(1)) for p in trial_files(root)}


def verify_trial(path: Path) -> str | None:
    """Why the trial file at ``path`` is not a whole row of this dataset (``None`` when it is):
    it is read through (every column, every page), and its trial index, tick counts and name agree."""
    m = TRIAL_FILE.fullmatch(Path(path).name)
    if m is None:
        return "not a trial file name"
    try:
        table = pq.read_table(path, schema=ROW_SCHEMA)
    except (OSError, ValueError, pa.ArrowException) as exc:
        return f"unreadable: {exc}"
    if table.num_rows != 1:
        return f"{table.num_rows} rows, not 1"
    row = table.to_pylist()[0]
    if row["trial"] != int(m.group(1)):
        return f"holds trial {row['trial']}"
    n = row["n_ticks"]
    if n is None or any(row[k] is None or len(row[k]) != n for k in (*FLOAT_TICK_COLUMNS, *STR_TICK_COLUMNS)):
        return "tick columns missing or of unequal length"
    return None


def foreign_files(root: Path) -> list[str]:
    """Files under ``trials/`` that are not this dataset's own (names relative to ``root``)."""
    d = Path(root) / TRIALS_DIR
    if not d.is_dir():
        return []
    return sorted(
        str(p.relative_to(root)) for p in d.iterdir()
        if not (p.is_file() and TRIAL_FILE.fullmatch(p.name)) and not p.name.startswith(".")
    )


def read_manifest(root: Path) -> dict[str, Any] | None:
    for name in (MANIFEST, LEGACY_MANIFEST):
        p = Path(root) / name
        if p.exists():
            return json.loads(p.read_text())
    return None


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    atomic_write_json(Path(root) / MANIFEST, {"schema": SCHEMA_VERSION, **manifest})


def trial_files(root: Path) -> list[Path]:
    """The dataset's own trial files, in trial order (other files are ignored)."""
    return sorted(p for p in (Path(root) / TRIALS_DIR).glob("trial-*.parquet") if TRIAL_FILE.fullmatch(p.name))


def dataset_hash(root: Path) -> str:
    """sha256 over the trial files' names and contents (what a model was trained on)."""
    h = hashlib.sha256()
    for p in trial_files(root):
        h.update(p.name.encode())
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


def read_table(root: Path) -> pa.Table:
    files = trial_files(root)
    if not files:
        raise FileNotFoundError(f"no trials under {root}/{TRIALS_DIR}")
    return pa.concat_tables([pq.read_table(p, schema=ROW_SCHEMA) for p in files])


def read_scalars(root: Path, columns: Iterable[str] = ("trial", "seed", "gait", "push_level", "region")) -> list[dict]:
    """Only the named scalar columns of every row (cheap: tick arrays are not read)."""
    cols = list(columns)
    files = trial_files(root)
    if not files:
        return []
    return pa.concat_tables([pq.read_table(p, columns=cols) for p in files]).to_pylist()


def read_rows(root: Path) -> list[dict[str, Any]]:
    """Every row as a dict; float tick columns as numpy arrays (NaN kept)."""
    rows = read_table(root).to_pylist()
    for r in rows:
        for k in FLOAT_TICK_COLUMNS:
            r[k] = np.asarray(r[k], dtype=float)
    return rows


#: The paper's CSV: one line per control tick, the joint angles and ZMP, and the class columns.
CSV_TICK_COLUMNS: tuple[str, ...] = ("t", *CLASSIFIED_JOINTS, "zmp_x", "zmp_y", "com_x", "com_y", "com_z")
CSV_CLASS_COLUMNS: tuple[str, ...] = ("gait", "push_level", "region")


def export_csv(root: Path, out: Path) -> int:
    """Write ``out`` in the paper's layout (trial, tick columns, zone, classes); returns lines."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["trial", *CSV_TICK_COLUMNS, "zone", *CSV_CLASS_COLUMNS])
            for row in _iter_rows(root):
                cols = [row[c] for c in CSV_TICK_COLUMNS]
                zone = row["region_ticks"]
                classes = [row.get(c) for c in CSV_CLASS_COLUMNS]
                for i in range(len(row["t"])):
                    w.writerow([row["trial"], *(_fmt(c[i]) for c in cols), zone[i], *classes])
                    n += 1
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return n


def _fmt(x: float | None) -> str:
    return "" if x is None or x != x else repr(float(x))


def _iter_rows(root: Path) -> Iterator[dict[str, Any]]:
    for p in trial_files(root):
        yield from pq.read_table(p, schema=ROW_SCHEMA).to_pylist()


def label_counts(rows: Iterable[dict[str, Any]], column: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        out[str(r.get(column))] = out.get(str(r.get(column)), 0) + 1
    return out


__all__ = [
    "LABEL_COLUMNS",
    "ROW_SCHEMA",
    "atomic_write_json",
    "dataset_hash",
    "done_trials",
    "export_csv",
    "foreign_files",
    "read_manifest",
    "read_rows",
    "verify_trial",
    "write_manifest",
    "write_row",
]
