"""Request schemas of the REST API (the classify body is parsed by hand, for speed, and only
described to OpenAPI)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel

from pushlab.analysis.features import RANKINGS, TASKS


# ``POST /v1/models``: train a model of ``task`` on a dataset folder of the server. (No docstring:
# pydantic would publish it as the schema's description.)
class TrainRequest(BaseModel):
    task: Literal[TASKS]  # type: ignore[valid-type]  # Literal of the tuple = Literal["gait", "push", "region"]
    dataset: str
    test_dataset: str | None = None
    ranking: Literal[RANKINGS] = "anova"  # type: ignore[valid-type]


#: The OpenAPI request body of ``POST /v1/classify``.
CLASSIFY_BODY = {
    "required": True,
    "content": {
        "application/json": {
            "schema": {
                "type": "object",
                "required": ["task"],
                "properties": {
                    "task": {"type": "string", "enum": list(TASKS)},
                    "model_id": {"type": "string"},
                    "features": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                    "episodes": {
                        "type": "array",
                        "items": {"type": "object", "description": "a dataset row: per-tick arrays"},
                    },
                },
            }
        }
    },
}
