"""The classifier in the control loop: a trained model as the controller's strategy policy.

``push_level_policy(models_dir, task=...)`` returns a function from the sensed impact to a push
level (a ``push`` model) or a strategy need (a ``strategy`` model), for
``WalkingOptions.push_level_policy``; the supervisor turns either into a strategy
(``recovery.supervisor.LEVEL_STRATEGY`` / ``NEED_STRATEGY``). It needs a model whose selected
features are exactly ``["impact_dv"]`` (``pushlab train --features impact_dv``): the controller
cannot compute the post-push window features mid-push. In the loop the impact is the estimated
COM velocity now minus just before the controller's own detector fired, taken when the push is
over (for a ball, about 30 ms after it starts; a 50 ms push, later); the feature ``impact_dv``
of the datasets is the same difference over 30 ms from the features' detector. Without a
``model_id`` it uses the store's promoted model of the task (``pushlab promote``, the one the
classifier service serves), and the task's newest model only when none is promoted.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from pathlib import Path

from pushlab.analysis.model import Model
from pushlab.analysis.model_store import ModelStore, latest_by_task
from pushlab.analysis.options import DEFAULT_POLICY_TASK, POLICY_TASKS

IMPACT_FEATURE = "impact_dv"


def policy_model(models_dir: str | os.PathLike, model_id: str | None = None,
                 task: str = DEFAULT_POLICY_TASK) -> Model:
    """The model a policy would use (ValueError if there is none the loop can feed)."""
    if task not in POLICY_TASKS:
        raise ValueError(f"a policy comes from a {' or '.join(POLICY_TASKS)} model, not {task!r}")
    store = ModelStore(models_dir)
    promoted = store.promoted().get(task)
    if model_id is not None or promoted is not None:
        model = store.load(model_id or promoted)
    else:
        latest = latest_by_task(store.load_all())
        if task not in latest:
            raise ValueError(f"no {task} model in {os.fspath(models_dir)!r}: train one with "
                             f"`pushlab train --task {task} --features {IMPACT_FEATURE}`")
        model = latest[task]
    if model.task != task or list(model.features) != [IMPACT_FEATURE]:
        raise ValueError(
            f"model {model.id} ({model.task}) uses {list(model.features)}; a {task} policy needs a {task} model "
            f"and the controller can sense only {IMPACT_FEATURE!r} in the loop"
        )
    return model


def push_level_policy(models_dir: str | os.PathLike, model_id: str | None = None,
                      task: str = DEFAULT_POLICY_TASK) -> Callable[[float], str]:
    model = policy_model(models_dir, model_id, task)

    def predict(impact_mps: float) -> str:
        return model.predict_rows([[float(impact_mps)]])[0][0]

    predict.model_id = model.id  # type: ignore[attr-defined]
    return predict


def pinned(models_dir: str | os.PathLike, task: str = DEFAULT_POLICY_TASK) -> tuple[str, str, str]:
    """``(absolute models folder, task, model id)``: the model resolved once, so that every
    worker of a sweep loads the same one (``cached_policy``)."""
    model = policy_model(models_dir, None, task)
    return str(Path(models_dir).resolve()), task, model.id


@functools.lru_cache(maxsize=4)
def cached_policy(models_dir: str, task: str, model_id: str) -> Callable[[float], str]:
    """``push_level_policy`` of one pinned model, loaded once per process (a map's worker runs
    many trials)."""
    return push_level_policy(models_dir, model_id, task)
