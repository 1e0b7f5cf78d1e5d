"""The service's Prometheus metrics, in a registry of its own (one per app), and the ASGI
middleware that counts every request by route, method and status.

A request whose client hung up before its answer was sent counts as ``client_closed`` (nginx
calls it 499), not as a server error."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: The status label of a request whose client went away before the answer.
CLIENT_CLOSED = "client_closed"
#: The route label of a request no route matched (its path is not a label: unbounded).
UNMATCHED = "unmatched"
#: Methods counted by name; any other (a client may send any token) counts as ``other``.
METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS", "TRACE", "CONNECT"})

#: Histogram buckets of the classify handling time, s.
LATENCY_BUCKETS_S: tuple[float, ...] = (1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 0.1, 1.0)


@dataclass
class ServiceMetrics:
    registry: Any  # prometheus_client.CollectorRegistry
    requests: Any  # Counter by status
    latency: Any  # Histogram, s
    predictions: Any  # Counter by task
    models: Any  # Gauge
    http: Any  # Counter by route, method, status
    zenoh: Any  # Counter of Zenoh queries by task and status (``ok`` or the error's code)
    _children: dict = field(default_factory=dict)

    def request(self, status: str):
        """The request counter's child for a status (cached: ``labels()`` takes a lock)."""
        key = ("r", status)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.requests.labels(status)
        return c

    def http_request(self, route: str, method: str, status: str):
        key = ("h", route, method, status)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.http.labels(route, method, status)
        return c

    def zenoh_query(self, task: str, status: str):
        key = ("z", task, status)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.zenoh.labels(task, status)
        return c

    def predicted(self, task: str):
        """The prediction counter's child for a task (cached like :meth:`request`)."""
        key = ("p", task)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.predictions.labels(task)
        return c

    def exposition(self) -> tuple[bytes, str]:
        """The registry in the Prometheus text format, and its content type."""
        from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

        return generate_latest(self.registry), CONTENT_TYPE_LATEST

    @classmethod
    def create(cls) -> ServiceMetrics:
        from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

        reg = CollectorRegistry()
        return cls(
            registry=reg,
            requests=Counter("pushlab_classifier_requests", "classify requests", ["status"], registry=reg),
            latency=Histogram(
                "pushlab_classifier_latency_seconds", "classify handling time", registry=reg,
                buckets=LATENCY_BUCKETS_S,
            ),
            predictions=Counter("pushlab_classifier_predictions", "predictions made", ["task"], registry=reg),
            models=Gauge("pushlab_classifier_models", "models loaded", registry=reg),
            http=Counter("pushlab_classifier_http_requests", "HTTP requests by route template, method and status",
                         ["route", "method", "status"], registry=reg),
            zenoh=Counter("pushlab_classifier_zenoh_queries", "Zenoh classify queries by task and status "
                          "(ok, or the refused query's code: 413 too large, 422 malformed, 503 no model)",
                          ["task", "status"], registry=reg),
        )


class RequestCounter:
    """Pure ASGI middleware: one count per HTTP request in ``metrics.http``."""

    def __init__(self, app, metrics: ServiceMetrics):
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        status: str | None = None
        gone = done = False

        async def watched_receive():
            nonlocal gone
            msg = await receive()
            if msg["type"] == "http.disconnect" and not done:
                gone = True
            return msg

        async def watched_send(msg):
            nonlocal status, gone, done
            if msg["type"] == "http.response.start":
                status = str(msg["status"])
            elif msg["type"] == "http.response.body" and not msg.get("more_body", False):
                done = True
            try:
                await send(msg)
            except OSError:
                gone = True
                raise

        try:
            await self.app(scope, watched_receive, watched_send)
        except BaseException:
            if not gone and status is None:
                status = "500"
            raise
        finally:
            route = scope.get("route")
            label = CLIENT_CLOSED if gone else (status or "500")
            method = scope["method"] if scope["method"] in METHODS else "other"
            self.metrics.http_request(getattr(route, "path", UNMATCHED), method, label).inc()
