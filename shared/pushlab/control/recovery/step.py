"""The step strategy: where and when a capture step lands, and the walk re-planned around it.

A capture step moves the next footstep by the capture-point error grown to touch-down
(``xi_err exp(omega T)``): the capture point then sits where the gait expects it relative to the
new foot, so walking carries on from there. After it: double support, the rear foot closes the
stance, a pause standing, then the remaining steps.
"""

from __future__ import annotations

import math

import numpy as np

from pushlab.config import Gait
from pushlab.control.footsteps import FootstepPlan, Phase, append_pause_and_walk, other, swing_sole
from pushlab.control.recovery.capturability import MAX_STEP_LATERAL_M, MAX_STEP_LENGTH_M
from pushlab.control.tuning import (
    MAX_RECOVERY_SWING_S,
    MIN_LATERAL_GAP_M,
    MIN_RECOVERY_SWING_S,
    PAUSE_AFTER_STEP_S,
    RECOVERY_DS_S,
    RECOVERY_SWING_HEIGHT_M,
)


def swing_lift(ph: Phase, gait: Gait) -> float:
    """Swing apex of a single-support phase: lower for a capture step."""
    return RECOVERY_SWING_HEIGHT_M if ph.recovery else gait.swing_height


def capture_step_target(desired: np.ndarray, stance: np.ndarray, swing_leg: str) -> np.ndarray:
    """The desired foothold limited to the leg's reach, never crossing over the stance sole."""
    side = 1.0 if swing_leg == "left" else -1.0
    dx = min(MAX_STEP_LENGTH_M, max(-0.7 * MAX_STEP_LENGTH_M, float(desired[0] - stance[0])))
    lateral = min(MAX_STEP_LATERAL_M, max(MIN_LATERAL_GAP_M, side * float(desired[1] - stance[1])))
    return np.array([stance[0] + dx, stance[1] + side * lateral])


def capture_swing(plan: FootstepPlan, i: int, t: float, feet: dict[str, np.ndarray], gait: Gait,
                  xi_err: np.ndarray, omega: float) -> Phase:
    """The capture step's swing phase from tick time ``t`` in phase ``i``.

    In single support the swinging leg is redirected from where it is; in double support the
    leg of the next planned step (or, standing at the end, the one on the push's side) lifts.
    """
    ph = plan.phases[i]
    if ph.kind == "single":
        swing = other(ph.stance)
        duration = min(max(ph.t1 - t, MIN_RECOVERY_SWING_S), MAX_RECOVERY_SWING_S)
        _, sole = swing_sole(ph, t, swing_lift(ph, gait))
        start_xy, z0, nominal = sole[:2], sole[2], ph.swing_to
    else:
        nxt = next((p for p in plan.phases[i:] if p.kind == "single"), None)
        if nxt is None:
            swing = "left" if xi_err[1] > 0 else "right"
            side = 1.0 if swing == "left" else -1.0
            nominal = feet[other(swing)][:2] + np.array([0.0, side * gait.step_width])
        else:
            swing, nominal = other(nxt.stance), nxt.swing_to
        duration, start_xy, z0 = MAX_RECOVERY_SWING_S, feet[swing][:2].copy(), 0.0
    stance = other(swing)
    stance_xy = feet[stance][:2].copy()
    target = capture_step_target(nominal + xi_err * math.exp(omega * duration), stance_xy, swing)
    return Phase("single", t, t + duration, stance_xy.copy(), stance_xy.copy(), stance=stance,
                 swing_from=start_xy.copy(), swing_to=target.copy(), recovery=True, swing_z0=float(z0))


def touchdown_swing(ph: Phase, t: float, stance_xy: np.ndarray, landed: np.ndarray) -> Phase:
    """A swing that met the floor early, cut short where it landed (a capture step from now on)."""
    return Phase("single", ph.t0, t, stance_xy, stance_xy.copy(), stance=ph.stance, swing_from=ph.swing_from,
                 swing_to=landed, recovery=True, swing_z0=ph.swing_z0)


def replan(plan: FootstepPlan, i: int, swing_phase: Phase, gait: Gait, speed: float, steps_left: int) -> FootstepPlan:
    """Phases before ``i`` kept, then ``swing_phase`` (a capture step), then the rest of the walk."""
    stance, swing = swing_phase.stance, other(swing_phase.stance)
    stance_xy, target, t_end = swing_phase.zmp_from, swing_phase.swing_to, swing_phase.t1
    phases = plan.phases[:i] + [swing_phase]
    phases.append(Phase("double", t_end, t_end + RECOVERY_DS_S, stance_xy.copy(), target.copy()))
    feet = {stance: stance_xy.copy(), swing: target.copy()}
    append_pause_and_walk(phases, gait, speed, t_end + RECOVERY_DS_S, feet, steps_left, PAUSE_AFTER_STEP_S)
    return FootstepPlan(phases)
