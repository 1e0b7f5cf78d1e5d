"""The service's Prometheus metrics, in a registry of its own (one per app)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: Histogram buckets of the classify handling time, s.
LATENCY_BUCKETS_S: tuple[float, ...] = (1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 0.1, 1.0)


@dataclass
class ServiceMetrics:
    registry: Any  # prometheus_client.CollectorRegistry
    requests: Any  # Counter by status
    latency: Any  # Histogram, s
    predictions: Any  # Counter by task
    models: Any  # Gauge
    _children: dict = field(default_factory=dict)

    def request(self, status: str):
        """The request counter's child for a status (cached: ``labels()`` takes a lock)."""
        key = ("r", status)
        c = self._children.get(key)
        if c is None:
            c = self._children[key] = self.requests.labels(status)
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
        )
