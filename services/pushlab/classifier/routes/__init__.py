"""The REST API, one router per resource: classify, models (and their training jobs), health
probes, metrics."""

from __future__ import annotations

from fastapi import APIRouter

from pushlab.classifier.routes import classify, health, jobs, metrics, models

#: Included into the app one by one, in this order (the order of the OpenAPI paths).
ROUTERS: tuple[APIRouter, ...] = (classify.router, models.router, jobs.router, health.router, metrics.router)
