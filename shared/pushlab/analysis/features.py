"""Features of an episode for the paper's classifications (gait, push level, ZMP region).

Only what the robot senses and estimates is read: the per-tick arrays of a dataset row (encoder
angles and velocities, the ZMP from the ankle force/torque sensors, the estimated COM, COM
velocity and capture point, pelvis accelerometer and gyro: ``dataset.schema`` fills them from
the log's sensor and estimate columns, never from ground truth) and, for the push and region
tasks, what it was commanded (``gait``, ``speed``). Labels and the true push parameters are never
read; the push instant is detected from the estimated COM velocity. The per-tick ZMP region is
the label's source (ground truth) and no feature reads it.

- gait: per classified joint (hip pitch, knee, ankle pitch, both legs) mean, range, std and peak
  velocity over the walking part (first to last single-support tick), plus COM height.
- push / region: the push tick ``t0`` is the largest one-tick forward gain of the estimated COM
  velocity before any fall (pushes come from behind, as in the paper);
  over ``[t0, t0 + POST_PUSH_S]`` per joint range, mean, peak deviation from the unpushed gait
  (the same joint one gait cycle earlier), peak velocity and settling time; the impact's COM
  velocity change, ZMP excursion from its reference, accelerometer and gyro peaks,
  capture-point margin, COM velocity jump and drop; commanded gait and speed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pushlab.config import GAIT_NAMES, GAITS
from pushlab.robot import CLASSIFIED_JOINTS
from pushlab.vocabulary import Support

TASKS: tuple[str, ...] = ("gait", "push", "region")
#: The dataset column each task predicts.
TASK_LABEL: dict[str, str] = {"gait": "gait", "push": "push_level", "region": "region"}
MIN_TICKS = 20
POST_PUSH_S = 1.5
#: The window after the push over which the region label is counted.
REGION_WINDOW_S = 1.0
SETTLE_THRESHOLD_RAD = 0.05
DETECT_AFTER_S = 0.5
FALL_DROP_M = 0.02
IMPACT_TICKS = 6  # the COM velocity change of the impact is measured over this many ticks
RAW_POINTS = 64  # samples per joint of the raw-trajectory reference
#: One gait cycle (two steps); the same for every gait of ``pushlab.config``.
CYCLE_S = 2.0 * GAITS["normal"].step_period

_VEC = {
    "zmp": ("zmp_x", "zmp_y"),
    "zmp_ref": ("zmp_ref_x", "zmp_ref_y"),
    "com": ("com_x", "com_y", "com_z"),
    "com_vel": ("com_vel_x", "com_vel_y", "com_vel_z"),
    "cp": ("capture_point_x", "capture_point_y"),
    "accel": ("accel_x", "accel_y", "accel_z"),
    "gyro": ("gyro_x", "gyro_y", "gyro_z"),
}
SENSED_FLOAT_COLUMNS: tuple[str, ...] = (
    "t",
    *CLASSIFIED_JOINTS,
    *(f"{j}_vel" for j in CLASSIFIED_JOINTS),
    *(c for cols in _VEC.values() for c in cols),
)
SENSED_STR_COLUMNS: tuple[str, ...] = ("region_ticks", "support_ticks")
#: NaN (or JSON null) is how the log says "no value": the ZMP without contact, the ZMP
#: reference before the first command.
NAN_OK: frozenset[str] = frozenset({"zmp_x", "zmp_y", "zmp_ref_x", "zmp_ref_y"})


class EpisodeError(ValueError):
    """A posted or stored episode that cannot be turned into features (the reason is the text)."""


@dataclass
class Episode:
    """The sensed arrays of one episode (T ticks)."""

    t: np.ndarray
    q: np.ndarray  # (T, 6) CLASSIFIED_JOINTS
    qd: np.ndarray
    zmp: np.ndarray  # (T, 2), NaN without contact
    zmp_ref: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    cp: np.ndarray
    accel: np.ndarray
    gyro: np.ndarray
    region: np.ndarray  # (T,) str
    support: np.ndarray  # (T,) str
    gait: str | None = None
    speed: float | None = None


def _float_column(row: Mapping[str, Any], name: str, n: int | None) -> np.ndarray:
    """One per-tick number array of a row, checked (1-D, ``n`` ticks once known, finite)."""
    v = row.get(name)
    if v is None:
        raise EpisodeError(f"missing per-tick array {name!r}")
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise EpisodeError(f"{name!r} must be an array of numbers") from None
    if a.ndim != 1:
        raise EpisodeError(f"{name!r} must be a 1-D array")
    if n is None:
        if len(a) == 0:
            raise EpisodeError("empty episode (no ticks)")
        if len(a) < MIN_TICKS:
            raise EpisodeError(f"episode too short: {len(a)} ticks < {MIN_TICKS}")
    elif len(a) != n:
        raise EpisodeError(f"{name!r} has {len(a)} ticks, 't' has {n}")
    bad = ~np.isfinite(a)
    if name in NAN_OK:
        bad &= ~np.isnan(a)  # NaN (or null) means "no value" here; inf is still wrong
    if bad.any():
        raise EpisodeError(f"{name!r} holds NaN or inf at tick {int(np.argmax(bad))}")
    return a


def _str_column(row: Mapping[str, Any], name: str, n: int) -> np.ndarray:
    v = row.get(name)
    if v is None:
        raise EpisodeError(f"missing per-tick array {name!r}")
    if not isinstance(v, Sequence | np.ndarray) or isinstance(v, str) or len(v) != n:
        raise EpisodeError(f"{name!r} must be {n} strings")
    return np.asarray([str(s) for s in v], dtype=object)


def _command(row: Mapping[str, Any], need_command: bool) -> tuple[str | None, float | None]:
    """The commanded gait and speed (required, and checked, when ``need_command``)."""
    gait, speed = row.get("gait"), row.get("speed")
    if need_command:
        if gait not in GAITS:
            raise EpisodeError(f"'gait' (the commanded gait) must be one of {list(GAIT_NAMES)}")
        try:
            speed = float(speed)
        except (TypeError, ValueError):
            raise EpisodeError("'speed' (the commanded speed, m/s) must be a number") from None
        if not np.isfinite(speed):
            raise EpisodeError("'speed' must be finite")
    return (gait if isinstance(gait, str) else None), (float(speed) if speed is not None else None)


def parse_episode(row: Mapping[str, Any], need_command: bool = False) -> Episode:
    """Validate a row's sensed arrays (present, equal lengths, finite) into an :class:`Episode`."""
    if not isinstance(row, Mapping):
        raise EpisodeError("an episode must be an object of per-tick arrays")
    cols: dict[str, np.ndarray] = {}
    n = None
    for name in SENSED_FLOAT_COLUMNS:
        cols[name] = _float_column(row, name, n)
        n = len(cols[name])
    if np.any(np.diff(cols["t"]) <= 0):
        raise EpisodeError("'t' must increase strictly")
    strs = {name: _str_column(row, name, n) for name in SENSED_STR_COLUMNS}
    gait, speed = _command(row, need_command)
    stack = lambda names: np.stack([cols[c] for c in names], axis=1)  # noqa: E731
    return Episode(
        t=cols["t"],
        q=stack(CLASSIFIED_JOINTS),
        qd=stack([f"{j}_vel" for j in CLASSIFIED_JOINTS]),
        **{k: stack(v) for k, v in _VEC.items()},
        region=strs["region_ticks"],
        support=strs["support_ticks"],
        gait=gait,
        speed=speed,
    )


# ---------------------------------------------------------------- gait features
GAIT_FEATURES: tuple[str, ...] = (
    *(f"{j}_{s}" for j in CLASSIFIED_JOINTS for s in ("mean", "range", "std", "peak_vel")),
    "com_z_mean",
    "com_z_range",
    "zmp_y_range",
    "accel_z_std",
)


def walking_window(ep: Episode) -> slice:
    """First to last single-support tick (the whole episode if it never lifts a foot)."""
    single = np.flatnonzero(ep.support != Support.DOUBLE)
    if len(single) < MIN_TICKS:
        return slice(0, len(ep.t))
    return slice(int(single[0]), int(single[-1]) + 1)


def gait_features(ep: Episode) -> np.ndarray:
    w = walking_window(ep)
    q, qd = ep.q[w], ep.qd[w]
    per_joint = np.stack(
        [q.mean(0), np.percentile(q, 95, 0) - np.percentile(q, 5, 0), q.std(0), np.abs(qd).max(0)], axis=1
    ).ravel()
    zy = ep.zmp[w, 1]
    zy = zy[np.isfinite(zy)]
    extra = [
        ep.com[w, 2].mean(),
        np.ptp(ep.com[w, 2]),
        float(np.ptp(zy)) if len(zy) else 0.0,
        ep.accel[w, 2].std(),
    ]
    return np.concatenate([per_joint, extra])


# ---------------------------------------------------------------- push features
_PUSH_JOINT_STATS = ("range", "mean", "peak_dev", "peak_vel", "settle_s")
PUSH_FEATURES: tuple[str, ...] = (
    *(f"{j}_{s}" for j in CLASSIFIED_JOINTS for s in _PUSH_JOINT_STATS),
    "zmp_excursion",
    "impact_dv",
    "accel_peak",
    "accel_peak_dev",
    "gyro_peak",
    "cp_margin",
    "com_vel_jump",
    "com_z_drop",
    "logged_after_push_s",
    "push_time_detected",
    "speed",
    *(f"gait_{g}" for g in GAIT_NAMES),
)


def _lag(ep: Episode) -> int:
    dt = float(np.median(np.diff(ep.t)))
    return max(1, int(round(CYCLE_S / dt)))


def _delayed(a: np.ndarray, lag: int) -> np.ndarray:
    """``a`` one cycle earlier (the first cycle compares with the first tick)."""
    out = np.empty_like(a)
    out[lag:] = a[:-lag] if lag < len(a) else a[:0]
    out[: min(lag, len(a))] = a[0]
    return out


def detect_push(ep: Episode) -> int:
    """Tick of the push: the largest one-tick forward gain of the sensed COM velocity (a ball
    from behind changes it within a few ms; heel strikes slow it down), searched after
    ``DETECT_AFTER_S`` and before the COM has sunk ``FALL_DROP_M`` below its early-walk height
    (a fall's own velocity changes come later than the push that caused it)."""
    n = len(ep.t)
    gain = np.zeros(n)
    gain[1:] = np.diff(ep.com_vel[:, 0])
    idx = np.arange(n)
    ok = ep.t >= ep.t[0] + DETECT_AFTER_S
    early = ok & (ep.t < ep.t[0] + 2.0)
    z_ref = float(np.median(ep.com[early, 2] if early.any() else ep.com[:, 2]))
    sunk = np.flatnonzero(ok & (ep.com[:, 2] < z_ref - FALL_DROP_M))
    if len(sunk):
        ok &= idx < sunk[0]
    if not ok.any():
        ok[:] = True
    return max(0, int(np.argmax(np.where(ok, gain, -np.inf))) - 1)


def _nanmax(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(a.max()) if len(a) else 0.0


def push_features(ep: Episode) -> np.ndarray:
    lag = _lag(ep)
    k0 = detect_push(ep)
    dt = float(np.median(np.diff(ep.t)))
    k1 = min(len(ep.t), k0 + max(2, int(round(POST_PUSH_S / dt))))
    w = slice(k0, k1)
    q, qd = ep.q[w], ep.qd[w]
    dev = np.abs(q - _delayed(ep.q, lag)[w])
    settle = np.zeros(q.shape[1])
    for j in range(q.shape[1]):
        over = np.flatnonzero(dev[:, j] > SETTLE_THRESHOLD_RAD)
        settle[j] = (over[-1] + 1) * dt if len(over) else 0.0
    per_joint = np.stack(
        [np.ptp(q, 0), q.mean(0), dev.max(0), np.abs(qd).max(0), settle], axis=1
    ).ravel()
    zerr = np.linalg.norm(ep.zmp[w] - ep.zmp_ref[w], axis=1)
    acc_dev = np.linalg.norm(ep.accel[w, :2] - _delayed(ep.accel[:, :2], lag)[w], axis=1)
    vel_jump = np.linalg.norm(ep.com_vel[w, :2] - _delayed(ep.com_vel[:, :2], lag)[w], axis=1)
    z_before = _delayed(ep.com[:, 2], lag)[w]
    gait_onehot = [1.0 if ep.gait == g else 0.0 for g in GAIT_NAMES]
    kb, ka = max(0, k0 - 1), min(len(ep.t) - 1, k0 + IMPACT_TICKS)
    extra = [
        _nanmax(zerr),
        float(np.linalg.norm(ep.com_vel[ka, :2] - ep.com_vel[kb, :2])),
        float(np.linalg.norm(ep.accel[w, :2], axis=1).max()),
        float(acc_dev.max()),
        float(np.linalg.norm(ep.gyro[w], axis=1).max()),
        _nanmax(np.linalg.norm(ep.cp[w] - ep.zmp_ref[w], axis=1)),
        float(vel_jump.max()),
        float(np.max(z_before - ep.com[w, 2])),
        min(float(ep.t[-1] - ep.t[k0]), POST_PUSH_S),  # short when the episode ended in a fall
        float(ep.t[k0]),
        float(ep.speed or 0.0),
        *gait_onehot,
    ]
    return np.concatenate([per_joint, extra])


# ---------------------------------------------------------------- raw trajectories (the paper)
def raw_trajectory(ep: Episode, points: int = RAW_POINTS) -> np.ndarray:
    """The six classified joint angles over the whole episode, resampled to ``points`` each."""
    s = np.linspace(ep.t[0], ep.t[-1], points)
    return np.concatenate([np.interp(s, ep.t, ep.q[:, j]) for j in range(ep.q.shape[1])])


# ---------------------------------------------------------------- tasks
def feature_names(task: str) -> tuple[str, ...]:
    check_task(task)
    return GAIT_FEATURES if task == "gait" else PUSH_FEATURES


def check_task(task: str) -> str:
    if task not in TASKS:
        raise EpisodeError(f"unknown task {task!r}; one of {list(TASKS)}")
    return task


def episode_features(task: str, row: Mapping[str, Any]) -> np.ndarray:
    """The full feature vector (``feature_names(task)`` order) of one row."""
    check_task(task)
    ep = parse_episode(row, need_command=task != "gait")
    return gait_features(ep) if task == "gait" else push_features(ep)


def feature_matrix(task: str, rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    return np.stack([episode_features(task, r) for r in rows])


def raw_matrix(rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    return np.stack([raw_trajectory(parse_episode(r)) for r in rows])


def labels(task: str, rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    col = TASK_LABEL[check_task(task)]
    return np.asarray([str(r[col]) for r in rows], dtype=object)


# ---------------------------------------------------------------- ranking (the paper's selection)
RANKINGS: tuple[str, ...] = ("anova", "mutual_info")


def rank_features(X: np.ndarray, y: np.ndarray, method: str = "anova", seed: int = 0) -> np.ndarray:
    """Score of each feature for separating the classes (ANOVA F or mutual information).

    Constant features score 0; NaN scores (a feature constant within every class) count as 0.
    """
    import warnings

    from sklearn.feature_selection import f_classif, mutual_info_classif

    if method == "anova":
        with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # constant features: scored 0 below
            scores, _ = f_classif(X, y)
    elif method == "mutual_info":
        scores = mutual_info_classif(X, y, random_state=seed)
    else:
        raise ValueError(f"unknown ranking {method!r}; one of {RANKINGS}")
    scores = np.nan_to_num(np.asarray(scores, dtype=float), nan=0.0, posinf=1e12)
    scores[np.ptp(X, axis=0) == 0] = 0.0
    return scores


def select_top(scores: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` best features, best first (ties in feature order)."""
    order = np.argsort(-scores, kind="stable")
    return order[: max(1, min(k, len(order)))]
