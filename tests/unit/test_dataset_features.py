"""Features, labels, trial conditions and the Parquet store on small synthetic episodes (the
integration test runs the same code on real simulated episodes)."""

from __future__ import annotations

import numpy as np
import pytest

from pushlab.analysis import features as F
from pushlab.analysis.dataset import store
from pushlab.analysis.dataset.conditions import BALL_SPEED_SPAN, TrialSpace, draw_trials, level_of_speed
from pushlab.analysis.dataset.labels import region_label, strategy_need
from pushlab.analysis.dataset.schema import FLOAT_TICK_COLUMNS, row_to_jsonable, tick_columns_from_log

T = 900  # 4.5 s: the push detector arms one gait cycle (1.6 s) after the walk starts at 0.5 s
DT = 1 / 200


def synthetic_log(seed: int = 0, spike_at: int | None = None,
                  truth_spike_at: int | None = None) -> dict[str, np.ndarray]:
    """An episode log with the real log's keys: the sensor (``enc_*``, ``accel``, ``gyro``) and
    estimate (``est_*``) columns the dataset reads, and ground-truth columns (``q``, ``com``, ...)
    that differ from them, so a feature that read ground truth would show."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) * DT
    w = 2 * np.pi / F.CYCLE_S
    q = 0.3 * np.sin(w * t)[:, None] * np.ones(12) + 0.01 * rng.standard_normal((T, 12))
    acc = np.tile([0.0, 0.0, 9.81], (T, 1)) + np.sin(w * t)[:, None]  # periodic "heel strikes"
    com_vel = np.zeros((T, 3))
    if spike_at is not None:  # a ball impact: an acceleration spike and a COM velocity step
        acc[spike_at : spike_at + 3, 0] += 50.0
        com_vel[spike_at + 1 :, 0] += 0.3
    true_com_vel = np.zeros((T, 3))
    if truth_spike_at is not None:
        true_com_vel[truth_spike_at + 1 :, 0] += 0.3
    zmp = 0.01 * rng.standard_normal((T, 2))
    zmp[5] = np.nan  # no contact at one tick
    support = np.array(["left"] * T, dtype=object)
    support[:100] = "double"
    com = np.c_[np.zeros((T, 2)), 0.6 * np.ones(T)]
    return {
        "t": t, "enc_q": q, "enc_qd": np.gradient(q, DT, axis=0), "est_zmp": zmp, "zmp_ref": np.zeros((T, 2)),
        "est_com": com, "est_com_vel": com_vel, "est_capture_point": np.zeros((T, 2)), "accel": acc,
        "gyro": np.zeros((T, 3)),
        "q": q + 1.0, "qd": np.zeros((T, 12)), "zmp": np.zeros((T, 2)), "com": com + 1.0, "com_vel": true_com_vel,
        "capture_point": np.ones((T, 2)),
        "region": np.array(["single_support_safe"] * T, dtype=object),
        "strategy": np.array(["walk"] * T, dtype=object), "support": support,
    }


def synthetic_row(index: int = 0, gait_label: str = "normal", **kw) -> dict:
    row = tick_columns_from_log(synthetic_log(index, **kw))
    row.update(trial=index, seed=1000 + index, kind="push", gait=gait_label, speed=0.3, steps=6, control_hz=200,
               config="{}", push_level="low", region="single_support_safe", impulse=1.0, push_time=2.0,
               phase=0.5, direction=0.0, strategy="ankle", recovered=True, fallen=False, n_ticks=T)
    return row


def test_feature_vectors_match_names():
    row = synthetic_row(spike_at=500)
    for task in F.TASKS:
        x = F.episode_features(task, row)
        assert x.shape == (len(F.feature_names(task)),)
        assert np.isfinite(x).all()


def test_push_detected_from_accelerometer_not_from_labels():
    row = synthetic_row(spike_at=500)
    ep = F.parse_episode(row)
    assert abs(F.detect_push(ep) - 500) <= 1
    assert F.push_features(ep)[F.PUSH_FEATURES.index("impact_dv")] == pytest.approx(0.3)
    row2 = {k: v for k, v in row.items() if k not in ("push_level", "region", "push_time", "impulse")}
    np.testing.assert_array_equal(F.episode_features("push", row), F.episode_features("push", row2))


def test_features_read_the_sensor_and_estimate_columns_never_ground_truth():
    from_estimate = F.parse_episode(synthetic_row(spike_at=500))
    from_truth = F.parse_episode(synthetic_row(truth_spike_at=300))  # a jump only the simulator saw
    assert abs(F.detect_push(from_estimate) - 500) <= 1
    assert F.push_features(from_truth)[F.PUSH_FEATURES.index("impact_dv")] == pytest.approx(0.0)
    row = synthetic_row()
    log = synthetic_log()
    np.testing.assert_array_equal(row["left_knee"], log["enc_q"][:, 3])  # encoders, not the true q (+1 rad)
    assert row["com_z"][0] == pytest.approx(0.6) and row["capture_point_x"][0] == 0.0


@pytest.mark.parametrize(
    "mutate, reason",
    [
        (lambda r: r.pop("left_knee"), "missing"),
        (lambda r: r.__setitem__("left_knee", r["left_knee"][:-1]), "ticks"),
        (lambda r: r["left_knee"].__setitem__(3, np.nan), "NaN or inf"),
        (lambda r: r["zmp_x"].__setitem__(3, np.inf), "NaN or inf"),
        (lambda r: [r.__setitem__(k, np.array([])) for k in FLOAT_TICK_COLUMNS], "empty"),
        (lambda r: r.__setitem__("gait", "moonwalk"), "gait"),
        (lambda r: r.__setitem__("region_ticks", ["x"]), "strings"),
    ],
)
def test_bad_episodes_raise_with_reason(mutate, reason):
    row = synthetic_row()
    mutate(row)
    with pytest.raises(F.EpisodeError, match=reason):
        F.episode_features("push", row)


def test_json_row_with_null_zmp_is_accepted():
    row = row_to_jsonable(synthetic_row(spike_at=460))
    assert row["zmp_x"][5] is None
    assert np.isfinite(F.episode_features("region", row)).all()


def test_region_rule():
    t = np.arange(10) * 0.1
    reg = ["cog_path"] * 4 + ["double_support_safe"] * 6
    assert region_label(t, reg, 0.0) == "double_support_safe"
    assert region_label(t, reg, None) == "double_support_safe"
    assert region_label(t, reg[:3] + ["outside"] + reg[4:], 0.0) == "double_support_safe"  # a brush
    assert region_label(t, ["outside"] * 7 + reg[7:], 0.0) == "outside"
    assert region_label(t, reg, 0.5, fell=True) == "outside"  # fell within the window
    assert region_label(t, reg, 0.0, fell=True) == "outside"


def test_region_is_counted_after_the_features_window_and_outside_means_outside_the_polygon():
    t = np.arange(30) * 0.05
    reg = ["single_support_safe"] * 2 + ["cog_path"] * 28
    # the first 0.1 s after detection (what the features see) does not count
    assert region_label(t, ["single_support_safe"] * 4 + ["cog_path"] * 26, 0.0) == "cog_path"
    assert region_label(t, ["single_support_safe"] * 4 + ["cog_path"] * 26, None) == "cog_path"
    band = reg[:2] + ["outside"] * 16 + reg[18:]  # outside the shrunk polygon ...
    inside = np.full(30, 0.004)  # ... but inside the sole itself: counts for no region
    assert region_label(t, band, 0.0, margin=inside) == "cog_path"
    assert region_label(t, band, 0.0, margin=-inside) == "outside"  # outside the polygon itself
    assert region_label(t, band, 0.0, margin=np.full(30, np.nan)) == "outside"  # no ZMP: no contact
    assert region_label(t, band, 0.0) == "outside"  # without margins: the per-tick region as it is


def test_strategy_need():
    assert strategy_need(True, "step") == "fall"
    assert [strategy_need(False, s) for s in ("ankle", "hip", "step")] == ["ankle", "hip", "step"]
    assert strategy_need(False, "none") == "ankle"  # the walking ankle control alone held it


def _perturbed_after(row: dict, t_end: float, t_start: float | None = None, seed: int = 7) -> dict:
    """``row`` with every sensed float column changed after ``t_end`` (and before ``t_start``),
    the per-tick region and strategy (label sources) changed everywhere, and every label changed."""
    rng = np.random.default_rng(seed)
    out = dict(row)
    t = np.asarray(row["t"])
    mask = t > t_end + 1e-9
    if t_start is not None:
        mask |= t < t_start - 1e-9
    for c in F.SENSED_FLOAT_COLUMNS:
        if c == "t":
            continue
        a = np.array(row[c], dtype=float)
        a[mask] += 5.0 * rng.standard_normal(int(mask.sum()))
        out[c] = a
    out["region_ticks"] = ["outside"] * len(t)
    out["strategy_ticks"] = ["step"] * len(t)
    out.update(push_level="high", region="outside", strategy="step", strategy_need="fall", impulse=99.0,
               push_time=0.1, ball_speed=7.0, phase=1.0, direction=45.0, recovered=False, fallen=True)
    return out


@pytest.mark.parametrize("task", F.TASKS)
def test_no_feature_reads_its_label_or_anything_past_its_window(task):
    """Changing the labels, the label sources and every sensed value after the task's window
    (for gait also before it) leaves the features as they were; changing one inside moves them."""
    row = synthetic_row(spike_at=420, gait_label="crouch2") if task == "gait" else synthetic_row(spike_at=460)
    start, end = F.feature_window(task, row)
    assert end < row["t"][-1] - 0.2  # something lies past the window
    if task in F.EARLY_TASKS:
        assert end == pytest.approx(start + F.EARLY_S, abs=0.006)
    before = F.episode_features(task, row)
    after = F.episode_features(task, _perturbed_after(row, end, start if task == "gait" else None))
    np.testing.assert_array_equal(before, after)
    inside = dict(row)
    k = int(np.searchsorted(row["t"], end)) - 1
    inside["left_knee"] = np.array(row["left_knee"], dtype=float)
    inside["left_knee"][k - 3 : k + 1] += 2.0  # the last ticks of the window: the test can fail
    assert not np.array_equal(F.episode_features(task, inside), before)


def test_gait_features_read_no_command_and_no_com_height():
    row = synthetic_row()
    x = F.episode_features("gait", row)
    other = dict(row, gait="crouch4", speed=0.1, com_z=np.asarray(row["com_z"]) - 0.08)
    np.testing.assert_array_equal(F.episode_features("gait", other), x)
    assert not any(n.startswith(("gait_", "com_z")) or n == "speed" for n in F.GAIT_FEATURES)


def test_gait_window_starts_anywhere_in_the_walk():
    starts = {F.feature_window("gait", dict(synthetic_row(), seed=s))[0] for s in range(20)}
    assert len(starts) > 10 and min(starts) >= 0.5 - 1e-9  # the walk starts at tick 100 (0.5 s)
    for s in range(5):
        a, b = F.feature_window("gait", dict(synthetic_row(), seed=s))
        assert b - a == pytest.approx(F.GAIT_WINDOW_S, abs=0.01)


def test_push_detection_is_causal():
    row = synthetic_row(spike_at=460)
    later = dict(row)
    later["com_vel_x"] = np.array(row["com_vel_x"])
    later["com_vel_x"][700:] += 2.0  # a far larger jump later (a fall) does not move the detected push
    assert F.detect_push(F.parse_episode(later)) == F.detect_push(F.parse_episode(row)) == 460


def test_ranking_prefers_the_separating_feature():
    rng = np.random.default_rng(0)
    y = np.repeat(["a", "b"], 20)
    X = rng.standard_normal((40, 3))
    X[:, 1] += (y == "b") * 5
    X[:, 2] = 1.0
    for method in F.RANKINGS:
        s = F.rank_features(X, y, method)
        assert F.select_top(s, 1)[0] == 1 and s[2] == 0


def test_contiguous_protocol_covers_the_span_in_abutting_bins():
    space = TrialSpace.for_protocol("contiguous")
    trials = draw_trials("push", 4, 200, space)
    speeds = np.array([t.ball_speed for t in trials])
    lo, hi = BALL_SPEED_SPAN
    assert (lo, hi) == (1.5, 7.0) and speeds.min() >= lo and speeds.max() <= hi
    assert np.histogram(speeds, bins=11, range=(lo, hi))[0].min() >= 8  # no gaps: every eleventh is hit
    assert all(level_of_speed(t.ball_speed) == t.push_level for t in trials)
    assert [level_of_speed(v) for v in (1.5, 2.87, 2.88, 4.3, 5.7, 7.0)] == [
        "low", "low", "medium", "medium-high", "high", "high"]
    phases = np.array([t.phase for t in trials])
    assert phases.min() < 0.1 and phases.max() > 1.9 and phases.max() < 2.0  # a whole cycle: two steps
    dirs = np.array([t.direction for t in trials])
    assert np.abs(dirs).max() <= 45.0 and np.abs(dirs).max() > 40.0
    assert all(t.sensors == "realistic" for t in trials)
    gait = draw_trials("gait", 4, 50, space)
    assert min(t.speed for t in gait) < 0.15 and max(t.speed for t in gait) > 0.4
    paper = draw_trials("push", 4, 8)
    assert all(t.ball_speed is None and t.jitter is not None for t in paper)


def test_conditions_are_drawn_from_the_seed():
    a, b, c = draw_trials("push", 1, 8), draw_trials("push", 1, 8), draw_trials("push", 2, 8)
    assert a == b and a != c
    assert [t.push_level for t in a[:4]] == ["low", "medium", "medium-high", "high"]
    assert [t.gait for t in draw_trials("gait", 3, 5)] == list(F.GAIT_NAMES)
    assert len({t.seed for t in a + c}) == 16


def test_store_roundtrip_resume_and_csv(tmp_path):
    rows = [synthetic_row(i) for i in range(3)]
    for r in rows:
        store.write_row(tmp_path, r)
    assert store.done_trials(tmp_path) == {0, 1, 2}
    back = store.read_rows(tmp_path)
    np.testing.assert_array_equal(back[1]["left_knee"], rows[1]["left_knee"])
    assert np.isnan(back[0]["zmp_x"][5]) and back[2]["region_ticks"][0] == "single_support_safe"
    h = store.dataset_hash(tmp_path)
    store.write_row(tmp_path, rows[0])  # rewrite: same content, same hash
    assert store.dataset_hash(tmp_path) == h
    assert not list((tmp_path / "trials").glob(".*"))  # no temporary files left
    n = store.export_csv(tmp_path, tmp_path / "out.csv")
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert n == 3 * T and len(lines) == n + 1
    assert lines[0].startswith("trial,t,left_hip_pitch,left_knee")
    assert lines[0].endswith("zone,gait,push_level,region")


def test_damaged_and_foreign_trial_files(tmp_path):
    for i in range(3):
        store.write_row(tmp_path, synthetic_row(i))
    trials = tmp_path / "trials"
    assert [store.verify_trial(p) for p in store.trial_files(tmp_path)] == [None] * 3
    good = (trials / "trial-000001.parquet").read_bytes()
    (trials / "trial-000001.parquet").write_bytes(good[: len(good) // 2])  # truncated
    assert "unreadable" in store.verify_trial(trials / "trial-000001.parquet")
    (trials / "trial-000002.parquet").write_bytes((trials / "trial-000000.parquet").read_bytes())
    assert store.verify_trial(trials / "trial-000002.parquet") == "holds trial 0"  # a copy under another name
    (trials / "trial-abc.parquet").write_bytes(good)
    (trials / "notes.txt").write_text("x")
    assert store.foreign_files(tmp_path) == ["trials/notes.txt", "trials/trial-abc.parquet"]
    assert store.done_trials(tmp_path) == {0, 1, 2}  # the stray files are not trials


def test_an_old_manifest_name_is_still_read(tmp_path):
    (tmp_path / store.LEGACY_MANIFEST).write_text('{"kind": "push", "seed": 3}')
    assert store.read_manifest(tmp_path)["seed"] == 3
    store.write_manifest(tmp_path, {"kind": "push", "seed": 3, "status": "complete"})
    assert (tmp_path / store.MANIFEST).is_file() and store.read_manifest(tmp_path)["status"] == "complete"


def test_stance_means_read_each_leg_only_while_it_is_the_stance_leg():
    row = synthetic_row()
    support = np.array(row["support_ticks"], dtype=object)
    support[100:] = np.where(np.arange(100, T) // 160 % 2 == 0, "left", "right")  # steps of 0.8 s
    row["support_ticks"] = support.tolist()
    row["left_knee"] = np.where(support == "left", 1.2, 0.1)  # bent in stance, straight in swing
    row["right_knee"] = np.where(support == "right", 1.2, 0.3)
    x = dict(zip(F.GAIT_FEATURES, F.episode_features("gait", row), strict=True))
    assert x["stance_knee_mean"] == pytest.approx(1.2)
    assert x["left_knee_mean"] < 1.0  # the whole-window mean mixes in the swing


@pytest.mark.parametrize("protocol", ["paper", "contiguous"])
def test_every_protocol_pushes_after_the_detector_arms(protocol):
    """The detector arms one gait cycle after the plan's first step starts (``detect_push``); the
    earliest push a protocol can draw (phase 0 of its first push step) is not before that."""
    import dataclasses

    from pushlab.analysis.dataset.episode_row import push_time
    from pushlab.control.footsteps import FIRST_SHIFT_S, SETTLE_S

    space = TrialSpace.for_protocol(protocol)
    trial = draw_trials("push", 5, 1, space)[0]
    earliest = push_time(dataclasses.replace(trial, push_step=min(space.push_step_range), phase=0.0))
    assert earliest >= SETTLE_S + FIRST_SHIFT_S + F.CYCLE_S - 1e-9


def test_the_unexplained_acceleration_of_a_window_is_that_of_the_whole_episode():
    ep = F.parse_episode(synthetic_row(spike_at=500))
    whole = F.unexplained_accel(ep)
    for lo, hi in ((0, 4), (1, 9), (500, 512), (T - 3, T + 5)):
        np.testing.assert_array_equal(F.unexplained_accel(ep, lo, hi), whole[lo:hi])
