"""The step strategy: where and when a capture step lands, and the walk re-planned around it.

A push late in single support (from ``ADJUST_FROM`` of the swing on, the capture-point error
along the step) makes the running swing a capture step whose touchdown position and time are
solved again every tick from the estimated DCM (``recovery.timing``, step timing adaptation):
it lands sooner and further, the sole continuous when it is re-timed (the swing's phase fraction
is kept). Earlier in the swing, or pushed back, it is redirected in the air, and a push in double
support lifts a leg at once, toward the planned
foothold moved by the capture-point error grown to touch-down (``xi_err exp(omega T)``), the sole
on the push's side when the push is mostly sideways toward it. After a capture step: double
support, the rear foot closes the stance, a pause standing, then the remaining steps (walking
straight on instead was measured worse: the walk's next steps did not absorb the push).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from pushlab import robot
from pushlab.config import Gait
from pushlab.control.clearance import leg_clearance
from pushlab.control.footsteps import (
    CROSSED_GAP_M,
    FootstepPlan,
    Phase,
    SwingPath,
    append_pause_and_walk,
    other,
    swing_profile,
    swing_sole,
)
from pushlab.control.pattern import WalkPattern
from pushlab.control.recovery.capturability import MAX_STEP_LATERAL_M, MAX_STEP_LENGTH_M, MIN_STEP_TIME_S
from pushlab.control.recovery.timing import DcmTracker, StepRegion, StepSolution, reference_dcm, solve_step
from pushlab.control.tuning import (
    ADJUST_DEADBAND_M,
    ADJUST_DEADBAND_S,
    ADJUST_FREEZE_S,
    ADJUST_FROM,
    ADJUST_MIN_FORWARD,
    BEHIND_CONE_DEG,
    CLEARANCE_STEP_M,
    COM_ADAPT_S,
    CROSS_FORWARD_M,
    CROSS_MAX_M,
    CROSS_TRIGGER_M,
    DCM_FILTER_S,
    LANDING_ZMP_MAX,
    LEG_CLEARANCE_M,
    MAX_RECOVERY_SWING_S,
    MAX_SWING_SPEED_MPS,
    MIN_LATERAL_GAP_M,
    MIN_RECOVERY_SWING_S,
    MIN_REMAINING_SWING_S,
    PATH_RETURN_STEP_M,
    PAUSE_AFTER_STEP_S,
    RECOVERY_DS_S,
    RECOVERY_SWING_HEIGHT_M,
    SWING_SLACK_S,
    TRANSFER_LOAD,
    TRANSFER_S,
)

#: The backward reach, as a fraction of the forward one.
BACK_REACH = 0.7


def swing_lift(ph: Phase, gait: Gait) -> float:
    """Swing apex of a single-support phase: its own, else lower for a capture step."""
    if ph.lift is not None:
        return ph.lift
    return RECOVERY_SWING_HEIGHT_M if ph.recovery else gait.swing_height


def capture_step_target(desired: np.ndarray, stance: np.ndarray, swing_leg: str, cross: bool = False) -> np.ndarray:
    """The desired foothold limited to the leg's reach. With ``cross`` (a push mostly sideways,
    ``sideways``), one wanted more than ``CROSS_TRIGGER_M`` inside ``MIN_LATERAL_GAP_M`` becomes a
    step in front of the stance sole, at least ``CROSS_FORWARD_M`` ahead of it (the soles and
    shanks clear), up to a cross-over ``CROSS_MAX_M`` past its centre; otherwise the swing sole
    keeps the gap to its own side."""
    side = 1.0 if swing_leg == "left" else -1.0
    dx = min(MAX_STEP_LENGTH_M, max(-BACK_REACH * MAX_STEP_LENGTH_M, float(desired[0] - stance[0])))
    want = side * float(desired[1] - stance[1])
    if cross and want < MIN_LATERAL_GAP_M - CROSS_TRIGGER_M:
        return np.array([stance[0] + max(dx, CROSS_FORWARD_M), stance[1] + side * max(want, -CROSS_MAX_M)])
    lateral = min(MAX_STEP_LATERAL_M, max(MIN_LATERAL_GAP_M, want))
    return np.array([stance[0] + dx, stance[1] + side * lateral])


def sideways(xi_err: np.ndarray) -> bool:
    """Whether a capture-point error is mostly across the walk (a cross-over may answer it; a
    step in front of the stance sole is no answer to a push along the walk, backward least)."""
    return abs(float(xi_err[1])) > abs(float(xi_err[0]))


def clear_cross_over(ph: Phase, gait: Gait, trunk: tuple[np.ndarray, np.ndarray]) -> Phase:
    """A cross-over swing ``ph`` moved back toward its own side (on a ``CLEARANCE_STEP_M`` grid)
    just as far as the legs then keep ``LEG_CLEARANCE_M`` apart along it (``control.clearance``),
    the trunk going from ``trunk[0]`` (the COM now) to ``trunk[1]`` (the capture point); back past
    the stance sole's band it is an ordinary swing. Any other swing as it is. A bisection over the
    grid: at most five checks (under 1 ms each), once per capture step."""
    if ph.path != SwingPath.FORWARD_FIRST:
        return ph
    checker, lift = leg_clearance(), swing_lift(ph, gait)
    side = 1.0 if other(ph.stance) == "left" else -1.0
    stance_y = float(ph.zmp_from[1])
    lateral = side * (float(ph.swing_to[1]) - stance_y)
    n = max(1, math.ceil((CROSSED_GAP_M - lateral) / CLEARANCE_STEP_M - 1e-9))  # grid points still crossing

    def moved(k: int) -> Phase:
        y = stance_y + side * (lateral + k * CLEARANCE_STEP_M)
        return replace(ph, swing_to=np.array([ph.swing_to[0], y]),
                       path=SwingPath.STRAIGHT if k >= n else SwingPath.FORWARD_FIRST)

    def clear(k: int) -> bool:
        return checker.swing(moved(k), lift, gait.hip_height, *trunk) >= LEG_CLEARANCE_M

    if clear(0):
        return ph
    lo, hi = 0, n  # lo does not clear; hi clears, or no longer crosses
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if clear(mid) else (mid, hi)
    return moved(hi)


def swing_path(target: np.ndarray, stance: np.ndarray, swing_leg: str) -> str:
    """``FORWARD_FIRST`` for a foothold inside the stance sole's lateral band (a cross-over)."""
    side = 1.0 if swing_leg == "left" else -1.0
    crossing = side * float(target[1] - stance[1]) < CROSSED_GAP_M
    return SwingPath.FORWARD_FIRST if crossing else SwingPath.STRAIGHT


@dataclass
class AdjustedStep:
    """A swing whose touchdown is solved every tick: its phase, lift-off and nominal touchdown."""

    index: int
    liftoff: float
    nominal_t1: float
    nominal_target: np.ndarray


def step_region(swing_leg: str, elapsed: float, remaining: float, nominal_remaining: float,
                distance: float) -> StepRegion:
    """The leg's kinematic box and the swing time left to the foot (``elapsed`` since lift-off, the
    touchdown now ``remaining`` away: it may come sooner, as far as the foot allows, never recede
    below that bound)."""
    rem_min = max(MIN_STEP_TIME_S - elapsed, MIN_REMAINING_SWING_S, distance / MAX_SWING_SPEED_MPS)
    rem_min = min(rem_min, remaining)
    rem_max = max(nominal_remaining + SWING_SLACK_S, rem_min)
    side = 1.0 if swing_leg == "left" else -1.0
    return StepRegion(-BACK_REACH * MAX_STEP_LENGTH_M, MAX_STEP_LENGTH_M, MIN_LATERAL_GAP_M, MAX_STEP_LATERAL_M,
                      side, rem_min, rem_max)


def solve_touchdown(adj: AdjustedStep, ph: Phase, t: float, xi: np.ndarray, stance_xy: np.ndarray,
                    sole_xy: np.ndarray, omega: float, nominal_offset: np.ndarray) -> StepSolution:
    """This tick's touchdown for ``adj`` (running as ``ph``) from the DCM ``xi``, the sole at ``sole_xy``."""
    nominal_remaining = adj.nominal_t1 - t
    distance = float(np.hypot(*(ph.swing_to - sole_xy)))
    region = step_region(other(ph.stance), t - adj.liftoff, ph.t1 - t, nominal_remaining, distance)
    return solve_step(xi, stance_xy, omega, adj.nominal_target - stance_xy, nominal_remaining, nominal_offset,
                      region)


def adjust_touchdown(adj: AdjustedStep, ph: Phase, t: float, xi: np.ndarray, stance_xy: np.ndarray,
                     zmp_ref: np.ndarray, dt: float, omega: float, lift: float) -> Phase | None:
    """This tick's re-timed, re-aimed swing ``ph`` (None: frozen near touchdown, or within the
    deadband). The nominal DCM offset at touchdown is the one the plan's ZMP reference implies."""
    if ph.t1 - t < ADJUST_FREEZE_S:
        return None
    _, sole = swing_sole(ph, t, lift)
    offset = reference_dcm(zmp_ref, int(round(ph.t1 / dt)), dt, omega) - ph.swing_to
    sol = solve_touchdown(adj, ph, t, xi, stance_xy, sole[:2], omega, offset)
    t1 = t + sol.remaining
    if float(np.hypot(*(sol.target - ph.swing_to))) < ADJUST_DEADBAND_M and abs(t1 - ph.t1) < ADJUST_DEADBAND_S:
        return None
    return retime_swing(ph, t, t1, sol.target, lift)


def retime_swing(ph: Phase, t: float, t1: float, target: np.ndarray, lift: float) -> Phase:
    """``ph`` landing at ``target`` at ``t1`` instead, its sole where it is now (phase fraction kept)."""
    s = min(max((t - ph.t0) / ph.duration, 0.0), 0.95)
    hor, _ = swing_profile(s)
    pos = ph.swing_from + (ph.swing_to - ph.swing_from) * hor
    t0 = (t - s * t1) / (1.0 - s)
    frm = (pos - target * hor) / (1.0 - hor)
    return Phase("single", t0, t1, ph.zmp_from, ph.zmp_to, stance=ph.stance, swing_from=frm,
                 swing_to=np.asarray(target, dtype=float).copy(), recovery=True, swing_z0=ph.swing_z0, lift=lift)


def capture_swing(plan: FootstepPlan, i: int, t: float, feet: dict[str, np.ndarray], gait: Gait,
                  xi_err: np.ndarray, omega: float, loads: dict[str, float],
                  trunk: tuple[np.ndarray, np.ndarray]) -> tuple[list[Phase], np.ndarray]:
    """(The phases of a capture step from tick time ``t`` in double-support phase ``i``, its
    nominal foothold): the leg of the next planned step lifts, unless the push is mostly sideways
    toward the other sole: then that sole steps out (no waiting a whole stance for it), after a
    quick weight transfer (a double support of ``TRANSFER_S``) if it carries more than
    ``TRANSFER_LOAD`` of the weight (``loads``: fractions). The target is the planned foothold moved
    by the error grown over the swing; the tick's solve moves it on.

    In single support the swinging phase itself becomes the capture step (``retime_swing``).
    """
    nxt = next((p for p in plan.phases[i:] if p.kind == "single"), None)
    push_side = "left" if xi_err[1] > 0 else "right"
    outward = nxt is not None and sideways(xi_err) and nxt.stance == push_side
    if nxt is None or outward:
        swing = push_side
        side = 1.0 if swing == "left" else -1.0
        nominal = feet[other(swing)][:2] + np.array([0.0, side * gait.step_width])
    else:
        swing, nominal = other(nxt.stance), nxt.swing_to
    stance = other(swing)
    stance_xy = feet[stance][:2].copy()
    phases = []
    if outward and loads[swing] > TRANSFER_LOAD:
        zmp_now = plan.phases[i].zmp_from + (plan.phases[i].zmp_to - plan.phases[i].zmp_from) * min(
            max((t - plan.phases[i].t0) / plan.phases[i].duration, 0.0), 1.0)
        phases.append(Phase("double", t, t + TRANSFER_S, zmp_now, stance_xy.copy()))
        t += TRANSFER_S
    duration = MAX_RECOVERY_SWING_S
    target = capture_step_target(nominal + xi_err * math.exp(omega * duration), stance_xy, swing, sideways(xi_err))
    phases.append(clear_cross_over(Phase(
        "single", t, t + duration, stance_xy.copy(), stance_xy.copy(), stance=stance,
        swing_from=feet[swing][:2].copy(), swing_to=target.copy(), recovery=True,
        path=swing_path(target, stance_xy, swing)), gait, trunk))
    return phases, np.asarray(nominal, dtype=float).copy()


def _forward(ph: Phase, xi_err: np.ndarray) -> bool:
    """Whether the capture-point error of a push during swing ``ph`` points along the step enough."""
    step = ph.swing_to - ph.swing_from
    norm = float(np.hypot(*step)) * float(np.hypot(*xi_err))
    return norm > 0.0 and float(np.dot(step, xi_err)) >= ADJUST_MIN_FORWARD * norm


def start_capture(plan: FootstepPlan, i: int, t: float, feet: dict[str, np.ndarray], gait: Gait,
                  xi_err: np.ndarray, omega: float, foot_force: list[float], weight: float,
                  trunk: tuple[np.ndarray, np.ndarray]) -> tuple[list[Phase], Phase, AdjustedStep | None]:
    """(weight transfer, capture swing, the step whose touchdown is solved every tick) from phase
    ``i``; ``foot_force`` the soles' normal forces [left, right], N; ``trunk`` the estimated COM
    and capture point (x y), for a cross-over's clearance.

    In single support the running swing becomes the capture step, re-timed and re-aimed every tick
    from the DCM. In double support a leg lifts now toward its grown-error target and keeps it:
    re-solving a swing lifted from two soles was measured worse (its landing, then the stance
    closing after it, left the robot wobbling).
    """
    ph = plan.phases[i]
    if ph.kind == "single" and (t - ph.t0 < ADJUST_FROM * ph.duration or not _forward(ph, xi_err)):
        # early in the swing, or pushed back: redirected in the air toward the grown error, as
        # from two soles (re-solving it there was measured worse: medium-high pushes early in a
        # swing; backward pushes late in one fell from 0.47 m/s where the redirect takes 0.82)
        duration = min(max(ph.t1 - t, MIN_RECOVERY_SWING_S), MAX_RECOVERY_SWING_S)
        _, sole = swing_sole(ph, t, swing_lift(ph, gait))
        stance_xy = feet[ph.stance][:2].copy()
        target = capture_step_target(ph.swing_to + xi_err * math.exp(omega * duration), stance_xy, other(ph.stance),
                                     sideways(xi_err))
        return [], clear_cross_over(Phase(
            "single", t, t + duration, stance_xy.copy(), stance_xy.copy(), stance=ph.stance,
            swing_from=sole[:2].copy(), swing_to=target, recovery=True, swing_z0=float(sole[2]),
            path=swing_path(target, stance_xy, other(ph.stance))), gait, trunk), None
    if ph.kind == "single":
        swing = retime_swing(ph, t, ph.t1, ph.swing_to, swing_lift(ph, gait))
        stance_xy = feet[ph.stance][:2]
        swing.zmp_from, swing.zmp_to = stance_xy.copy(), stance_xy.copy()
        return [], swing, AdjustedStep(i, ph.t0, ph.t1, ph.swing_to.copy())
    loads = {leg: float(f) / weight for leg, f in zip(robot.LEGS, foot_force, strict=True)}
    phases, _ = capture_swing(plan, i, t, feet, gait, xi_err, omega, loads, trunk)
    return phases[:-1], phases[-1], None


def blends(plan: FootstepPlan, i: int, swing: Phase, adjusted: AdjustedStep | None) -> bool:
    """Whether the trunk target blends into the pattern restarted for capture step ``swing`` from
    phase ``i``: for a re-timed swing and for an outward step from two soles (the sole that was to
    take the weight steps), not for a redirected swing or the planned leg lifted early (blending
    those was measured worse, inward pushes in double support most)."""
    if adjusted is not None:
        return True
    if plan.phases[i].kind == "single":
        return False
    nxt = next((p for p in plan.phases[i:] if p.kind == "single"), None)
    return nxt is not None and other(swing.stance) == nxt.stance


def from_behind(xi_err: np.ndarray) -> bool:
    """Whether a capture-point error points along the walk (+x), within ``BEHIND_CONE_DEG``."""
    norm = float(np.hypot(*xi_err))
    return norm > 0.0 and float(xi_err[0]) >= math.cos(math.radians(BEHIND_CONE_DEG)) * norm


def landing_zmp(old_sole: np.ndarray, new_sole: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Where the double support after a capture step starts its ZMP reference: the capture point
    ``xi`` projected on the way from the old sole to the new one, within its first
    ``LANDING_ZMP_MAX`` (on the old sole if the capture point is behind it)."""
    way = np.asarray(new_sole, dtype=float) - old_sole
    length2 = float(way @ way)
    s = 0.0 if length2 <= 0.0 else float((np.asarray(xi, dtype=float) - old_sole) @ way) / length2
    return old_sole + way * min(max(s, 0.0), LANDING_ZMP_MAX)


class CaptureTiming:
    """The running capture step's touchdown, solved every tick from the tracked DCM."""

    def __init__(self, dt: float):
        self.dt = dt
        self.dcm = DcmTracker(dt, DCM_FILTER_S, COM_ADAPT_S)
        self.step: AdjustedStep | None = None

    def planned(self, pattern: WalkPattern, index: int, xi_err: np.ndarray, first: bool) -> None:
        """Capture step ``index`` was just planned against ``xi_err`` (``first``: the push's first).
        If it is from behind, the double support planned after it starts its ZMP reference at the
        tracked capture point (``landing_zmp``), so the COM pattern of the swing, which previews it,
        does not lean toward the old sole as far. A touchdown re-planned early starts its double
        support on the old sole again (starting that one at the capture point too was measured
        worse: 14.9-15 N s at 3.2 s and the high ball push at 3.2 s in crouch2 and crouch3 fell)."""
        phases = pattern.plan.phases
        if not (first and from_behind(xi_err)) or index + 1 >= len(phases) or phases[index + 1].kind != "double":
            return
        ds = phases[index + 1]
        ds.zmp_from = landing_zmp(ds.zmp_from, ds.zmp_to, self.dcm.value)
        pattern.rebuild_reference()

    def running(self, i: int) -> bool:
        return self.step is not None and self.step.index == i

    def tick(self, pattern: WalkPattern, t: float, omega: float, gait: Gait) -> Phase | None:
        """The running swing re-timed and re-aimed, if it is the capture step and needs it."""
        i, ph = pattern.phase_index, pattern.phase
        if self.step is not None and self.step.index < i:
            self.step = None  # it has landed
        if not self.running(i):
            return None
        return adjust_touchdown(self.step, ph, t, self.dcm.value, pattern.feet[ph.stance][:2], pattern.zmp_ref,
                                self.dt, omega, swing_lift(ph, gait))


def touchdown_swing(ph: Phase, t: float, stance_xy: np.ndarray, landed: np.ndarray) -> Phase:
    """A swing that met the floor early, cut short where it landed (a capture step from now on)."""
    return Phase("single", ph.t0, t, stance_xy, stance_xy.copy(), stance=ph.stance, swing_from=ph.swing_from,
                 swing_to=landed, recovery=True, swing_z0=ph.swing_z0, lift=ph.lift)


def replan(plan: FootstepPlan, i: int, swing_phase: Phase, gait: Gait, speed: float, steps_left: int,
           before: list[Phase] | None = None) -> FootstepPlan:
    """Phases before ``i`` kept, then ``before`` (a weight transfer) and ``swing_phase`` (a capture
    step), then the rest of the walk: double support, the rear foot closes the stance, a pause,
    the remaining steps."""
    stance, swing = swing_phase.stance, other(swing_phase.stance)
    stance_xy, target, t_end = swing_phase.zmp_from, swing_phase.swing_to, swing_phase.t1
    phases = plan.phases[:i] + list(before or []) + [swing_phase]
    phases.append(Phase("double", t_end, t_end + RECOVERY_DS_S, stance_xy.copy(), target.copy()))
    feet = {stance: stance_xy.copy(), swing: target.copy()}
    path_y = float(plan.phases[0].zmp_from[1])  # the walk's original line: where it stood at the start
    append_pause_and_walk(phases, gait, speed, t_end + RECOVERY_DS_S, feet, steps_left, PAUSE_AFTER_STEP_S, path_y,
                          PATH_RETURN_STEP_M)
    return FootstepPlan(phases)
