"""Features, labels, trial conditions and the Parquet store on small synthetic episodes (the
integration test runs the same code on real simulated episodes)."""

from __future__ import annotations

import numpy as np
import pytest

from pushlab.analysis import features as F
from pushlab.analysis.dataset import store
from pushlab.analysis.dataset.conditions import draw_trials
from pushlab.analysis.dataset.labels import region_label
from pushlab.analysis.dataset.schema import FLOAT_TICK_COLUMNS, row_to_jsonable, tick_columns_from_log

T = 600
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


def synthetic_row(index: int = 0, **kw) -> dict:
    row = tick_columns_from_log(synthetic_log(index, **kw))
    row.update(trial=index, seed=1000 + index, kind="push", gait="normal", speed=0.3, steps=6, control_hz=200,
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
    row = row_to_jsonable(synthetic_row(spike_at=300))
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


def test_ranking_prefers_the_separating_feature():
    rng = np.random.default_rng(0)
    y = np.repeat(["a", "b"], 20)
    X = rng.standard_normal((40, 3))
    X[:, 1] += (y == "b") * 5
    X[:, 2] = 1.0
    for method in F.RANKINGS:
        s = F.rank_features(X, y, method)
        assert F.select_top(s, 1)[0] == 1 and s[2] == 0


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
