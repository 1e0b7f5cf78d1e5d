"""The drift study's pieces: the plan that walks N steps past a push, the trials of a map, the table."""

from __future__ import annotations

from pushlab.analysis.drift import DriftTrial, by_direction, steps_through, trials_of_map
from pushlab.config import GAITS
from pushlab.control.footsteps import FIRST_SHIFT_S, SETTLE_S


def test_the_plan_walks_the_pushs_step_and_n_more():
    period = GAITS["normal"].step_period
    start = SETTLE_S + FIRST_SHIFT_S  # the first step begins here
    assert steps_through("normal", start + 0.01, 10) == 11  # in the first step: it and ten more
    assert steps_through("normal", start + 2.5 * period, 10) == 13  # in the third
    assert steps_through("normal", 0.1, 4) == 5  # before the first step: the first counts as the push's


def test_each_map_cell_with_a_recovered_push_is_one_trial_at_a_fraction_of_its_edge():
    m = {"gait": "normal", "cells": [
        {"direction_deg": 90.0, "phase_s": 2.6, "max_impulse_ns": 10.0},
        {"direction_deg": 0.0, "phase_s": 2.4, "max_impulse_ns": None},  # nothing recovered there
    ]}
    (t,) = trials_of_map(m, 0.8, 10)
    assert t == DriftTrial("normal", 90.0, 2.6, 8.0, steps_through("normal", 2.6, 10))


def test_the_table_reads_only_recovered_pushes():
    rows = [{"direction_deg": 90.0, "recovered": True, "drift_m": -0.03},
            {"direction_deg": 90.0, "recovered": True, "drift_m": 0.01},
            {"direction_deg": 90.0, "recovered": False, "drift_m": 0.5},
            {"direction_deg": 0.0, "recovered": False, "drift_m": 0.0}]
    t = by_direction(rows)
    assert t["90"] == {"recovered": 2, "of": 3, "max_abs_drift_m": 0.03, "median_abs_drift_m": 0.02}
    assert t["0"]["recovered"] == 0 and t["0"]["max_abs_drift_m"] is None
