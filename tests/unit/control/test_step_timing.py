"""Step timing and location from the DCM (``recovery.timing``): the solved touchdown keeps the DCM
offset the walk expects, within the leg's box and the swing's time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab.control.recovery.timing import StepRegion, reference_dcm, solve_step

OMEGA = math.sqrt(9.81 / 0.667)
RIGHT = StepRegion(-0.21, 0.30, 0.13, 0.28, -1.0, 0.06, 0.35)  # a right swing foot, left stance at 0


def _dcm_at_touchdown(xi, u0, remaining):
    return u0 + (xi - u0) * math.exp(OMEGA * remaining)


def test_an_unpushed_dcm_keeps_the_nominal_step_and_time():
    u0, du_nom, b_nom, rem = np.zeros(2), np.array([0.2, -0.18]), np.array([-0.08, 0.08]), 0.2
    xi = u0 + (du_nom + b_nom) * math.exp(-OMEGA * rem)  # exactly the nominal motion
    sol = solve_step(xi, u0, OMEGA, du_nom, rem, b_nom, RIGHT)
    assert np.allclose(sol.target, du_nom, atol=1e-6) and sol.remaining == pytest.approx(rem, abs=1e-6)
    assert np.allclose(sol.offset, b_nom, atol=1e-6)


def test_the_solution_satisfies_the_lipm_touchdown_and_a_forward_push_moves_the_step_forward():
    u0, du_nom, b_nom, rem = np.zeros(2), np.array([0.2, -0.18]), np.array([-0.08, 0.08]), 0.2
    xi = u0 + (du_nom + b_nom) * math.exp(-OMEGA * rem) + np.array([0.03, 0.0])
    sol = solve_step(xi, u0, OMEGA, du_nom, rem, b_nom, RIGHT)
    assert sol.target[0] > du_nom[0] + 0.02
    assert np.allclose(sol.target + sol.offset, _dcm_at_touchdown(xi, u0, sol.remaining))


def test_a_push_beyond_the_reach_lands_at_the_edge_of_the_box_and_sooner():
    u0, du_nom, b_nom, rem = np.zeros(2), np.array([0.2, -0.18]), np.array([-0.08, 0.08]), 0.2
    xi = u0 + (du_nom + b_nom) * math.exp(-OMEGA * rem) + np.array([0.15, 0.0])
    sol = solve_step(xi, u0, OMEGA, du_nom, rem, b_nom, RIGHT)
    assert sol.target[0] == pytest.approx(RIGHT.dx_max)
    assert sol.remaining < rem


def test_an_inward_push_never_crosses_over_and_lands_quickly():
    # a push toward the stance side (+y for a right swing foot): the step stays on its own side
    u0, du_nom, b_nom, rem = np.zeros(2), np.array([0.2, -0.18]), np.array([-0.08, 0.08]), 0.2
    xi = u0 + (du_nom + b_nom) * math.exp(-OMEGA * rem) + np.array([0.0, 0.12])
    sol = solve_step(xi, u0, OMEGA, du_nom, rem, b_nom, RIGHT)
    assert -sol.target[1] == pytest.approx(RIGHT.lateral_min)
    assert sol.remaining == pytest.approx(RIGHT.remaining_min, abs=1e-3)


def test_the_reference_dcm_of_a_held_zmp_is_that_zmp_and_leads_a_moving_one():
    dt = 0.005
    held = np.tile([0.1, 0.0], (400, 1))
    assert np.allclose(reference_dcm(held, 0, dt, OMEGA), [0.1, 0.0])
    ramp = np.column_stack([np.linspace(0.0, 1.0, 400), np.zeros(400)])
    assert reference_dcm(ramp, 100, dt, OMEGA)[0] > ramp[100, 0]
