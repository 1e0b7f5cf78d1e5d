"""Classifier predictions as a stream the recorder logs: ``pushlab/<robot>/prediction``.

The classifier answers queries and publishes nothing, so whoever asks it (the demo, a user's
script) publishes the answer here to get it into the episode's recording. Payload (JSON,
``application/json``)::

    {"schema": "pushlab.prediction/1", "robot": "walker", "episode": "<id>", "task": "push",
     "label": "medium", "model_id": "...", "truth": "medium" | null, "t": <sim time s> | null}

The key and schema live in ``pushlab.transport.keys`` and ``pushlab.transport.messages``.
"""

from __future__ import annotations

import json
from typing import Any

from pushlab.transport.keys import PREDICTION, prediction_key
from pushlab.transport.messages import SCHEMAS

SCHEMA = SCHEMAS[PREDICTION]
__all__ = ["PREDICTION", "SCHEMA", "encode_prediction", "prediction_key"]


def encode_prediction(robot: str, episode: str, task: str, label: str, model_id: str | None = None,
                      truth: str | None = None, t: float | None = None, **extra: Any) -> bytes:
    body = {"schema": SCHEMA, "robot": robot, "episode": episode, "task": task, "label": label,
            "model_id": model_id, "truth": truth, "t": t, **extra}
    return json.dumps(body, separators=(",", ":")).encode()
