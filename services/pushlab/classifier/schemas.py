"""Request and error schemas of the REST API (the classify body is parsed by hand, for speed,
and only described to OpenAPI), and the error answers each route declares.

Every error the service answers is ``{"detail": reason}`` (:class:`ErrorBody`), request
validation errors included (``api.py`` installs the handler that flattens pydantic's list)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from pushlab.analysis.features import RANKINGS, TASKS
from pushlab.classifier.classify import MAX_VECTORS

#: What each error status means, as published.
ERROR_DESCRIPTIONS: dict[int, str] = {
    400: "the body cannot be decoded (not UTF-8 text)",
    401: "missing or wrong bearer token",
    403: "training and promotion are off (no token is configured)",
    404: "unknown model or job",
    413: "request body larger than the configured limit",
    422: "invalid request (the reason is in 'detail')",
    429: "the training queue is full",
    503: "no model of the task is promoted yet",
}


class ErrorBody(BaseModel):
    detail: str


def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` of a route that can answer these error statuses."""
    return {s: {"model": ErrorBody, "description": ERROR_DESCRIPTIONS[s]} for s in statuses}


# ``POST /v1/models``: train a model of ``task`` on a dataset folder under the server's data root.
# (No docstring: pydantic would publish it as the schema's description.)
class TrainRequest(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")

    task: Literal[TASKS]  # type: ignore[valid-type]  # Literal of the tuple = Literal["gait", "push", "region"]
    dataset: str = Field(min_length=1, max_length=4096)
    test_dataset: str | None = Field(None, min_length=1, max_length=4096)
    ranking: Literal[RANKINGS] = "anova"  # type: ignore[valid-type]
    promote: bool = False  # make the trained model its task's default


_FEATURES = {
    "type": "array", "minItems": 1, "maxItems": MAX_VECTORS,
    "items": {"type": "array", "minItems": 1, "items": {"type": "number"}},
}
_EPISODES = {
    "type": "array", "minItems": 1,
    "items": {"type": "object", "description": "a dataset row: per-tick arrays"},
}
_COMMON = {"task": {"type": "string", "enum": list(TASKS)}, "model_id": {"type": "string"}}

#: The OpenAPI request body of ``POST /v1/classify``: exactly one of ``features`` or ``episodes``.
CLASSIFY_BODY = {
    "required": True,
    "content": {
        "application/json": {
            "schema": {
                "oneOf": [
                    {"type": "object", "required": ["task", "features"], "additionalProperties": False,
                     "properties": _COMMON | {"features": _FEATURES}},
                    {"type": "object", "required": ["task", "episodes"], "additionalProperties": False,
                     "properties": _COMMON | {"episodes": _EPISODES}},
                ]
            }
        }
    },
}
CLASSIFY_RESPONSES = errors(404, 413, 422, 503)
