"""Footstep plans: the timeline of support phases and the ZMP reference they imply.

A walk starts and ends standing on both feet. The plan is a list of phases: double support (the
ZMP moves linearly between two points) and single support (the ZMP stays at the stance sole's
centre while the other foot swings to its target). Recovery steps re-plan from any tick by
replacing the phases that have not started yet.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pushlab.config import Gait

SETTLE_S = 0.3  # standing still before the first weight shift
FIRST_SHIFT_S = 0.6  # double support that moves the ZMP onto the first stance foot
FINAL_SHIFT_S = 0.6  # double support that brings the ZMP back between the feet
STAND_AFTER_S = 1.0  # standing still at the end


class SwingPath:
    """How a swing sole moves between its footholds (x along the walk, y across it):
    ``STRAIGHT`` both axes together; ``FORWARD_FIRST`` along the walk first, then across (a
    cross-over in front of the stance leg: the sole is past the stance sole before it crosses
    its line); ``ACROSS_FIRST`` across first, then along (the step that uncrosses the legs)."""

    STRAIGHT = "straight"
    FORWARD_FIRST = "forward_first"
    ACROSS_FIRST = "across_first"


@dataclass
class Phase:
    kind: str  # "double" | "single"
    t0: float
    t1: float
    zmp_from: np.ndarray  # (2,)
    zmp_to: np.ndarray  # (2,)
    stance: str | None = None  # single support: the stance leg
    swing_from: np.ndarray | None = None  # single support: swing sole start (x, y)
    swing_to: np.ndarray | None = None  # single support: swing sole target (x, y)
    recovery: bool = False  # a step inserted by the step strategy
    swing_z0: float = 0.0  # height of the swing sole when the phase starts (a re-planned swing)
    lift: float | None = None  # swing apex, m (None: the gait's, or a capture step's)
    path: str = SwingPath.STRAIGHT  # how the swing sole goes around the stance leg

    @property
    def duration(self) -> float:
        return self.t1 - self.t0


def other(leg: str) -> str:
    return "right" if leg == "left" else "left"


@dataclass
class FootstepPlan:
    phases: list[Phase] = field(default_factory=list)

    @property
    def end_time(self) -> float:
        return self.phases[-1].t1

    def phase_at(self, t: float) -> int:
        for i, ph in enumerate(self.phases):
            if t < ph.t1:
                return i
        return len(self.phases) - 1

    def zmp_reference(self, dt: float, t_end: float) -> np.ndarray:
        """ZMP reference sampled at k * dt for k = 0 .. t_end / dt (the last phase held after).

        Each sample takes the phase with ``t0 <= t < t1`` (1e-9 s early) and interpolates its ZMP;
        where phases overlap the later one wins. Phases in time order (every plan's) are found by
        one ``searchsorted`` (a re-plan costs 0.3 ms instead of 6 for a 70-step walk); the same
        values, bit for bit, as the per-phase masks used for any other order.
        """
        n = int(round(t_end / dt)) + 1
        t = np.arange(n) * dt
        ref = np.empty((n, 2))
        ref[:] = self.phases[-1].zmp_to
        starts = np.array([ph.t0 for ph in self.phases]) - 1e-9
        ends = np.array([ph.t1 for ph in self.phases]) - 1e-9
        if np.all(np.diff(starts) >= 0.0) and np.all(np.diff(ends) >= 0.0):
            idx = np.searchsorted(starts, t, side="right") - 1  # the last phase begun at each sample
            sel = idx >= 0
            sel[sel] = t[sel] < ends[idx[sel]]
            i = idx[sel]
            t0 = np.array([ph.t0 for ph in self.phases])[i]
            duration = np.array([ph.duration for ph in self.phases])[i]
            zmp_from = np.array([ph.zmp_from for ph in self.phases])[i]
            zmp_to = np.array([ph.zmp_to for ph in self.phases])[i]
            ref[sel] = zmp_from + (zmp_to - zmp_from) * ((t[sel] - t0) / duration)[:, None]
            return ref
        for ph in self.phases:
            sel = (t >= ph.t0 - 1e-9) & (t < ph.t1 - 1e-9)
            if not sel.any():
                continue
            s = ((t[sel] - ph.t0) / ph.duration)[:, None]
            ref[sel] = ph.zmp_from + (ph.zmp_to - ph.zmp_from) * s
        return ref


def plan_walk(
    gait: Gait, steps: int, speed: float, first_swing: str = "right", x0: float = 0.0
) -> FootstepPlan:
    """A straight walk of ``steps`` steps at ``speed`` from feet side by side at ``x0``.

    Steps 1 .. steps-1 advance the swing foot to one step length ahead of the stance foot; the
    last step brings it beside the stance foot.
    """
    half_w = gait.step_width / 2.0
    feet = {"left": np.array([x0, half_w]), "right": np.array([x0, -half_w])}
    mid = (feet["left"] + feet["right"]) / 2.0
    phases = [Phase("double", 0.0, SETTLE_S, mid, mid)]
    t = SETTLE_S
    if steps == 0:
        phases.append(Phase("double", t, t + STAND_AFTER_S, mid, mid))
        return FootstepPlan(phases)
    phases.append(Phase("double", t, t + FIRST_SHIFT_S, mid, feet[other(first_swing)].copy()))
    append_steps(phases, gait, speed, t + FIRST_SHIFT_S, feet, first_swing, steps)
    return FootstepPlan(phases)


def append_steps(
    phases: list[Phase], gait: Gait, speed: float, t: float, feet: dict[str, np.ndarray], swing: str, steps: int,
    path_y: float | None = None, return_step: float = 0.0,
) -> float:
    """Append ``steps`` steps starting with ``swing`` at time ``t`` from ``feet`` (x, y each).

    Each step lands one step length ahead of the stance foot at the gait's step width from it;
    the last lands beside it, then the robot shifts its weight between the feet and stands.
    With ``path_y`` (the walk's original line, y), each step also lands up to ``return_step``
    further sideways toward that line. Returns the end time. ``feet`` is updated to the final
    footholds.
    """
    length = gait.step_length(speed)
    t_ss = gait.step_period * (1.0 - gait.double_support_ratio)
    t_ds = gait.step_period * gait.double_support_ratio
    for i in range(steps):
        stance = other(swing)
        last = i == steps - 1
        side = 1.0 if swing == "left" else -1.0
        y = feet[stance][1] + side * gait.step_width
        if path_y is not None:  # the midline after this step, moved toward the original line
            y += float(np.clip(path_y - (feet[stance][1] + y) / 2.0, -return_step, return_step))
        target = np.array([feet[stance][0] + (0.0 if last else length), y])
        phases.append(
            Phase("single", t, t + t_ss, feet[stance].copy(), feet[stance].copy(), stance=stance,
                  swing_from=feet[swing].copy(), swing_to=target.copy())
        )
        t += t_ss
        feet[swing] = target
        if last:
            mid = (feet["left"] + feet["right"]) / 2.0
            phases.append(Phase("double", t, t + FINAL_SHIFT_S, feet[stance].copy(), mid))
            t += FINAL_SHIFT_S
            phases.append(Phase("double", t, t + STAND_AFTER_S, mid, mid))
            t += STAND_AFTER_S
        else:
            phases.append(Phase("double", t, t + t_ds, feet[stance].copy(), target.copy()))
            t += t_ds
        swing = stance
    if steps == 0:
        mid = (feet["left"] + feet["right"]) / 2.0
        phases.append(Phase("double", t, t + FINAL_SHIFT_S, phases[-1].zmp_to.copy(), mid))
        t += FINAL_SHIFT_S
        phases.append(Phase("double", t, t + STAND_AFTER_S, mid, mid))
        t += STAND_AFTER_S
    return t


#: Feet closer than this across the walk (or crossed) are uncrossed by an ACROSS_FIRST swing, m.
CROSSED_GAP_M = 0.12


def append_pause_and_walk(
    phases: list[Phase], gait: Gait, speed: float, t: float, feet: dict[str, np.ndarray], steps: int, pause_s: float,
    path_y: float | None = None, return_step: float = 0.0,
) -> float:
    """After a recovery step: weight onto the front foot, bring the rear foot beside it, stand
    ``pause_s``, then walk the remaining steps (the closing step counts as one), back toward the
    line ``path_y`` if given (``append_steps``)."""
    front = "left" if feet["left"][0] >= feet["right"][0] else "right"
    rear = other(front)
    t_ss = gait.step_period * (1.0 - gait.double_support_ratio)
    phases.append(Phase("double", t, t + FIRST_SHIFT_S, phases[-1].zmp_to.copy(), feet[front].copy()))
    t += FIRST_SHIFT_S
    if steps > 0:
        side = 1.0 if rear == "left" else -1.0
        target = np.array([feet[front][0], feet[front][1] + side * gait.step_width])
        crossed = side * float(feet[rear][1] - feet[front][1]) < CROSSED_GAP_M
        phases.append(Phase("single", t, t + t_ss, feet[front].copy(), feet[front].copy(), stance=front,
                            swing_from=feet[rear].copy(), swing_to=target.copy(),
                            path=SwingPath.ACROSS_FIRST if crossed else SwingPath.STRAIGHT))
        t += t_ss
        feet[rear] = target
        steps -= 1
    mid = (feet["left"] + feet["right"]) / 2.0
    phases.append(Phase("double", t, t + FINAL_SHIFT_S, feet[front].copy(), mid))
    t += FINAL_SHIFT_S
    phases.append(Phase("double", t, t + pause_s, mid, mid))
    t += pause_s
    if steps <= 0:
        return t
    first_swing = "right"
    phases.append(Phase("double", t, t + FIRST_SHIFT_S, mid, feet[other(first_swing)].copy()))
    return append_steps(phases, gait, speed, t + FIRST_SHIFT_S, feet, first_swing, steps, path_y, return_step)


#: Of a FORWARD_FIRST / ACROSS_FIRST swing: the leading axis arrives at this fraction of the swing,
#: the other starts at this one (min-jerk profiles over what is left).
LEAD_UNTIL = 0.7
LAG_FROM = 0.45


def swing_profile(s: float) -> tuple[float, float]:
    """Horizontal progress (minimum jerk) and height fraction (64 s^3 (1-s)^3) at phase s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    horizontal = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    height = 64.0 * (s * (1.0 - s)) ** 3
    return horizontal, height


def swing_sole(ph: Phase, t: float, lift: float) -> tuple[float, np.ndarray]:
    """(horizontal progress, sole centre x y z) of the swinging sole of single-support ``ph`` at ``t``.

    ``lift`` is the swing apex above the floor; the sole starts at ``ph.swing_z0`` (a re-planned
    swing starts in the air) and lands on the floor.
    """
    s = (t - ph.t0) / ph.duration
    hor, height = swing_profile(s)
    d = ph.swing_to - ph.swing_from
    if ph.path == SwingPath.STRAIGHT:
        pos = ph.swing_from + d * hor
    else:
        lead, _ = swing_profile(s / LEAD_UNTIL)
        lag, _ = swing_profile((s - LAG_FROM) / (1.0 - LAG_FROM))
        fx, fy = (lead, lag) if ph.path == SwingPath.FORWARD_FIRST else (lag, lead)
        pos = (ph.swing_from[0] + d[0] * fx, ph.swing_from[1] + d[1] * fy)
    return hor, np.array([pos[0], pos[1], (1.0 - hor) * ph.swing_z0 + lift * height])
