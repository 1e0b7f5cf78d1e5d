"""The episode log: one typed row per tick, its columns, the trajectory hash and the push outcome."""

from __future__ import annotations

import hashlib
import math
from dataclasses import fields

import numpy as np
import pytest

from pushlab import robot
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.log import COLUMN_DTYPES, HASHED_FIELDS, LOG_COLUMNS, EpisodeLogger, LogRow
from pushlab.state import JointCommand, RobotState
from pushlab.vocabulary import Region, Strategy, StrategySet, Support
from pushlab.world.measurement import ZmpMeasurement

N = robot.NUM_JOINTS


def state(k: int, zmp=(0.0, 0.0)) -> RobotState:
    f = 0.001 * k
    return RobotState(
        seq=k, t=0.005 * k, q=[f] * N, qd=[-f] * N, base_pos=[f, 0.0, 0.6], base_quat=[1.0, 0.0, 0.0, 0.0],
        base_linvel=[0.0] * 3, base_angvel=[0.0] * 3, accel=[0.0, 0.0, 9.81], gyro=[0.0] * 3,
        com=[f, 0.0, 0.55], com_vel=[0.1, 0.0, 0.0], foot_force=[150.0, 150.0],
        foot_pos=[[0.0, 0.09, 0.0], [0.0, -0.09, 0.0]], foot_yaw=[0.0, 0.0],
        zmp=None if zmp is None else list(zmp), foot_cop=[None, None],
    )


def command(k: int, strategy=Strategy.WALK, recovery_steps=0, steps_completed=1) -> JointCommand:
    return JointCommand(k, [0.0] * N, [0.0] * N, [1.0] * N, [0.1] * N, [0.0] * N, strategy=strategy,
                        zmp_ref=[0.0, 0.0], support=Support.LEFT, steps_completed=steps_completed,
                        recovery_steps=recovery_steps)


def meas(margin=0.02, region=Region.COG_PATH) -> ZmpMeasurement:
    return ZmpMeasurement(zmp=[0.0, 0.0], zmp_ref=[0.0, 0.0], support_polygon=[], safe_polygon=[], region=region,
                          margin=margin, safe_margin=None if margin is None else margin - 0.01,
                          capture_point=[0.1, 0.0], cp_margin=margin, com=[0.0, 0.0, 0.55], contact=[True, True])


def test_the_row_is_the_one_list_of_columns():
    assert tuple(f.name for f in fields(LogRow)) == LOG_COLUMNS
    assert len(LOG_COLUMNS) == 21
    logger = EpisodeLogger(EpisodeConfig())
    assert tuple(logger.rows) == LOG_COLUMNS
    logger.record(state(0), None, meas())
    assert tuple(logger.log()) == LOG_COLUMNS
    assert {k for k, t in COLUMN_DTYPES.items() if t is str} == {"region", "strategy", "support"}
    assert {k for k, t in COLUMN_DTYPES.items() if t is int} == {"steps_completed", "recovery_steps"}


def test_the_first_row_without_a_command_says_no_value():
    row = LogRow.of(state(0, zmp=None), None, meas(margin=None, region=Region.OUTSIDE))
    assert all(math.isnan(v) for v in (*row.zmp, *row.zmp_ref, row.margin, row.safe_margin, row.cp_margin))
    assert (row.strategy, row.support, row.steps_completed, row.recovery_steps) == (StrategySet.NONE, "double", 0, 0)
    assert row.region == "outside"


def test_log_arrays_have_their_dtypes_and_shapes():
    logger = EpisodeLogger(EpisodeConfig())
    logger.record(state(0), None, meas())
    for k in range(1, 5):
        logger.record(state(k), command(k, Strategy.HIP), meas())
    log = logger.log()
    assert log["q"].shape == (5, N) and log["zmp"].shape == (5, 2) and log["t"].shape == (5,)
    assert log["strategy"].dtype.kind == "U" and list(log["strategy"]) == ["none"] + ["hip"] * 4
    assert log["support"][0] == "double" and log["support"][1] == "left"
    assert log["steps_completed"].dtype.kind == "i" and log["margin"].dtype == np.float64


def test_the_trajectory_hash_covers_the_hashed_state_fields_as_float64():
    logger = EpisodeLogger(EpisodeConfig())
    h = hashlib.sha256()
    for k in range(3):
        s = state(k)
        logger.record(s, None if k == 0 else command(k), meas())
        for name in HASHED_FIELDS:
            h.update(np.asarray(getattr(s, name), dtype=np.float64).tobytes())
    assert logger.trajectory_sha256 == h.hexdigest()


def test_a_push_outcome_is_the_strongest_strategy_and_the_capture_steps_after_it():
    cfg = EpisodeConfig(steps=1)
    logger = EpisodeLogger(cfg)
    plan = [Strategy.WALK] * 3 + [Strategy.ANKLE, Strategy.STEP, Strategy.HIP] + [Strategy.WALK] * 4
    logger.record(state(0), None, meas())
    for k, strategy in enumerate(plan, 1):
        logger.record(state(k), command(k, strategy, recovery_steps=int(k >= 5)), meas(margin=0.05 - 0.01 * k))
    pushes = [{"level": "low", "time_s": 0.0025}, {"level": "low", "time_s": 0.0175}]
    first, second = logger.summary(pushes, fell=False, wall_time_s=0.0)["pushes"]
    assert first["strategy"] == "ankle"  # walking only until the next push: the ankles always act
    assert (first["steps_taken"], first["recovered"]) == (0, True)
    assert (second["strategy"], second["steps_taken"]) == (Strategy.STEP, 1)
    assert second["capture_point_margin_m"] == pytest.approx(0.05 - 0.01 * len(plan))
