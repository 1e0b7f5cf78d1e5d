"""The dataset row: one episode, its per-tick arrays as list columns, its labels as scalars.

The same dict shape is what ``POST /v1/classify`` accepts as an episode (only the sensed arrays
and the commanded ``gait`` / ``speed`` are read there; labels may be absent).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from pushlab.robot import CLASSIFIED_JOINTS, joint_index

SCHEMA_VERSION = 1

#: Float per-tick columns: name -> (log key, column index or None for 1-D arrays). Every one is
#: what the robot knows: the encoders, the IMU, the controller's estimate (COM, its velocity, the
#: capture point, the ZMP from the ankle F/T sensors) and its own ZMP reference; never the
#: simulator's ground truth (the log's unprefixed ``q``, ``com``, ``zmp``, ...).
FLOAT_TICK_COLUMNS: dict[str, tuple[str, int | None]] = {"t": ("t", None)}
for _j in CLASSIFIED_JOINTS:
    FLOAT_TICK_COLUMNS[_j] = ("enc_q", joint_index(_j))
for _j in CLASSIFIED_JOINTS:
    FLOAT_TICK_COLUMNS[f"{_j}_vel"] = ("enc_qd", joint_index(_j))
for _name, _key, _axes in (
    ("zmp", "est_zmp", "xy"),
    ("zmp_ref", "zmp_ref", "xy"),
    ("com", "est_com", "xyz"),
    ("com_vel", "est_com_vel", "xyz"),
    ("capture_point", "est_capture_point", "xy"),
    ("accel", "accel", "xyz"),
    ("gyro", "gyro", "xyz"),
):
    for _i, _a in enumerate(_axes):
        FLOAT_TICK_COLUMNS[f"{_name}_{_a}"] = (_key, _i)

#: String per-tick columns: name -> log key.
STR_TICK_COLUMNS: dict[str, str] = {
    "region_ticks": "region",
    "support_ticks": "support",
    "strategy_ticks": "strategy",
}
TICK_COLUMNS: tuple[str, ...] = (*FLOAT_TICK_COLUMNS, *STR_TICK_COLUMNS)
#: Per-tick float columns that may hold NaN (the ZMP without contact, the reference before the
#: first command); JSON carries them as null.
NAN_OK_COLUMNS: frozenset[str] = frozenset({"zmp_x", "zmp_y", "zmp_ref_x", "zmp_ref_y"})

#: Scalar columns: conditions (inputs) and labels / outcomes (never used as features).
CONDITION_COLUMNS: tuple[str, ...] = (
    "trial", "seed", "kind", "gait", "speed", "steps", "control_hz", "config"
)
LABEL_COLUMNS: tuple[str, ...] = (
    "push_level",
    "region",
    "impulse",
    "push_time",
    "phase",
    "direction",
    "strategy",
    "strategy_need",
    "ball_speed",
    "recovered",
    "fallen",
)
#: What a classifier may read for the push / region tasks besides the tick arrays.
COMMANDED_COLUMNS: tuple[str, ...] = ("gait", "speed")


def tick_columns_from_log(log: dict[str, np.ndarray]) -> dict[str, Any]:
    """The per-tick columns of a row, from an episode log (``EpisodeResult.log``).

    The ticks the controller estimated: the last row of a log, which no command answered, has
    no estimate and is left out."""
    n = int(np.sum(np.all(np.isfinite(np.asarray(log["est_com"], dtype=float)), axis=1)))
    out: dict[str, Any] = {}
    for name, (key, idx) in FLOAT_TICK_COLUMNS.items():
        a = np.asarray(log[key], dtype=float)[:n]
        out[name] = a if idx is None else a[:, idx]
    for name, key in STR_TICK_COLUMNS.items():
        out[name] = [str(s) for s in log[key][:n]] if key in log else [""] * n
    return out


def row_to_jsonable(row: dict[str, Any]) -> dict[str, Any]:
    """A row as plain JSON types (NaN of the ZMP as ``null``), e.g. for an HTTP request."""
    out: dict[str, Any] = {}
    for k, v in row.items():
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if k in NAN_OK_COLUMNS:
            v = [None if (x is None or x != x) else float(x) for x in v]
        elif isinstance(v, list):
            v = [x for x in v]
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out


def config_json(cfg_dict: dict[str, Any]) -> str:
    return json.dumps(cfg_dict, sort_keys=True)
