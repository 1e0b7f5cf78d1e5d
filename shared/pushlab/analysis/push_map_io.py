"""A push map's files: ``map.json`` (the one object), ``cells.parquet`` (its cells as flat columns)
and ``map.png`` (``push_map_plot``), each written atomically (a temporary file, then ``os.replace``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pushlab.analysis.dataset.store import atomic_write_bytes, atomic_write_json
from pushlab.analysis.push_map import ANALYTIC_KEYS

MAP_JSON, CELLS_PARQUET, MAP_PNG = "map.json", "cells.parquet", "map.png"
#: The scalar fields of a cell, copied to columns as they are.
SCALAR_COLUMNS: tuple[str, ...] = (
    "direction_deg", "relative_direction", "phase_s", "support", "stance_leg", "phase_fraction",
    "max_dv_mps", "max_impulse_ns", "froude", "success_rate", "capture_point_offset_m",
)


def edge_column(kind: str, factor: float) -> str:
    """The column of one edge push: ``edge_dv_x1.1`` (m/s) or ``edge_recovered_x1.1``."""
    return f"edge_{kind}_x{factor:g}"


def cell_rows(result: dict) -> list[dict]:
    """The cells as flat rows: the scalars, the analytic bounds, one dv and one outcome per edge push."""
    rows = []
    factors = result["settings"]["edge_factors"]
    for c in result["cells"]:
        row = {k: c[k] for k in SCALAR_COLUMNS}
        row.update({f"analytic_{k}_mps": c["analytic"][k] for k in ANALYTIC_KEYS})
        tried = {e["factor"]: e for e in c["success"]}
        for f in factors:
            e = tried.get(f)
            row[edge_column("dv", f)] = e["dv_mps"] if e else math.nan
            row[edge_column("recovered", f)] = e["recovered"] if e else None
        rows.append(row)
    return rows


def cell_table(result: dict) -> pa.Table:
    return pa.Table.from_pylist(cell_rows(result))


def _parquet_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def write_map(result: dict, out_dir: str | Path, compare: dict | None = None) -> dict[str, Path]:
    """Write the map's three files to ``out_dir`` (``compare``: another map drawn over it)."""
    from pushlab.analysis.push_map_plot import draw_map

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / MAP_JSON, "parquet": out / CELLS_PARQUET, "png": out / MAP_PNG}
    atomic_write_json(paths["json"], result)
    atomic_write_bytes(paths["parquet"], _parquet_bytes(cell_table(result)))
    atomic_write_bytes(paths["png"], draw_map(result, compare))
    return paths


def load_map(path: str | Path) -> dict:
    """A saved map: its ``map.json``, or a folder holding one (ValueError if it is not a map)."""
    path = Path(path)
    path = path / MAP_JSON if path.is_dir() else path
    try:
        result = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    missing = [k for k in ("gait", "cells", "min_by_direction", "z_com_m", "settings") if k not in result]
    if missing:
        raise ValueError(f"{path}: a push map needs {', '.join(missing)}")
    return result


__all__ = ["CELLS_PARQUET", "MAP_JSON", "MAP_PNG", "cell_rows", "cell_table", "load_map", "write_map"]
