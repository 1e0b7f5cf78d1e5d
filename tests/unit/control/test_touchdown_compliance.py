"""The compliant touchdown of a capture step on its own: the landing-speed governor, the
force-limiting admittance, the compliant gains and their return."""

from __future__ import annotations

import numpy as np
import pytest

from pushlab.control.footsteps import Phase
from pushlab.control.recovery.touchdown import TouchdownCompliance
from pushlab.control.tuning import (
    TOUCHDOWN_ADMITTANCE,
    TOUCHDOWN_APPROACH_S,
    TOUCHDOWN_COMPLIANT_S,
    TOUCHDOWN_CONTACT,
    TOUCHDOWN_GOVERNOR_GAIN,
    TOUCHDOWN_KP_SCALE,
    TOUCHDOWN_MAX_RISE_MPS,
    TOUCHDOWN_RESTIFFEN_S,
    TOUCHDOWN_SOFT_FROM,
    TOUCHDOWN_SPEED_MPS,
    TOUCHDOWN_YIELD_FROM,
)

DT = 0.005
WEIGHT = 300.0
XY = np.zeros(2)


def capture_swing(recovery: bool = True) -> Phase:
    """The right leg swinging from 1.0 to 1.4 s (left stance)."""
    return Phase("single", 1.0, 1.4, XY, XY, stance="left", swing_from=XY, swing_to=XY, recovery=recovery)


DOUBLE = Phase("double", 1.4, 1.85, XY, XY)


def test_a_planned_step_is_left_alone():
    td = TouchdownCompliance(DT, WEIGHT)
    for k in range(40):
        td.tick(1.0 + k * DT, capture_swing(recovery=False), [WEIGHT, 2.0 * WEIGHT], [0.0, 0.05 - 0.001 * k])
    assert td.leg is None and td.dz == 0.0 and td.scale == 1.0


def test_the_governor_raises_a_sole_that_descends_faster_than_allowed_and_only_then():
    td = TouchdownCompliance(DT, WEIGHT)
    ph = capture_swing()
    td.tick(1.30, ph, [WEIGHT, 0.0], [0.0, 0.010])
    td.tick(1.30 + DT, ph, [WEIGHT, 0.0], [0.0, 0.010 - 0.6 * DT])  # 0.6 m/s down at 7 mm
    allowed = TOUCHDOWN_SPEED_MPS + 0.007 / TOUCHDOWN_APPROACH_S
    assert td.leg == "right"
    assert td.dz == pytest.approx(TOUCHDOWN_GOVERNOR_GAIN * (0.6 - allowed) * DT)
    slow = TouchdownCompliance(DT, WEIGHT)
    slow.tick(1.30, ph, [WEIGHT, 0.0], [0.0, 0.010])
    slow.tick(1.30 + DT, ph, [WEIGHT, 0.0], [0.0, 0.010 - 0.1 * DT])  # at the landing speed: no push
    assert slow.dz == 0.0


def test_the_leg_is_soft_late_in_the_swing_and_after_it_then_regains_its_stiffness_gradually():
    td = TouchdownCompliance(DT, WEIGHT)
    ticks = [1.0 + k * DT for k in range(80)]  # the swing, 1.0 to 1.4 s
    scales = []
    for t in ticks:
        td.tick(t, capture_swing(), [WEIGHT, 0.0], [0.0, 0.0])  # the sole near the floor, not descending
        scales.append(td.scale)
    soft = [t >= 1.0 + TOUCHDOWN_SOFT_FROM * 0.4 - 1e-9 for t in ticks]
    assert scales == [TOUCHDOWN_KP_SCALE if s else 1.0 for s in soft]
    t = 1.4
    while t < 1.4 + TOUCHDOWN_COMPLIANT_S - DT / 2:  # landed: soft for the compliant phase
        td.tick(t, DOUBLE, [WEIGHT / 2, WEIGHT / 2], [0.0, 0.0])
        assert td.scale == TOUCHDOWN_KP_SCALE, t
        t += DT
    scales = []
    while td.leg is not None:
        td.tick(t, DOUBLE, [WEIGHT / 2, WEIGHT / 2], [0.0, 0.0])
        scales.append(td.scale)
        t += DT
    assert scales == sorted(scales) and scales[-1] == 1.0
    assert len(scales) == pytest.approx(TOUCHDOWN_RESTIFFEN_S / DT, abs=2)


def test_above_the_yield_force_the_landing_leg_gives_up_length_and_regains_it_below():
    td = TouchdownCompliance(DT, WEIGHT)
    td.tick(1.39, capture_swing(), [WEIGHT, 0.0], [0.0, 0.0])
    over = 100.0
    td.tick(1.40, DOUBLE, [WEIGHT, TOUCHDOWN_YIELD_FROM * WEIGHT + over], [0.0, 0.0])
    assert td.dz == pytest.approx(TOUCHDOWN_ADMITTANCE * over * DT)
    raised = td.dz
    td.tick(1.405, DOUBLE, [WEIGHT, 0.5 * WEIGHT], [0.0, 0.0])
    assert 0.0 < td.dz < raised  # below the yield force the rise leaks away


def test_a_jump_of_the_estimated_sole_height_moves_the_target_at_the_rise_limit_only():
    td = TouchdownCompliance(DT, WEIGHT)
    td.tick(1.30, capture_swing(), [WEIGHT, 0.0], [0.0, 0.03])
    td.tick(1.30 + DT, capture_swing(), [WEIGHT, 0.0], [0.0, 0.0])  # 6 m/s "descent" in one tick
    assert td.dz == pytest.approx(TOUCHDOWN_MAX_RISE_MPS * DT)


def test_a_sole_that_carries_weight_is_not_governed():
    td = TouchdownCompliance(DT, WEIGHT)
    loaded = TOUCHDOWN_CONTACT * WEIGHT + 1.0
    td.tick(1.30, capture_swing(), [WEIGHT, loaded], [0.0, 0.010])
    td.tick(1.30 + DT, capture_swing(), [WEIGHT, loaded], [0.0, 0.010 - 0.6 * DT])  # the estimate drifts down
    assert td.dz == 0.0
