"""The classifier app's surface: its OpenAPI document is the recorded one
(tests/data/classifier_openapi.json; re-record it after a deliberate API change with
``PUSHLAB_RECORD_OPENAPI=1 pytest tests/unit/test_classifier_api.py``), one router per resource,
and the benchmark's baseline lives in the benchmark."""

from __future__ import annotations

import json
import os
from pathlib import Path

from pushlab.classifier.api import create_app
from pushlab.classifier.settings import Settings

OPENAPI = Path(__file__).parents[1] / "data" / "classifier_openapi.json"


def app(tmp_path):
    return create_app(Settings(models=tmp_path, zenoh=False))


def test_openapi_is_the_recorded_one(tmp_path):
    doc = json.loads(json.dumps(app(tmp_path).openapi()))
    if os.environ.get("PUSHLAB_RECORD_OPENAPI") == "1":
        OPENAPI.write_text(json.dumps(doc, indent=1, sort_keys=True))
    assert doc == json.loads(OPENAPI.read_text())


def test_ping_is_not_in_the_production_app(tmp_path):
    a = app(tmp_path)
    assert "/v1/ping" not in a.openapi()["paths"]
    assert all(getattr(r, "path", None) != "/v1/ping" for r in a.routes)


def test_one_router_per_resource():
    from pushlab.classifier.routes import ROUTERS, classify, health, jobs, metrics, models

    served = {m.__name__.rsplit(".", 1)[1]: (m.router.tags, sorted(r.path for r in m.router.routes))
              for m in (classify, models, jobs, health, metrics)}
    assert served == {
        "classify": (["classify"], ["/v1/classify"]),
        "models": (["models"], ["/v1/models", "/v1/models", "/v1/models/{model_id}",
                                "/v1/models/{model_id}/promote"]),
        "jobs": (["models"], ["/v1/jobs/{job_id}"]),
        "health": (["health"], ["/livez", "/readyz"]),
        "metrics": (["health"], ["/metrics"]),
    }
    assert len(ROUTERS) == len(served)


def test_the_benchmark_adds_its_baseline_to_the_same_app(tmp_path):
    from tests.bench.bench_classifier import with_baseline

    a = with_baseline(app(tmp_path))
    assert "/v1/ping" in a.openapi()["paths"] and "/v1/classify" in a.openapi()["paths"]
