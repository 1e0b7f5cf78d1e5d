"""The Zenoh queryables ``pushlab/classifier/<task>``: the same request and answer as REST."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager

from pushlab.analysis.features import TASKS
from pushlab.classifier.classify import SCHEMA, ClassifyError, classify
from pushlab.classifier.limits import MAX_JSON_DEPTH, json_depth
from pushlab.classifier.metrics import ServiceMetrics
from pushlab.classifier.registry import ModelRegistry
from pushlab.transport import codec
from pushlab.transport.keys import classifier_key


def _handler(task: str, registry: ModelRegistry, max_body: int, max_depth: int, metrics: ServiceMetrics | None):
    import zenoh

    def count(status: str) -> None:
        if metrics is not None:
            metrics.zenoh_query(task, status).inc()

    def on_query(query) -> None:
        try:
            raw = query.payload.to_bytes() if query.payload is not None else b"{}"
            if len(raw) > max_body:
                raise ClassifyError(413, f"request larger than {max_body} bytes")
            if json_depth(raw) > max_depth:
                raise ClassifyError(422, f"the JSON payload is nested deeper than {max_depth} levels")
            try:
                body = codec.loads(raw)
            except (ValueError, UnicodeDecodeError, RecursionError):
                raise ClassifyError(422, "the payload is not valid JSON") from None
            if isinstance(body, dict) and body.setdefault("task", task) != task:
                raise ClassifyError(422, f"task {body['task']!r} posted to the {task} queryable")
            out = codec.dumps(classify(body, registry))
            query.reply(query.key_expr, out, encoding=zenoh.Encoding.APPLICATION_JSON)
            count("ok")
        except ClassifyError as exc:
            count(str(exc.status))
            query.reply_err(json.dumps({"schema": SCHEMA, "status": exc.status, "detail": exc.detail}))
        except Exception as exc:  # noqa: BLE001 - a query must always get an answer
            count("500")
            query.reply_err(json.dumps({"schema": SCHEMA, "status": 500, "detail": repr(exc)}))

    return on_query


@contextmanager
def queryables(conf, registry: ModelRegistry, max_body: int, max_depth: int = MAX_JSON_DEPTH,
               metrics: ServiceMetrics | None = None) -> Iterator[object]:
    """Open a session and serve one queryable per task for the life of the context (each query
    counted in ``metrics`` by task and status)."""
    import zenoh

    with zenoh.open(conf) as session:
        qs = [
            session.declare_queryable(classifier_key(t), _handler(t, registry, max_body, max_depth, metrics),
                                      complete=True)
            for t in TASKS
        ]
        try:
            yield session
        finally:
            for q in qs:
                q.undeclare()
