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
#: After a capture step and its double support: stand this long before walking on, s.
PAUSE_AFTER_STEP_S = 0.5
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
#: A capture step wanted this far past MIN_LATERAL_GAP_M toward the stance side crosses over in
#: front of the stance sole instead, m ...
CROSS_TRIGGER_M = 0.02
#: ... at least this far ahead of the stance sole centre (sole length 0.24 m: the soles and the
#: shanks clear) ...
CROSS_FORWARD_M = 0.26
#: ... and at most this far past its centre, m.
CROSS_MAX_M = 0.06
#: A cross-over keeps the legs (thighs, shanks, soles) this far apart along its swing, m ...
LEG_CLEARANCE_M = 0.01
#: ... moved back toward its own side this much at a time until it does, m.
CLEARANCE_STEP_M = 0.01

# -- touchdown of a capture step (``recovery.touchdown``) ------------------------------------------
#: The bound on a capture step's touchdown force, times the weight (m g = 308 N): the peak normal
#: force of its landing sole in the 0.2 s after touchdown, held (tests/integration/test_touchdown.py)
#: for the capture steps of 13-16 N s pushes from behind and 7 N s sideways (normal gait, realistic
#: sensing: at most 1.5 m g, were up to 2.8). Harder pushes exceed it, less than before: high ball
#: pushes from behind up to 2.4 m g in the normal gait (were 3.3), up to 2.0 in the crouched gaits
#: (were 3.5), 16 N s at 3.4 s 2.7; 17-19 N s late in a swing, where the re-aimed sole meets the
#: floor within a control tick, 5.1-5.6 m g on the plant (were 5.6-6.2), 1.4-2.0 m g sensed.
TOUCHDOWN_FORCE_BOUND = 1.8
#: Above this sensed force (times m g) the landing leg gives up length (admittance) ...
TOUCHDOWN_YIELD_FROM = 1.2
#: ... its sole target rising this fast per newton above it, m/s / N.
TOUCHDOWN_ADMITTANCE = 1.0e-3
#: The landing speed of a capture step's sole (estimated descent at the floor), m/s; higher up it
#: may descend faster by its height over TOUCHDOWN_APPROACH_S (s).
TOUCHDOWN_SPEED_MPS = 0.15
TOUCHDOWN_APPROACH_S = 0.12
#: The sole's target rises at this many times the speed by which it descends faster than allowed,
#: while its sensed force is below this fraction of the weight (on the floor the estimated height
#: drifts: governing it there raised the target by the whole 3 cm and rolled the robot).
TOUCHDOWN_GOVERNOR_GAIN = 2.0
TOUCHDOWN_CONTACT = 0.3
#: The landing sole's target rises at most this fast (m/s), by at most this much (m); the rise
#: leaks away with this time constant while neither loop pushes it, s.
TOUCHDOWN_MAX_RISE_MPS = 1.0
TOUCHDOWN_MAX_YIELD_M = 0.02
TOUCHDOWN_LEAK_S = 0.15
#: After the capture swing's end, and after its sole is down (estimated below TOUCHDOWN_AIRBORNE_M,
#: m, or TOUCHDOWN_AIRBORNE_S after the end, s), the landing leg is compliant this long (s), its
#: knee, hip pitch and ankle pitch at this fraction of their stiffness.
TOUCHDOWN_AIRBORNE_M = 0.003
TOUCHDOWN_AIRBORNE_S = 0.2
TOUCHDOWN_COMPLIANT_S = 0.15
TOUCHDOWN_KP_SCALE = 0.3
#: ... from this fraction of the capture swing on (servo damping makes the leg's impact mass), and
#: back to full over this time after the compliant phase, s.
TOUCHDOWN_SOFT_FROM = 0.5
TOUCHDOWN_RESTIFFEN_S = 0.1
