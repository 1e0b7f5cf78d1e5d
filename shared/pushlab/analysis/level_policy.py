"""The classifier in the control loop: a trained push model as the controller's level policy.

``push_level_policy(models_dir)`` returns a function from the sensed impact (the horizontal COM
velocity change over the push, m/s; the feature ``impact_dv``) to a push level, for
``WalkingOptions.push_level_policy``. It needs a push model whose selected features are exactly
``["impact_dv"]``: the controller cannot compute the post-push window features mid-push.
Without a ``model_id`` it uses the store's promoted push model (``pushlab promote``, the one the
classifier service serves), and the newest push model only when none is promoted.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from pushlab.analysis.model_store import ModelStore, latest_by_task

IMPACT_FEATURE = "impact_dv"


def push_level_policy(models_dir: str | os.PathLike, model_id: str | None = None) -> Callable[[float], str]:
    store = ModelStore(models_dir)
    promoted = store.promoted().get("push")
    if model_id is not None or promoted is not None:
        model = store.load(model_id or promoted)
    else:
        latest = latest_by_task(store.load_all())
        if "push" not in latest:
            raise ValueError(f"no push model in {os.fspath(models_dir)!r}: train one with `pushlab train --task push`")
        model = latest["push"]
    if model.task != "push" or list(model.features) != [IMPACT_FEATURE]:
        raise ValueError(
            f"model {model.id} uses {list(model.features)}; "
            f"the controller can sense only {IMPACT_FEATURE!r} in the loop"
        )

    def predict(impact_mps: float) -> str:
        return model.predict_rows([[float(impact_mps)]])[0][0]

    predict.model_id = model.id  # type: ignore[attr-defined]
    return predict
