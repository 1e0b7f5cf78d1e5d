"""Features of an episode for the classifications (gait, push level, ZMP region, strategy need).

Only what the robot senses and estimates is read: the per-tick arrays of a dataset row (encoder
angles and velocities, the ZMP from the ankle force/torque sensors, the estimated COM, COM
velocity and capture point, pelvis accelerometer and gyro: ``dataset.schema`` fills them from
the log's sensor and estimate columns, never from ground truth), the controller's own plan
(``support_ticks``, read only up to the end of a window) and, for the push, region and strategy
tasks, what it was commanded (``gait``, ``speed``). Labels and the true push parameters are never
read; the push instant is detected causally from the estimated COM and its velocity and the
measured ZMP. The per-tick ZMP
region and strategy are label sources (ground truth / the controller's outcome): no feature reads them.

- gait: a ``GAIT_WINDOW_S`` window starting anywhere in the walk (where: drawn from the row's
  ``seed``), per classified joint (hip pitch, knee, ankle pitch, both legs) mean, range, std and
  peak velocity, the stance posture (each joint kind over its own leg's planned single stance),
  ZMP sway and vertical-accelerometer spread. The commanded gait is not read, nor
  the estimated COM height (the commanded hip height read back: :func:`com_height` gives it to
  the reference that measures what it alone does).
- push (level): the push tick ``t0`` is detected causally from the horizontal COM acceleration
  that the measured ZMP does not explain (a disturbance observer on the linear inverted
  pendulum, against the walk's own a step and a cycle earlier; :func:`detect_push`); over
  ``[t0, t0 + POST_PUSH_S]`` per joint range, mean, peak deviation from the unpushed gait (the same
  joint one gait cycle earlier), peak velocity and settling time; the impact's COM velocity
  change and impulse per unit mass, ZMP excursion from its reference, accelerometer and gyro
  peaks, capture-point margin, COM velocity jump and drop; commanded gait and speed.
- region / strategy (predictive): nothing past ``t0 + EARLY_S``: joint angles at ``t0`` and their
  peak deviation and velocity in the window, the impact, COM velocity change, impulse, accelerometer and
  gyro peaks, capture point and ZMP against the reference at the window's end, the planned support
  at ``t0`` and how long it has lasted; commanded gait and speed. Their labels
  (``dataset.labels``) are counted from ``t0 + EARLY_S`` on: the features predict them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pushlab.analysis.options import RANKINGS, TASKS
from pushlab.config import GAIT_NAMES, GAITS
from pushlab.robot import CLASSIFIED_JOINTS, LEGS
from pushlab.vocabulary import Support

#: The dataset column each task predicts.
TASK_LABEL: dict[str, str] = {"gait": "gait", "push": "push_level", "region": "region", "strategy": "strategy_need"}
#: Tasks whose features end ``EARLY_S`` after the detected push (their labels come later).
EARLY_TASKS: frozenset[str] = frozenset({"region", "strategy"})
MIN_TICKS = 20
POST_PUSH_S = 1.5
#: The predictive tasks' features end this long after the detected push; their labels start there.
EARLY_S = 0.1
#: The region label counts the ZMP over ``[t0 + EARLY_S, t0 + REGION_WINDOW_S]``.
REGION_WINDOW_S = 1.0
GAIT_WINDOW_S = 2.0
#: A push: the unexplained horizontal acceleration (``unexplained_accel``) exceeds this, and the
#: walk's own at the same instant a step and a cycle earlier by as much (m/s^2). An unpushed walk
#: at 0.2-0.3 m/s stays under 4 outside its swing starts; the weakest ball (1.5 m/s, 45 deg) gives 10.
DETECT_RESIDUAL_MPS2 = 8.0
#: Which push detector this is: a push dataset's manifest records it, since its region labels
#: are counted from the detected push (``dataset.labels``); the older forward-gain rule had none.
PUSH_DETECTOR = "unexplained-accel-v1"
#: The walk's template is its largest value within this much of the same instant (s).
TEMPLATE_TOLERANCE_S = 0.06
#: The push's impulse is summed over this long after the detected tick (s; a ball acts for a few ms,
#: the estimate spreads it over about 30 ms).
IMPULSE_WINDOW_S = 0.06
GRAVITY = 9.81
MIN_COM_HEIGHT_M = 0.05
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
#: The stance-posture features' names start so (joint statistics pooled over the stance legs).
STANCE_PREFIX = "stance"
#: The classified joints of one leg without the side (hip_pitch, knee, ankle_pitch).
_LEG_JOINT_KINDS: tuple[str, ...] = tuple(j.split("_", 1)[1] for j in CLASSIFIED_JOINTS if j.startswith(f"{LEGS[0]}_"))
GAIT_FEATURES: tuple[str, ...] = (
    *(f"{j}_{s}" for j in CLASSIFIED_JOINTS for s in ("mean", "range", "std", "peak_vel")),
    *(f"{STANCE_PREFIX}_{k}_mean" for k in _LEG_JOINT_KINDS),
    "zmp_y_range",
    "accel_z_std",
)
#: The estimated COM height: the commanded hip height read back (alone it names the gait).
COM_HEIGHT_FEATURE = "com_z_mean"


def walking_window(ep: Episode) -> slice:
    """First to last single-support tick (the whole episode if it never lifts a foot)."""
    single = np.flatnonzero(ep.support != Support.DOUBLE)
    if len(single) < MIN_TICKS:
        return slice(0, len(ep.t))
    return slice(int(single[0]), int(single[-1]) + 1)


def gait_window(ep: Episode, where: float = 0.0) -> slice:
    """``GAIT_WINDOW_S`` of the walk starting ``where`` (0..1) of the way through the start times
    it allows (the whole walk when it is shorter)."""
    w = walking_window(ep)
    t0, t1 = ep.t[w.start], ep.t[w.stop - 1]
    start = t0 + min(max(where, 0.0), 1.0) * max(0.0, t1 - t0 - GAIT_WINDOW_S)
    a = int(np.searchsorted(ep.t, start))
    b = int(np.searchsorted(ep.t, start + GAIT_WINDOW_S, side="right"))
    return slice(a, max(min(b, w.stop), a + MIN_TICKS))


def window_start_fraction(row: Mapping[str, Any]) -> float:
    """Where the gait window of a row starts (0..1), drawn from its ``seed`` (0 without one)."""
    seed = row.get("seed")
    if seed is None or isinstance(seed, bool):
        return 0.0
    try:
        return float(np.random.default_rng([abs(int(seed)), 17]).uniform())
    except (TypeError, ValueError):
        return 0.0


def com_height(ep: Episode, where: float = 0.0) -> float:
    """Mean estimated COM height over the gait window (``COM_HEIGHT_FEATURE``)."""
    return float(ep.com[gait_window(ep, where), 2].mean())


def stance_means(ep: Episode, w: slice) -> list[float]:
    """Mean angle of each leg joint kind (hip pitch, knee, ankle pitch) over the ticks of ``w``
    where its own leg is the planned single stance, both legs pooled: the stance posture, which
    the swing (and so the walking speed) does not move. Without a single-support tick in ``w``,
    the first leg's mean over the window."""
    q, sup = ep.q[w], ep.support[w]
    col = {j: i for i, j in enumerate(CLASSIFIED_JOINTS)}
    out = []
    for kind in _LEG_JOINT_KINDS:
        pooled = np.concatenate([q[sup == leg, col[f"{leg}_{kind}"]] for leg in LEGS])
        out.append(float(pooled.mean()) if len(pooled) else float(q[:, col[f"{LEGS[0]}_{kind}"]].mean()))
    return out


def gait_features(ep: Episode, where: float = 0.0) -> np.ndarray:
    w = gait_window(ep, where)
    q, qd = ep.q[w], ep.qd[w]
    per_joint = np.stack(
        [q.mean(0), np.percentile(q, 95, 0) - np.percentile(q, 5, 0), q.std(0), np.abs(qd).max(0)], axis=1
    ).ravel()
    zy = ep.zmp[w, 1]
    zy = zy[np.isfinite(zy)]
    extra = [
        *stance_means(ep, w),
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
    "push_impulse",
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


def unexplained_accel(ep: Episode, lo: int = 0, hi: int | None = None) -> np.ndarray:
    """(hi - lo, 2) horizontal COM acceleration that the measured ZMP does not explain, ticks
    ``lo`` to ``hi`` (default all): the estimated COM acceleration minus the linear inverted
    pendulum's ``g / z (c - p)``. Without an external force it is near zero (the ground reaction
    through the ZMP moves the COM); a push shows as its force per unit mass, so its sum over the
    impact is the push's impulse per unit mass. Without a measured ZMP (no contact) the
    acceleration itself is unexplained; tick 0 has no acceleration."""
    hi = len(ep.t) if hi is None else min(hi, len(ep.t))
    lo = max(0, min(lo, hi))
    dt = float(np.median(np.diff(ep.t)))
    com = ep.com[lo:hi]
    p = ep.zmp[lo:hi].copy()
    none = ~np.isfinite(p).all(axis=1)
    p[none] = com[none, :2]
    acc = np.zeros((hi - lo, 2))
    first = max(lo, 1)
    acc[first - lo:] = np.diff(ep.com_vel[first - 1 : hi, :2], axis=0) / dt
    omega2 = GRAVITY / np.maximum(com[:, 2], MIN_COM_HEIGHT_M)
    return acc - omega2[:, None] * (com[:, :2] - p)


def _gait_template(mag: np.ndarray, ep: Episode) -> np.ndarray:
    """What the walk itself makes of ``mag`` at each tick: its largest value within
    +-``TEMPLATE_TOLERANCE_S`` of the same instant one step and one cycle earlier."""
    from scipy.ndimage import maximum_filter1d

    dt = float(np.median(np.diff(ep.t)))
    tol = max(1, int(round(TEMPLATE_TOLERANCE_S / dt)))
    near = maximum_filter1d(mag, 2 * tol + 1, mode="nearest")
    cycle = _lag(ep)
    out = np.zeros_like(mag)
    for lag in (cycle // 2, cycle):
        if 0 < lag < len(mag):
            out[lag:] = np.maximum(out[lag:], near[:-lag])
    return out


def detect_push(ep: Episode) -> int:
    """Tick of the push, causally: just before the first tick whose unexplained horizontal
    acceleration (:func:`unexplained_accel`) exceeds ``DETECT_RESIDUAL_MPS2`` and exceeds by as
    much what the walk itself showed one step and one cycle earlier (:func:`_gait_template`; a
    fast walk's swing starts jolt the estimate by up to 35 m/s^2 every step). The detector is
    armed once the walk has gone through one gait cycle (the template's first cycle; both
    protocols push from the third step on); an episode that never arms is searched from
    ``DETECT_AFTER_S`` on. Without such a tick, the largest unexplained acceleration before the
    COM has sunk ``FALL_DROP_M`` below its early-walk height."""
    n = len(ep.t)
    mag = np.linalg.norm(unexplained_accel(ep), axis=1)
    ok = ep.t >= ep.t[0] + DETECT_AFTER_S
    w = walking_window(ep)
    armed = ok & (ep.t >= ep.t[w.start] + CYCLE_S)
    if armed.any():
        ok = armed
    over = np.flatnonzero(ok & (mag > DETECT_RESIDUAL_MPS2) & (mag > _gait_template(mag, ep) + DETECT_RESIDUAL_MPS2))
    if len(over):
        return max(0, int(over[0]) - 1)
    idx = np.arange(n)
    early = (ep.t >= ep.t[0] + DETECT_AFTER_S) & (ep.t < ep.t[0] + 2.0)
    z_ref = float(np.median(ep.com[early, 2] if early.any() else ep.com[:, 2]))
    sunk = np.flatnonzero(ok & (ep.com[:, 2] < z_ref - FALL_DROP_M))
    if len(sunk):
        ok &= idx < sunk[0]
    if not ok.any():
        ok[:] = True
    return max(0, int(np.argmax(np.where(ok, mag, -np.inf))) - 1)


def push_impulse(ep: Episode, k0: int, last: int | None = None) -> np.ndarray:
    """The push's impulse per unit mass (m/s, x and y): the unexplained acceleration summed over
    ``IMPULSE_WINDOW_S`` after the detected tick ``k0`` (never past ``last``)."""
    dt = float(np.median(np.diff(ep.t)))
    end = k0 + 1 + max(1, int(round(IMPULSE_WINDOW_S / dt)))
    if last is not None:
        end = min(end, last + 1)
    return unexplained_accel(ep, k0 + 1, end).sum(axis=0) * dt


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
        float(np.linalg.norm(push_impulse(ep, k0))),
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


# ---------------------------------------------------------------- early (predictive) features
_SUPPORTS = tuple(str(s) for s in Support)
EARLY_FEATURES: tuple[str, ...] = (
    *(f"{j}_at_push" for j in CLASSIFIED_JOINTS),
    *(f"{j}_{s}" for j in CLASSIFIED_JOINTS for s in ("early_dev", "early_vel")),
    "impact_dv",
    "early_dvx",
    "early_dvy",
    "early_impulse_x",
    "early_impulse_y",
    "accel_peak",
    "gyro_peak",
    "cp_ref_x",
    "cp_ref_y",
    "zmp_ref_err_x",
    "zmp_ref_err_y",
    *(f"support_{s}" for s in _SUPPORTS),
    "support_elapsed_s",
    "speed",
    *(f"gait_{g}" for g in GAIT_NAMES),
)


def early_end(ep: Episode, k0: int) -> int:
    """The last tick the predictive features may read: ``EARLY_S`` after the push tick ``k0``."""
    return int(np.searchsorted(ep.t, ep.t[k0] + EARLY_S + 1e-9, side="right")) - 1


def early_features(ep: Episode) -> np.ndarray:
    """What the robot knows ``EARLY_S`` after the push (no tick after ``early_end`` is read)."""
    k0 = detect_push(ep)
    ke = early_end(ep, k0)
    lag = _lag(ep)
    w = slice(k0, ke + 1)
    dev = np.abs(ep.q[w] - _delayed(ep.q[: ke + 1], lag)[w])
    kb, ka = max(0, k0 - 1), min(ke, k0 + IMPACT_TICKS)
    dv = ep.com_vel[ke, :2] - ep.com_vel[kb, :2]
    cp = ep.cp[ke] - ep.zmp_ref[ke]
    zerr = np.nan_to_num(ep.zmp[ke] - ep.zmp_ref[ke], nan=0.0)
    sup = ep.support[: k0 + 1]
    changed = np.flatnonzero(sup != sup[-1])
    since = ep.t[k0] - ep.t[changed[-1] + 1] if len(changed) else ep.t[k0] - ep.t[0]
    extra = [
        float(np.linalg.norm(ep.com_vel[ka, :2] - ep.com_vel[kb, :2])),
        float(dv[0]),
        float(dv[1]),
        *push_impulse(ep, k0, ke).tolist(),
        float(np.linalg.norm(ep.accel[w, :2], axis=1).max()),
        float(np.linalg.norm(ep.gyro[w], axis=1).max()),
        *np.nan_to_num(cp, nan=0.0).tolist(),
        *zerr.tolist(),
        *(1.0 if sup[-1] == s else 0.0 for s in _SUPPORTS),
        float(since),
        float(ep.speed or 0.0),
        *(1.0 if ep.gait == g else 0.0 for g in GAIT_NAMES),
    ]
    return np.concatenate([ep.q[k0], dev.max(0), np.abs(ep.qd[w]).max(0), extra])


# ---------------------------------------------------------------- raw trajectories (the paper)
def raw_trajectory(ep: Episode, points: int = RAW_POINTS) -> np.ndarray:
    """The six classified joint angles over the whole episode, resampled to ``points`` each."""
    s = np.linspace(ep.t[0], ep.t[-1], points)
    return np.concatenate([np.interp(s, ep.t, ep.q[:, j]) for j in range(ep.q.shape[1])])


# ---------------------------------------------------------------- tasks
def feature_names(task: str) -> tuple[str, ...]:
    check_task(task)
    if task == "gait":
        return GAIT_FEATURES
    return EARLY_FEATURES if task in EARLY_TASKS else PUSH_FEATURES


def check_task(task: str) -> str:
    if task not in TASKS:
        raise EpisodeError(f"unknown task {task!r}; one of {list(TASKS)}")
    return task


def episode_features(task: str, row: Mapping[str, Any]) -> np.ndarray:
    """The full feature vector (``feature_names(task)`` order) of one row."""
    check_task(task)
    ep = parse_episode(row, need_command=task != "gait")
    if task == "gait":
        return gait_features(ep, window_start_fraction(row))
    return early_features(ep) if task in EARLY_TASKS else push_features(ep)


def feature_window(task: str, row: Mapping[str, Any]) -> tuple[float, float]:
    """The times ``[start, end]`` the task's features of a row are computed over (the push tasks
    also compare with one gait cycle before ``start``); nothing after ``end`` is read."""
    check_task(task)
    ep = parse_episode(row, need_command=task != "gait")
    if task == "gait":
        w = gait_window(ep, window_start_fraction(row))
        return float(ep.t[w.start]), float(ep.t[w.stop - 1])
    k0 = detect_push(ep)
    if task in EARLY_TASKS:
        return float(ep.t[k0]), float(ep.t[early_end(ep, k0)])
    k1 = min(len(ep.t), k0 + max(2, int(round(POST_PUSH_S / float(np.median(np.diff(ep.t)))))))
    return float(ep.t[k0]), float(ep.t[k1 - 1])


def com_height_matrix(rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """``COM_HEIGHT_FEATURE`` of each row (a one-column matrix), over the same window as the gait features."""
    return np.asarray([[com_height(parse_episode(r), window_start_fraction(r))] for r in rows])


def feature_matrix(task: str, rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    return np.stack([episode_features(task, r) for r in rows])


def raw_matrix(rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    return np.stack([raw_trajectory(parse_episode(r)) for r in rows])


def labels(task: str, rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    col = TASK_LABEL[check_task(task)]
    return np.asarray([str(r[col]) for r in rows], dtype=object)


# ---------------------------------------------------------------- ranking (the paper's selection)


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
