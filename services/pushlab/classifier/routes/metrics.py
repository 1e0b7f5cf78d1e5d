"""``/metrics``: the service's Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from pushlab.classifier.deps import MetricsDep

router = APIRouter(prefix="/metrics", tags=["health"])


@router.get("")
async def prom(metrics: MetricsDep) -> Response:
    body, content_type = metrics.exposition()
    return Response(body, media_type=content_type)
