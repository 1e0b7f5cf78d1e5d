"""Cluster -> label mapping, nearest-centroid prediction, the model store and classify errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pushlab.analysis.mapping import confusion, hungarian_map
from pushlab.analysis.model import Model
from pushlab.analysis.model_store import ModelStore, latest_by_task
from pushlab.classifier.classify import ClassifyError, classify
from pushlab.classifier.registry import ModelRegistry


def make_model(mid="gait-v001-abc", created="2026-01-01T00:00:00.000+00:00", task="gait") -> Model:
    return Model(
        id=mid, task=task, created=created, dataset_hash="h", all_features=["a", "b", "c"],
        features=["c", "a"], feature_index=[2, 0], mean=[1.0, 0.0], scale=[2.0, 1.0],
        centroids=[[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]], cluster_labels=["x", "y", "z"],
        labels=["x", "y", "z"],
        metrics={"held_out": {"accuracy": 1.0}},
    )


def test_hungarian_recovers_a_permutation():
    y = np.array(["a", "b", "c"] * 10, dtype=object)
    clusters = np.array([2, 0, 1] * 10)
    assert hungarian_map(clusters, y, 3, ["a", "b", "c"]) == ["b", "c", "a"]
    noisy = clusters.copy()
    noisy[:3] = 0
    assert hungarian_map(noisy, y, 3, ["a", "b", "c"]) == ["b", "c", "a"]
    assert confusion(["a", "b", "b"], ["a", "a", "b"], ["a", "b"]) == [[1, 0], [1, 1]]


def test_nearest_centroid_matches_brute_force_and_sklearn():
    from sklearn.cluster import KMeans

    rng = np.random.default_rng(1)
    Z = np.r_[rng.normal(0, 1, (30, 2)), rng.normal(6, 1, (30, 2)), rng.normal((0, 6), 1, (30, 2))]
    km = KMeans(3, n_init=3, random_state=0).fit(Z)
    m = make_model()
    m.mean, m.scale, m.centroids = np.zeros(2), np.ones(2), km.cluster_centers_
    m.__post_init__()
    p = m.predict(Z)
    np.testing.assert_array_equal(p["cluster"], km.predict(Z))
    brute = np.linalg.norm(Z[:, None] - km.cluster_centers_[None], axis=2)
    np.testing.assert_allclose(p["distances"], brute, atol=1e-9)
    assert (p["margin"] >= 0).all()


def test_full_and_selected_vectors_agree():
    m = make_model()
    full = np.array([[7.0, 9.0, 1.0]])  # a=7, c=1 -> selected (c, a) = (1, 7)
    a, b = m.predict(full), m.predict(full[:, [2, 0]])
    assert a["cluster"][0] == b["cluster"][0] == 2  # scaled z = ((1 - 1) / 2, 7) is nearest (0, 3)
    with pytest.raises(ValueError, match="must have 2 values"):
        m.predict(np.ones((1, 4)))


def test_store_roundtrip_without_pickle(tmp_path):
    s = ModelStore(tmp_path)
    s.save(make_model())
    s.save(make_model("gait-v002-def", "2026-01-02T00:00:00.000+00:00"))
    with pytest.raises(FileExistsError):
        s.save(make_model())
    assert s.ids() == ["gait-v001-abc", "gait-v002-def"] and s.count("gait") == 2
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    m = s.load("gait-v001-abc")
    with np.load(tmp_path / "gait-v001-abc" / "arrays.npz", allow_pickle=False) as z:
        assert set(z.files) == {"feature_index", "mean", "scale", "centroids"}
    assert json.loads((tmp_path / "gait-v001-abc" / "model.json").read_text())["format"] == 1
    np.testing.assert_array_equal(m.centroids, make_model().centroids)
    assert m.info() == make_model().info()
    assert latest_by_task(s.load_all())["gait"].id == "gait-v002-def"
    with pytest.raises(KeyError):
        s.load("../etc")


def test_classify_request_errors(tmp_path):
    reg = ModelRegistry(ModelStore(tmp_path))
    with pytest.raises(ClassifyError) as e:
        classify({"task": "gait", "features": [[0, 0]]}, reg)
    assert e.value.status == 503
    ModelStore(tmp_path).save(make_model())
    reg.reload()
    with pytest.raises(ClassifyError) as e:  # saved is not promoted
        classify({"task": "gait", "features": [[0, 0]]}, reg)
    assert e.value.status == 503 and "promoted" in e.value.detail
    reg.promote("gait-v001-abc")
    out = classify({"task": "gait", "features": [[1.0, 0.0], [7.0, 0.0]]}, reg)
    assert [p["label"] for p in out["predictions"]] == ["x", "y"]
    assert out["predictions"][0]["model_id"] == "gait-v001-abc"
    cases = [
        ({"task": "walk", "features": [[0, 0]]}, 422, "unknown task"),
        ({"task": "gait", "model_id": "nope", "features": [[0, 0]]}, 404, "unknown model"),
        ({"task": "gait", "features": [[0, 0, 0, 0]]}, 422, "must have 2 values"),
        ({"task": "gait", "features": [[0, 0], [0]]}, 422, "same"),
        ({"task": "gait", "features": [[float("nan"), 0]]}, 422, "NaN"),
        ({"task": "gait", "features": []}, 422, "non-empty"),
        ({"task": "gait", "episodes": []}, 422, "non-empty"),
        ({"task": "gait", "episodes": [{}]}, 422, "episode 0: missing"),
        ({"task": "gait"}, 422, "exactly one"),
        ([1, 2], 422, "object"),
    ]
    for body, status, text in cases:
        with pytest.raises(ClassifyError) as e:
            classify(body, reg)
        assert e.value.status == status and text in e.value.detail, body


def test_single_vector_path_matches_numpy(tmp_path):
    rng = np.random.default_rng(3)
    m = make_model()
    X = rng.normal(0, 3, (8, 3))
    fast = m.predict_rows(X.tolist())
    slow = m.predict(X)
    for i, (lab, c, d, g) in enumerate(fast):
        assert lab == slow["label"][i] and c == slow["cluster"][i]
        np.testing.assert_allclose(d, slow["distances"][i], rtol=1e-12)
        assert g == pytest.approx(slow["margin"][i], rel=1e-12)
    ModelStore(tmp_path).save(m)
    reg = ModelRegistry(ModelStore(tmp_path))
    reg.reload()
    reg.promote(m.id)
    small = classify({"task": "gait", "features": X[:2].tolist()}, reg)
    big = classify({"task": "gait", "features": X.tolist() * 2}, reg)  # 16 vectors: numpy path
    assert small["predictions"] == big["predictions"][:2] or all(
        a["label"] == b["label"] for a, b in zip(small["predictions"], big["predictions"], strict=False)
    )


def test_held_out_split_is_by_seed_and_stratified():
    from pushlab.analysis.training import clustered_classes, split_by_seed

    rows = [{"seed": 100 - i, "push_level": ("low", "high")[i % 2]} for i in range(16)]
    s = split_by_seed(rows, "push_level", every=4)
    assert len(s.test) == 4 and {r["push_level"] for r in s.test} == {"low", "high"}
    assert not {r["seed"] for r in s.test} & {r["seed"] for r in s.train}
    y = np.array(["a"] * 18 + ["b"] * 1 + ["c"] * 3)
    assert clustered_classes(y) == ["a", "c"]  # "b" is one row of 22: no cluster of its own
