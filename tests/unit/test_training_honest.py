"""Training reports K-means honestly: held-out accuracy after the Hungarian map with ARI and NMI,
supervised ceilings, a label-free feature selection beside the ANOVA one, and a learning curve
(synthetic episodes whose push size sets the class; the integration tests train on real ones)."""

from __future__ import annotations

import numpy as np
import pytest

from pushlab.analysis import training
from pushlab.analysis.dataset import store
from tests.unit.test_dataset_features import synthetic_row

LEVELS = ("low", "medium", "medium-high", "high")


@pytest.fixture(scope="module")
def push_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("push")
    rng = np.random.default_rng(0)
    for i in range(32):
        level = LEVELS[i % 4]
        row = synthetic_row(i, spike_at=460 + (i % 7))  # after the detector arms
        scale = (1.0 + 1.5 * (i % 4)) * (1.0 + 0.05 * rng.standard_normal())  # the class sets the jump
        row["com_vel_x"] = np.asarray(row["com_vel_x"]) * scale
        row.update(push_level=level)
        store.write_row(root, row)
    (root / "trials" / "trial-abc.parquet").write_bytes(b"not ours")
    return root


def test_training_reports_held_out_scores_ceilings_selections_and_a_learning_curve(push_dataset, tmp_path):
    curve = tmp_path / "curve.png"
    model, path = training.train("push", push_dataset, models=tmp_path / "models", curve_png=curve)
    m = model.metrics
    held = m["held_out"]
    assert held["n"] == m["n_test"] == 8 and {"accuracy", "ari", "nmi"} <= held.keys()
    assert held["accuracy"] > 0.9 and held["ari"] > 0.7  # the jump separates the classes
    assert "supervised" in m["selection"]
    refs = m["references"]
    for name in ("logistic_regression", "hist_gradient_boosting", "kmeans_laplacian_selected"):
        assert refs[name]["accuracy"] is not None and {"ari", "nmi"} <= refs[name].keys(), name
    assert refs["majority_class"]["accuracy"] == 0.25  # balanced classes: the floor
    assert refs["hist_gradient_boosting"]["accuracy"] > 0.5  # small leaves: it splits two dozen episodes
    assert "no labels" in refs["kmeans_laplacian_selected"]["selection"]
    sizes = [p["n_train"] for p in m["learning_curve"]]
    assert sizes == sorted(sizes) and sizes[-1] == m["n_train"] == 24 and sizes[0] < 10
    assert curve.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (path / training.LEARNING_CURVE_PNG).read_bytes() == curve.read_bytes()
    assert model.meta["ignored_files"] == {str(push_dataset): ["trials/trial-abc.parquet"]}


def test_laplacian_score_needs_no_labels_and_prefers_structure():
    rng = np.random.default_rng(0)
    groups = np.repeat([0.0, 5.0], 30)
    X = np.c_[rng.standard_normal(60), groups + 0.3 * rng.standard_normal(60), np.ones(60)]
    s = training.laplacian_scores(X)
    assert s[1] < s[0] and s[2] == np.inf  # the clustered feature first, the constant one last
    idx, sweep = training.choose_unsupervised(X, 2, seed=0)
    assert idx[0] == 1 and all("silhouette" in p for p in sweep)


def test_a_label_the_dataset_lacks_is_refused(push_dataset):
    with pytest.raises(ValueError, match="strategy_need"):  # synthetic rows carry no strategy_need
        training.train("strategy", push_dataset)


def test_fixed_features_skip_the_selection(push_dataset):
    model, _ = training.train("push", push_dataset, features=["push_impulse"])
    assert model.features == ["push_impulse"] and model.metrics["k_sweep"] == []
    assert model.metrics["selection"].startswith("fixed")
    assert model.metrics["held_out"]["accuracy"] > 0.9  # the impulse alone separates these pushes
    for bad in (["not_a_feature"], [], ["push_impulse", "push_impulse"]):
        with pytest.raises(ValueError, match="unknown features"):
            training.train("push", push_dataset, features=bad)


def test_region_labels_from_another_push_detector_are_refused(tmp_path):
    from pushlab.analysis import features as F

    store.atomic_write_json(tmp_path / store.MANIFEST, {"kind": "push", "seed": 1, "status": "complete"})
    with pytest.raises(ValueError, match="push detector"):
        training.check_detector("region", tmp_path)  # written before the manifest named its detector
    training.check_detector("push", tmp_path)  # push-level labels do not count from the detection
    store.atomic_write_json(tmp_path / store.MANIFEST, {"kind": "push", "seed": 1, "push_detector": F.PUSH_DETECTOR})
    training.check_detector("region", tmp_path)
