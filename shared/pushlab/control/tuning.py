"""The controller's tuned constants, each with its unit (the README's tables depend on them).

Gains of the stabiliser live in ``StabilizerGains``; the analytic recovery bounds (step reach,
torso range) in ``recovery.capturability``; detection thresholds in ``recovery.detector``.
"""

from __future__ import annotations

import numpy as np

# -- servos (LEG_JOINTS order: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll) --------
#: Servo stiffness of each leg joint while walking, N m / rad.
KP_LEG = np.array([1500.0, 5000.0, 5000.0, 5000.0, 3000.0, 2500.0])
#: Servo damping of each leg joint, N m s / rad.
KD_LEG = np.array([15.0, 40.0, 40.0, 40.0, 25.0, 20.0])
#: Stance ankle (pitch and roll) stiffness while a capture step swings, N m / rad.
STEP_STANCE_ANKLE_KP = 2500.0

# -- pattern ---------------------------------------------------------------------------------------
#: Preview horizon of the ZMP preview controller, s.
PREVIEW_HORIZON_S = 1.6
#: Time constant of the trunk-to-COM offset learnt from the measured COM while walking, s.
COM_ADAPT_S = 3.0
#: A planned step that lands at least this far off its target moves the rest of the plan with it, m.
FOLLOW_LANDING_MIN_M = 0.015
#: Time constant of the heading control's hip yaw offsets, s.
HEADING_SMOOTH_S = 0.05

# -- recovery --------------------------------------------------------------------------------------
#: After a push (and after each escalation): COM-offset learning paused, strategy reported, s.
RECOVERY_WINDOW_S = 2.0
#: The strategy is chosen when the push is over, or this long after its detection, s.
DECIDE_AFTER_S = 0.06
#: The sensed impact is measured from the COM velocity this many ticks before the detection:
#: detection comes 10-15 ms into a push (the accelerometer's 10 ms mean, 2 ms sensor latency).
PRE_PUSH_TICKS = 4
#: Fraction of the CoP's reach (to the safe sole edge) the ankle strategy is trusted with.
ANKLE_USE = 0.8
#: With the hip allowed, a capture step follows only if the capture point still runs away this
#: long after the hip started, s.
STEP_RECHECK_S = 0.05
#: A re-decision acts only on capture-point errors within this angle of the push's direction, deg.
REDECIDE_CONE_DEG = 60.0
#: While recovering in double support, each loaded sole's CoP is driven to its centre:
#: rad/s of ankle angle per m of CoP error (0 while walking unpushed).
RECOVERY_DS_ANKLE_GAIN = 1.0
#: While recovering, the weight-split (foot force difference) control runs this many times faster.
RECOVERY_FORCE_GAIN = 3.0
#: Swing apex of a capture step, m.
RECOVERY_SWING_HEIGHT_M = 0.04
#: The trunk target joins a pattern restarted from the measured COM over this time, s.
REPLAN_BLEND_S = 0.15
#: Capture steps per push, at most.
MAX_RECOVERY_STEPS = 4
#: Double support after a capture step (the weight moves over the new sole), s.
RECOVERY_DS_S = 0.45
#: The double support planned after a push's first capture step from behind (its capture-point
#: error within BEHIND_CONE_DEG of the walk's direction) starts its ZMP reference at the tracked
#: capture point, projected on the way from the old sole to the new one and at most LANDING_ZMP_MAX
#: of that way (not on the old sole). Pushed from behind the error points within 6 deg of the walk
#: on the map, pushed at +-45 deg 24-29 deg off it (with 30 deg, -45 deg at 2.0 s fell from
#: 0.33 m/s where it took 0.38).
BEHIND_CONE_DEG = 15.0
LANDING_ZMP_MAX = 0.5
#: After a capture step and its double support: stand this long before walking on, s.
PAUSE_AFTER_STEP_S = 0.5
#: Walking on after a capture step, each step moves its sole at most this far sideways (beyond
#: the gait's step width) back toward the walk's original line, m: the feet's midline returns by
#: as much a step (half of it on the first step).
PATH_RETURN_STEP_M = 0.04
#: A capture step lifted from double support on a sole carrying more than this fraction of the
#: weight waits for a weight transfer of TRANSFER_S first, s.
TRANSFER_LOAD = 0.3
TRANSFER_S = 0.08
#: Swing duration of a capture step lifted in double support, before its first solve, s.
MAX_RECOVERY_SWING_S = 0.40
#: Shortest swing of a capture step redirected early in a swing, s.
MIN_RECOVERY_SWING_S = 0.25
#: Step timing adaptation acts on capture steps decided from this fraction of a swing on.
ADJUST_FROM = 0.5
#: ... when the capture-point error's cosine with the step's direction is at least this.
ADJUST_MIN_FORWARD = 0.0
#: Step timing adaptation: the swing lands no sooner than this from now, s ...
MIN_REMAINING_SWING_S = 0.06
#: ... nor faster than this average sole speed over what is left of its way, m/s ...
MAX_SWING_SPEED_MPS = 1.5
#: ... nor later than this past its nominal touchdown, s.
SWING_SLACK_S = 0.05
#: Time constant of the low-pass on the DCM the touchdown is solved from (touchdown impacts), s.
DCM_FILTER_S = 0.02
#: The touchdown is no longer re-solved this close to it, s.
ADJUST_FREEZE_S = 0.03
#: A solved touchdown closer than these to the current one (m, s) leaves the swing as it is.
ADJUST_DEADBAND_M = 0.01
ADJUST_DEADBAND_S = 0.01
#: Fraction of the weight on a swing sole that means it has landed.
TOUCHDOWN_FRACTION = 0.15
#: A swing that meets the floor is taken as landed only past this fraction of its duration.
EARLY_TOUCHDOWN_FROM = 0.4
#: A planned step shorter than this is not cut short when it meets the floor (closing the stance
#: after a capture step, each early touchdown re-planned another closing step and pause), m.
EARLY_TOUCHDOWN_MIN_STEP_M = 0.06
#: The hip torque limit used by the hip strategy, fraction of the joint's limit (per loaded hip).
HIP_TORQUE_USE = 0.9
#: The swing sole centre stays this far to its own side of the stance sole centre, m.
MIN_LATERAL_GAP_M = 0.13
#: A capture step (of a mostly sideways push) wanted more than this inside MIN_LATERAL_GAP_M steps in
#: front of the stance sole instead, m ...
CROSS_TRIGGER_M = 0.02
#: ... at least this far ahead of the stance sole centre (sole length 0.24 m: the soles and the
#: shanks clear) ...
CROSS_FORWARD_M = 0.26
#: ... and at most this far past its centre, m.
CROSS_MAX_M = 0.06
#: A cross-over keeps the legs (thighs, shanks, soles) this far apart along its swing, m ...
LEG_CLEARANCE_M = 0.01
#: ... moved back toward its own side on a grid of this step (bisected) until it does, m.
CLEARANCE_STEP_M = 0.01
