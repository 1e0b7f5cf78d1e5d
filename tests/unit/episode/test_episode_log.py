"""The episode log: one typed row per tick (ground truth, readings, the estimate), its columns, the
trajectory hash, the push outcome, and the summary's sensors and estimation scores."""

from __future__ import annotations

import gc
import hashlib
import math
from dataclasses import fields

import numpy as np
import pytest

from pushlab import robot
from pushlab.config import GRAVITY
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.estimation import EstimationScore
from pushlab.episode.log import COLUMN_DTYPES, HASHED_FIELDS, LOG_COLUMNS, EpisodeLogger, LogRow
from pushlab.episode.runner import make_world, run_episode
from pushlab.state import JointCommand, SensorReadings
from pushlab.vocabulary import Region, SensorProfile, Strategy, StrategySet, Support
from pushlab.world.measurement import DeferredMeasurement, ZmpMeasurement, margins
from pushlab.world.truth import GroundTruth

N = robot.NUM_JOINTS


def state(k: int, zmp=(0.0, 0.0)) -> GroundTruth:
    f = 0.001 * k
    return GroundTruth(
        seq=k, t=0.005 * k, q=[f] * N, qd=[-f] * N, base_pos=[f, 0.0, 0.6], base_quat=[1.0, 0.0, 0.0, 0.0],
        base_linvel=[0.0] * 3, base_angvel=[0.0] * 3, com=[f, 0.0, 0.55], com_vel=[0.1, 0.0, 0.0],
        foot_force=[150.0, 150.0], foot_pos=[[0.0, 0.09, 0.0], [0.0, -0.09, 0.0]], foot_yaw=[0.0, 0.0],
        zmp=None if zmp is None else list(zmp), foot_cop=[None, None],
    )


def readings(k: int) -> SensorReadings:
    """Two IMU samples (oldest first) and encoders a little off the truth."""
    f = 0.001 * k
    return SensorReadings(
        seq=k, t=0.005 * k, q=[f + 1e-5] * N, qd=[-f] * N, accel=[[0.1, 0.0, 9.8], [0.2, 0.0, 9.81]],
        gyro=[[0.0, 0.01, 0.0], [0.0, 0.02, 0.0]], ankle_force=[[0.0, 0.0, -140.0]] * 2,
        ankle_torque=[[0.0, 0.0, 0.0]] * 2,
    )


def command(k: int, strategy=Strategy.WALK, recovery_steps=0, steps_completed=1, est_zmp=(0.01, 0.0)) -> JointCommand:
    f = 0.001 * k
    return JointCommand(k, [0.0] * N, [0.0] * N, [1.0] * N, [0.1] * N, [0.0] * N, strategy=strategy,
                        zmp_ref=[0.0, 0.0], support=Support.LEFT, steps_completed=steps_completed,
                        recovery_steps=recovery_steps, est_com=[f + 0.002, 0.0, 0.55], est_com_vel=[0.11, 0.0, 0.0],
                        est_zmp=None if est_zmp is None else list(est_zmp), est_foot_force=[149.0, 151.0])


def meas(margin=0.02, region=Region.COG_PATH) -> ZmpMeasurement:
    return ZmpMeasurement(zmp=[0.0, 0.0], zmp_ref=[0.0, 0.0], support_polygon=[], safe_polygon=[], region=region,
                          margin=margin, safe_margin=None if margin is None else margin - 0.01,
                          capture_point=[0.1, 0.0], cp_margin=margin, com=[0.0, 0.0, 0.55], contact=[True, True])


def test_the_row_is_the_one_list_of_columns():
    assert tuple(f.name for f in fields(LogRow)) == LOG_COLUMNS
    assert len(LOG_COLUMNS) == 28
    assert {"enc_q", "enc_qd", "est_com", "est_com_vel", "est_zmp", "est_foot_force", "est_capture_point"} <= set(
        LOG_COLUMNS)
    logger = EpisodeLogger(EpisodeConfig())
    assert tuple(logger.log()) == LOG_COLUMNS and len(logger) == 0
    logger.record(state(0), readings(0), None, meas())
    assert tuple(logger.log()) == LOG_COLUMNS
    assert {k for k, t in COLUMN_DTYPES.items() if t is str} == {"region", "strategy", "support"}
    assert {k for k, t in COLUMN_DTYPES.items() if t is int} == {"steps_completed", "recovery_steps"}


def test_the_first_row_without_a_command_says_no_value():
    row = LogRow.of(state(0, zmp=None), readings(0), None, meas(margin=None, region=Region.OUTSIDE))
    assert all(math.isnan(v) for v in (*row.zmp, *row.zmp_ref, row.margin, row.safe_margin, row.cp_margin))
    assert all(math.isnan(v) for v in (*row.est_com, *row.est_com_vel, *row.est_zmp, *row.est_foot_force,
                                       *row.est_capture_point))
    assert (row.strategy, row.support, row.steps_completed, row.recovery_steps) == (StrategySet.NONE, "double", 0, 0)
    assert row.region == "outside"


def test_log_arrays_have_their_dtypes_and_shapes():
    logger = EpisodeLogger(EpisodeConfig())
    logger.record(state(0), readings(0), None, meas(), command(1))
    for k in range(1, 5):
        logger.record(state(k), readings(k), command(k, Strategy.HIP), meas(), command(k + 1) if k < 4 else None)
    log = logger.log()
    assert log["q"].shape == (5, N) and log["zmp"].shape == (5, 2) and log["t"].shape == (5,)
    assert log["enc_q"].shape == (5, N) and log["est_com"].shape == log["est_com_vel"].shape == (5, 3)
    assert log["enc_qd"].shape == (5, N)
    assert log["est_zmp"].shape == log["est_foot_force"].shape == log["est_capture_point"].shape == (5, 2)
    assert np.isnan(log["est_com"][-1]).all() and np.isfinite(log["est_com"][:-1]).all()  # the last is unanswered
    assert log["strategy"].dtype.kind == "U" and list(log["strategy"]) == ["none"] + ["hip"] * 4
    assert log["support"][0] == "double" and log["support"][1] == "left"
    assert log["steps_completed"].dtype.kind == "i" and log["margin"].dtype == np.float64


def test_the_trajectory_hash_covers_the_hashed_state_fields_as_float64():
    logger = EpisodeLogger(EpisodeConfig())
    h = hashlib.sha256()
    for k in range(3):
        s = state(k)
        logger.record(s, readings(k), None if k == 0 else command(k), meas(), command(k + 1))
        for name in HASHED_FIELDS:
            h.update(np.asarray(getattr(s, name), dtype=np.float64).tobytes())
    assert logger.trajectory_sha256 == h.hexdigest()


def test_the_hash_read_part_way_is_the_hash_of_the_rows_so_far_and_goes_on_from_there():
    logger, h = EpisodeLogger(EpisodeConfig()), hashlib.sha256()
    for k in range(5):
        s = state(k)
        logger.record(s, readings(k), None, meas(), None)
        for name in HASHED_FIELDS:
            h.update(np.asarray(getattr(s, name), dtype=np.float64).tobytes())
        if k in (1, 2):
            assert logger.trajectory_sha256 == h.hexdigest()
    assert logger.trajectory_sha256 == h.hexdigest()


def test_the_measured_columns_come_from_each_rows_measurement_when_the_log_is_read():
    logger = EpisodeLogger(EpisodeConfig())
    margins = [0.03, None, -0.01]
    for k, margin in enumerate(margins):
        logger.record(state(k), readings(k), None, meas(margin=margin, region=Region.OUTSIDE if margin is None
                                                       else Region.COG_PATH), None)
    log = logger.log()
    assert log["margin"][0] == 0.03 and math.isnan(log["margin"][1]) and log["margin"][2] == -0.01
    assert list(log["region"]) == [Region.COG_PATH, Region.OUTSIDE, Region.COG_PATH]
    logger.record(state(3), readings(3), None, meas(margin=0.04), None)
    assert len(logger) == 4 and len(logger.log()["margin"]) == 4 and logger.log()["margin"][3] == 0.04


def test_a_push_outcome_is_the_strongest_strategy_and_the_capture_steps_after_it():
    cfg = EpisodeConfig(steps=1)
    logger = EpisodeLogger(cfg)
    plan = [Strategy.WALK] * 3 + [Strategy.ANKLE, Strategy.STEP, Strategy.HIP] + [Strategy.WALK] * 4
    logger.record(state(0), readings(0), None, meas())
    for k, strategy in enumerate(plan, 1):
        cmd = command(k, strategy, recovery_steps=int(k >= 5))
        logger.record(state(k), readings(k), cmd, meas(margin=0.05 - 0.01 * k))
    pushes = [{"level": "low", "time_s": 0.0025}, {"level": "low", "time_s": 0.0175}]
    first, second = logger.summary(pushes, fell=False, wall_time_s=0.0)["pushes"]
    assert first["strategy"] == "ankle"  # walking only until the next push: the ankles always act
    assert (first["steps_taken"], first["recovered"]) == (0, True)
    assert (second["strategy"], second["steps_taken"]) == (Strategy.STEP, 1)
    assert second["capture_point_margin_m"] == pytest.approx(0.05 - 0.01 * len(plan))


def test_a_row_keeps_the_truth_the_readings_and_the_estimate_apart():
    truth, read, answer = state(3), readings(3), command(4)
    row = LogRow.of(truth, read, command(3), meas(), answer)
    t = tuple  # a row's vectors are tuples (see test_the_log_holds_nothing_the_garbage_collector_scans)
    assert (row.q, row.com, row.zmp, row.foot_force) == (t(truth.q), t(truth.com), t(truth.zmp), t(truth.foot_force))
    assert row.enc_q == t(read.q) and row.enc_q != row.q and row.enc_qd == t(read.qd)
    assert row.accel == t(read.accel[-1]) and row.gyro == t(read.gyro[-1])  # the newest IMU sample
    assert (row.est_com, row.est_com_vel) == (t(answer.est_com), t(answer.est_com_vel))
    assert (row.est_zmp, row.est_foot_force) == (t(answer.est_zmp), t(answer.est_foot_force))
    (x, y, z), (vx, vy, _) = answer.est_com, answer.est_com_vel
    omega = math.sqrt(GRAVITY / z)
    assert row.est_capture_point == pytest.approx([x + vx / omega, y + vy / omega])  # of the estimate
    no_zmp = LogRow.of(truth, read, command(3), meas(), command(4, est_zmp=None))
    assert all(math.isnan(v) for v in no_zmp.est_zmp)  # no loaded sole: no estimated ZMP


def test_the_log_holds_nothing_the_garbage_collector_scans():
    """An episode keeps a row and a deferred measurement per tick until it ends. Both are tuples of
    numbers, strings and tuples of numbers, which two young collections stop tracking, so a full
    collection does not scan a long episode's log (as lists and objects it did: pauses of 60-150
    ms in a 60 s walk, late commands in a realtime loop)."""
    world, sensed = make_world(EpisodeConfig())
    logger = EpisodeLogger(EpisodeConfig())
    gc.disable()  # all of the log in the youngest generation, then one collection of each young one
    try:
        for k in range(20):
            measured = world.measure()
            assert measured.packed_inputs() is not None  # deferred: its polygons are computed when the log is read
            logger.record(world.truth(), sensed, command(k) if k else None, measured, command(k + 1))
        logger.record(world.truth(), sensed, command(20), meas(), None)  # a measurement already computed
    finally:
        gc.enable()
    gc.collect(0)
    gc.collect(1)
    kept = [*logger._rows, *logger._pending]
    assert len(kept) == 42 and not any(gc.is_tracked(x) for x in kept)
    assert logger.log()["region"][0] == world.measure().region and logger.log()["margin"][-1] == 0.02


def test_a_packed_deferred_measurement_gives_the_same_margins():
    world, _ = make_world(EpisodeConfig())
    measured = world.measure()
    soles, *rest = measured._args
    for kept in (soles, soles[:1]):  # double and single support
        one = DeferredMeasurement(kept, *rest)
        assert DeferredMeasurement.margins_of_packed(one.packed_inputs()) == one.margins() == margins(kept, *rest)
    assert measured.packed_inputs() is not None and measured.region and measured.packed_inputs() is None  # resolved


def test_the_trajectory_hash_is_the_ground_truths_alone():
    a, b = EpisodeLogger(EpisodeConfig()), EpisodeLogger(EpisodeConfig())
    for k in range(3):
        a.record(state(k), readings(k), None, meas(), command(k + 1))
        b.record(state(k), readings(k + 7), None, meas(), None)
    assert a.trajectory_sha256 == b.trajectory_sha256


@pytest.mark.parametrize("sensors", list(SensorProfile))
def test_an_episodes_log_and_summary_carry_the_readings_and_the_estimate(sensors):
    result = run_episode(EpisodeConfig(steps=2, sensors=sensors))
    log, summary = result.log, result.summary()
    est = ("est_com", "est_com_vel", "est_zmp", "est_foot_force", "est_capture_point")
    assert all(np.isfinite(log[k][:-1]).all() for k in est)  # every row but the last was answered
    assert all(np.isnan(log[k][-1]).all() for k in est)  # the last row's readings were not
    q_err, qd_err = log["enc_q"] - log["q"], log["enc_qd"] - log["qd"]
    if sensors == SensorProfile.IDEAL:
        assert not q_err.any() and not qd_err.any()  # exact, no latency
    else:  # quantised and late; the drives' filtered velocity follows the joints'
        assert 0.0 < np.abs(q_err).max() < 0.01
        assert np.sqrt(np.mean(qd_err**2)) < 0.25 * np.sqrt(np.mean(log["qd"] ** 2))
    assert np.abs(log["est_com"][:-1] - log["com"][:-1]).max() < 0.02
    assert summary["sensors"] == sensors
    score = summary["estimation"]
    assert set(score) == {"base_vel_rms_mps", "com_vel_rms_mps", "com_pos_rms_m", "orientation_rms_rad",
                          "tilt_rms_rad"}
    assert all(isinstance(v, float) and 0.0 < v < 0.02 for v in score.values())


def _quat(axis: int, angle: float) -> list[float]:
    q = [math.cos(angle / 2.0), 0.0, 0.0, 0.0]
    q[1 + axis] = math.sin(angle / 2.0)
    return q


def test_the_estimation_score_is_the_rms_of_known_errors():
    score = EstimationScore()
    assert set(score.summary().values()) == {None}  # no tick, no score
    truth = state(0)
    truth.com_vel = [0.0, 0.0, 0.0]

    def est(com_vel, base_vel, com_off, quat) -> JointCommand:
        cmd = command(1)
        cmd.est_com_vel, cmd.est_base_linvel, cmd.est_base_quat = com_vel, base_vel, quat
        cmd.est_com = list(np.add(truth.com, com_off))
        return cmd

    score.add(truth, est([0.03, 0.04, 0.0], [0.0, 0.02, 0.0], [0.001, 0.0, 0.0], _quat(2, 0.02)))  # yaw off
    score.add(truth, est([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.003, 0.0], _quat(0, 0.01)))  # roll off
    out = score.summary()
    assert out["com_vel_rms_mps"] == pytest.approx(math.sqrt(0.05**2 / 2))
    assert out["base_vel_rms_mps"] == pytest.approx(math.sqrt(0.02**2 / 2))
    assert out["com_pos_rms_m"] == pytest.approx(math.sqrt((0.001**2 + 0.003**2) / 2))
    assert out["orientation_rms_rad"] == pytest.approx(math.sqrt((0.02**2 + 0.01**2) / 2))
    assert out["tilt_rms_rad"] == pytest.approx(math.sqrt(0.01**2 / 2))  # yaw is no tilt
    same = EstimationScore()
    same.add(truth, est([0.0] * 3, [0.0] * 3, [0.0] * 3, [-1.0, 0.0, 0.0, 0.0]))  # -q is q
    assert same.summary()["orientation_rms_rad"] == pytest.approx(0.0, abs=1e-7)
