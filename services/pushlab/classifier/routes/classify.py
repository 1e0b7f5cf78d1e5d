"""``POST /v1/classify``: labels for feature vectors or raw episodes (REST edge of
:func:`pushlab.classifier.classify.classify`)."""

from __future__ import annotations

import time

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response
from starlette.requests import ClientDisconnect

from pushlab.classifier.classify import ClassifyError, classify
from pushlab.classifier.deps import MetricsDep, RegistryDep
from pushlab.classifier.metrics import CLIENT_CLOSED
from pushlab.classifier.responses import json_response
from pushlab.classifier.schemas import CLASSIFY_BODY, CLASSIFY_RESPONSES
from pushlab.transport import codec

#: Requests with more episodes than this compute features off the event loop.
INLINE_EPISODES = 1

router = APIRouter(prefix="/v1/classify", tags=["classify"])


@router.post("", openapi_extra={"requestBody": CLASSIFY_BODY}, responses=CLASSIFY_RESPONSES)
async def classify_endpoint(request: Request, registry: RegistryDep, metrics: MetricsDep) -> Response:
    """Predict labels for feature vectors or raw episodes (nearest K-means centroid)."""
    t0 = time.perf_counter()
    status = "200"
    try:
        try:
            body = codec.loads(await request.body())
        except (ValueError, UnicodeDecodeError, RecursionError):
            raise ClassifyError(422, "the body is not valid JSON") from None
        eps = body.get("episodes") if isinstance(body, dict) else None
        if isinstance(eps, list) and len(eps) > INLINE_EPISODES:
            out = await run_in_threadpool(classify, body, registry)
        else:
            out = classify(body, registry)
        metrics.predicted(out["task"]).inc(len(out["predictions"]))
        return json_response(out)
    except ClassifyError as exc:
        status = str(exc.status)
        return json_response({"detail": exc.detail}, exc.status)
    except ClientDisconnect:  # the client hung up while sending: nobody to answer
        status = CLIENT_CLOSED
        return Response(status_code=499)
    except Exception:
        status = "500"
        raise
    finally:
        metrics.request(status).inc()
        metrics.latency.observe(time.perf_counter() - t0)
