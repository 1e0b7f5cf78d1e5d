"""The walking stabilizer's ankle (CoP) and weight-split feedback."""

import numpy as np
import pytest

from pushlab.control.stabilizer import Stabilizer, StabilizerGains

DT = 0.005
CENTRES = {"left": np.array([0.0, 0.09]), "right": np.array([0.0, -0.09])}


def _run(ticks: int, **kwargs) -> Stabilizer:
    stab = Stabilizer(StabilizerGains(), DT)
    # both soles loaded evenly, each CoP 5 cm ahead of its centre and 2 cm outward
    cops = [[0.05, 0.11], [0.05, -0.11]]
    for _ in range(ticks):
        stab.update(cops, [150.0, 150.0], CENTRES, 0.5, True, **kwargs)
    return stab


def test_double_support_leaves_the_ankles_alone_by_default():
    stab = _run(40)
    assert all(v == 0.0 for v in (*stab.pitch.values(), *stab.roll.values()))


def test_double_support_ankle_gain_turns_each_sole_toward_its_centre():
    stab = _run(40, ankle_gain_double=1.0)
    # CoP ahead of the centre: toe up (negative pitch); CoP outward: the outer edge comes up
    assert stab.pitch["left"] < 0.0 and stab.pitch["right"] < 0.0
    assert stab.roll["left"] > 0.0 and stab.roll["right"] < 0.0
    assert stab.pitch["left"] == pytest.approx(stab.pitch["right"])
    # a leaky integrator: bounded by gain * error * leak time
    assert abs(stab.pitch["left"]) < 1.0 * 0.05 * StabilizerGains().ankle_leak_s
