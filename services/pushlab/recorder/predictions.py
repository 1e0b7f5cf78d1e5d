"""Classifier predictions as a stream the recorder logs: ``pushlab/<robot>/prediction``.

The classifier answers queries and publishes nothing, so whoever asks it (the demo, a user's
script) publishes the answer here to get it into the episode's recording. Payload (JSON,
``application/json``)::

    {"schema": "pushlab.prediction/1", "robot": "walker", "episode": "<id>", "task": "push",
     "label": "medium", "model_id": "...", "truth": "medium" | null, "t": <sim time s> | null}

The key lives in ``pushlab.transport.keys``, the schema and ``PredictionMsg`` in
``pushlab.transport.messages``.
"""

from __future__ import annotations

from typing import Any

from pushlab.transport.keys import PREDICTION, prediction_key
from pushlab.transport.messages import SCHEMAS, encode

SCHEMA = SCHEMAS[PREDICTION]
__all__ = ["PREDICTION", "SCHEMA", "encode_prediction", "prediction_key"]


def encode_prediction(robot: str, episode: str, task: str, label: str, model_id: str | None = None,
                      truth: str | None = None, t: float | None = None, **extra: Any) -> bytes:
    """A ``PredictionMsg`` payload (the recorder decodes it with ``decode_stream``)."""
    body = {"episode": episode, "task": task, "label": label, "model_id": model_id, "truth": truth, "t": t, **extra}
    return encode(PREDICTION, body, robot)
