"""The level policy serves the store's promoted push model, like the classifier service."""

from __future__ import annotations

from pushlab.analysis.level_policy import push_level_policy
from pushlab.analysis.model import Model
from pushlab.analysis.model_store import ModelStore
from pushlab.config import PUSH_LEVEL_NAMES


def _impact_model(model_id: str, created: str, centroids) -> Model:
    return Model(
        id=model_id, task="push", created=created, dataset_hash="test", all_features=["impact_dv"],
        features=["impact_dv"], feature_index=[0], mean=[0.0], scale=[1.0], centroids=centroids,
        cluster_labels=list(PUSH_LEVEL_NAMES), labels=list(PUSH_LEVEL_NAMES),
    )


def test_the_promoted_model_wins_over_the_newest(tmp_path):
    store = ModelStore(tmp_path)
    old = _impact_model("push-v001-old", "2026-12-01T00:00:00+00:00", [[0.1], [0.2], [0.3], [0.4]])
    new = _impact_model("push-v002-new", "2026-12-02T00:00:00+00:00", [[1.0], [2.0], [3.0], [4.0]])
    store.save(old)
    store.save(new)
    assert push_level_policy(tmp_path).model_id == "push-v002-new"  # nothing promoted: the newest
    store.promote(old)
    policy = push_level_policy(tmp_path)
    assert policy.model_id == "push-v001-old" and policy(0.31) == "medium-high"
    assert push_level_policy(tmp_path, "push-v002-new").model_id == "push-v002-new"  # an explicit id still wins
