"""The classifier in the loop: a push model's predicted level chooses the recovery strategy."""

import numpy as np
import pytest

from pushlab.analysis.level_policy import push_level_policy
from pushlab.analysis.model import Model
from pushlab.analysis.model_store import ModelStore
from pushlab.config import PUSH_LEVEL_NAMES
from pushlab.episode.runner import Episode, EpisodeConfig
from pushlab.world.pushes import PushSpec


def _impact_model(**kw) -> Model:
    base = dict(
        id="push-v001-test0000", task="push", created="2026-12-12T00:00:00+00:00", dataset_hash="test",
        all_features=["impact_dv"], features=["impact_dv"], feature_index=[0], mean=[0.0], scale=[1.0],
        centroids=[[0.12], [0.22], [0.33], [0.47]], cluster_labels=list(PUSH_LEVEL_NAMES),
        labels=list(PUSH_LEVEL_NAMES),
    )
    base.update(kw)
    return Model(**base)


def test_policy_loads_a_stored_impact_model_and_predicts_levels(tmp_path):
    ModelStore(tmp_path).save(_impact_model())
    policy = push_level_policy(tmp_path)
    assert [policy(v) for v in (0.1, 0.21, 0.35, 0.6)] == ["low", "medium", "medium-high", "high"]


def test_policy_refuses_a_model_the_loop_cannot_feed(tmp_path):
    ModelStore(tmp_path).save(_impact_model(features=["dwell_outside"], all_features=["dwell_outside"]))
    with pytest.raises(ValueError, match="impact_dv"):
        push_level_policy(tmp_path)
    with pytest.raises(ValueError, match="no push model"):
        push_level_policy(tmp_path / "empty")


def test_the_predicted_level_picks_the_strategy_in_an_episode():
    seen = []

    def medium(impact):
        seen.append(impact)
        return "medium"

    ep = Episode(EpisodeConfig(steps=10, pushes=[PushSpec("low", 2.2)]), push_level_policy=medium)
    r = ep.run()
    t, impact, level = ep.controller.predicted_levels[0]
    assert 2.2 <= t <= 2.3 and level == "medium" and impact == seen[0]
    assert impact == pytest.approx(r.summary()["pushes"][0]["delta_v_mps"], abs=0.06)  # what the robot sensed
    assert r.summary()["pushes"][0]["strategy"] == "hip"  # medium -> hip, though the analytic choice is ankle
    analytic = Episode(EpisodeConfig(steps=10, pushes=[PushSpec("low", 2.2)])).run()
    assert analytic.summary()["pushes"][0]["strategy"] == "ankle"
    assert np.isfinite(impact)


def test_a_strategy_need_model_picks_the_strategy_and_a_fall_asks_for_a_step(tmp_path):
    strategy_model = _impact_model(id="strategy-v001-test0000", task="strategy", centroids=[[0.1], [0.3]],
                                   cluster_labels=["ankle", "fall"], labels=["ankle", "fall"])
    ModelStore(tmp_path).save(strategy_model)
    policy = push_level_policy(tmp_path, task="strategy")
    assert [policy(v) for v in (0.05, 0.5)] == ["ankle", "fall"]
    with pytest.raises(ValueError, match="no push model"):
        push_level_policy(tmp_path)  # the push task has none here
    ep = Episode(EpisodeConfig(steps=10, pushes=[PushSpec("low", 2.2)]), push_level_policy=lambda impact: "fall")
    assert ep.run().summary()["pushes"][0]["strategy"] == "step"  # analytic: ankle (above)
