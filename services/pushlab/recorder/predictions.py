"""Classifier predictions as a stream the recorder logs: ``pushlab/<robot>/prediction``.

The classifier answers queries and publishes nothing, so whoever asks it (the demo, a user's
script) publishes the answer here to get it into the episode's recording. Payload (JSON,
``application/json``)::

    {"schema": "pushlab.prediction/1", "robot": "walker", "episode": "<id>", "task": "push",
     "label": "medium", "model_id": "...", "truth": "medium" | null, "t": <sim time s> | null}

TODO(issue 4): move ``PREDICTION`` into ``pushlab.keys.STREAMS`` (with ``prediction_key``) and the
schema into ``pushlab.messages.KINDS``; until then they are defined here, once.
"""

from __future__ import annotations

import json
from typing import Any

from pushlab import keys

PREDICTION = "prediction"
SCHEMA = f"pushlab.{PREDICTION}/1"


def prediction_key(robot: str) -> str:
    """``pushlab/<robot>/prediction`` (``*`` for every robot)."""
    if robot != "*":
        keys.check_robot_id(robot)
    return f"{keys.PREFIX}/{robot}/{PREDICTION}"


def encode_prediction(robot: str, episode: str, task: str, label: str, model_id: str | None = None,
                      truth: str | None = None, t: float | None = None, **extra: Any) -> bytes:
    body = {"schema": SCHEMA, "robot": robot, "episode": episode, "task": task, "label": label,
            "model_id": model_id, "truth": truth, "t": t, **extra}
    return json.dumps(body, separators=(",", ":")).encode()
