"""Querying the classifier over Zenoh from another process (e.g. inside a control loop)."""

from __future__ import annotations

import json
from typing import Any

from pushlab.transport.keys import classifier_key


class ClassifierError(RuntimeError):
    def __init__(self, status: int, detail: str):
        super().__init__(f"{status}: {detail}")
        self.status = status
        self.detail = detail


def query(session, task: str, body: dict[str, Any], timeout: float = 1.0) -> dict[str, Any]:
    """Send one classify request to ``pushlab/classifier/<task>``; the reply's JSON, or raise
    :class:`ClassifierError` (the service's status and reason; 504 when nobody answers)."""
    import zenoh

    replies = session.get(
        classifier_key(task), payload=json.dumps(body), encoding=zenoh.Encoding.APPLICATION_JSON, timeout=timeout
    )
    for r in replies:
        if r.ok is not None:
            return json.loads(r.ok.payload.to_bytes())
        raise _error_of(r.err.payload.to_bytes(), task)
    raise ClassifierError(504, f"no classifier answered on {classifier_key(task)}")


def _error_of(raw: bytes, task: str) -> ClassifierError:
    """The service's error reply (JSON ``{status, detail}``), or Zenoh's own (plain text, e.g.
    ``Timeout`` when the query's time ran out before the service answered)."""
    try:
        err = json.loads(raw)
    except ValueError:
        err = None
    if isinstance(err, dict):
        return ClassifierError(int(err.get("status", 500)), str(err.get("detail")))
    text = raw[:200].decode("utf-8", "replace")
    status = 504 if "timeout" in text.lower() else 502
    return ClassifierError(status, f"{text or 'an empty error'} (no answer from {classifier_key(task)})")
