"""REST edges the fuzzer found (issue 13), each a 422 with a reason and never a 500; the token,
data root and queue guards of training and promotion; every route and status counted in
``/metrics``; the published statuses and schemas are the answered ones."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from pushlab.analysis import features as F
from pushlab.analysis.model_store import ModelStore
from pushlab.classifier.api import create_app
from pushlab.classifier.limits import json_depth
from pushlab.classifier.settings import Settings
from tests.unit.test_classifier_model import make_model

TOKEN = "s3cret-token"
N_TICKS = 1500


def _episode(**over) -> dict:
    """A synthetic but well-formed episode row (enough ticks for every task's features)."""
    row = {c: (np.sin(np.arange(N_TICKS) * 0.01) * 0.1).tolist() for c in F.SENSED_FLOAT_COLUMNS}
    row["t"] = (np.arange(N_TICKS) * 0.005).tolist()
    row["com_z"] = [0.66] * N_TICKS
    for c in F.SENSED_STR_COLUMNS:
        row[c] = ["single_support_safe"] * N_TICKS
    return row | {"gait": "normal", "speed": 0.25} | over


@pytest.fixture
def client(tmp_path):
    store = ModelStore(tmp_path / "models")
    names = F.feature_names("push")
    push = make_model("push-v001-abc", task="push")
    push.all_features, push.features, push.feature_index = names, [names[0], names[1]], [0, 1]
    push.labels = push.cluster_labels = ["low", "medium", "high"]
    for m in (make_model(), push):
        store.save(m)
        store.promote(store.load(m.id))
    (tmp_path / "data" / "ds" / "trials").mkdir(parents=True)
    settings = Settings(models=store.root, zenoh=False, token=TOKEN, data_root=tmp_path / "data", max_queued_jobs=0)
    with TestClient(create_app(settings)) as c:
        c.tmp = tmp_path
        yield c


def _classify(c, body) -> tuple[int, dict]:
    r = c.post("/v1/classify", content=body if isinstance(body, bytes) else json.dumps(body))
    return r.status_code, r.json()


EDGES = {
    "integer above 1e308 in features": (b'{"task": "gait", "features": [[1' + b"0" * 400 + b', 0]]}', "float range"),
    "1e308 features": ({"task": "gait", "features": [[1e308, 1e308]]}, "out of the model's range"),
    "1e308 features, numpy path": ({"task": "gait", "features": [[1e308, 1e308]] * 20}, "out of the model's range"),
    "booleans are not numbers": ({"task": "gait", "features": [[True, 0]]}, "numbers only"),
    "nested 65 deep": (b'{"task": "gait", "features": ' + b"[" * 65 + b"]" * 65 + b"}", "deeper than 64"),
    "nested 2000 deep": (b"[" * 2000 + b"]" * 2000, "deeper than 64"),
    "task only": ({"task": "gait"}, "exactly one"),
    "unknown field": ({"task": "gait", "features": [[0, 0]], "x": 1}, "unknown fields"),
    "null model_id": ({"task": "gait", "model_id": None, "features": [[0, 0]]}, "must be a string"),
    "gait as a list": ({"task": "push", "episodes": [_episode(gait=["normal"])]}, "'gait' must be a string"),
    "t steps of 5e-324": ({"task": "push", "episodes": [_episode(t=[i * 5e-324 for i in range(N_TICKS)])]},
                          "'t' steps"),
    "integer above 1e308 in an episode": (
        json.dumps({"task": "push", "episodes": [_episode(speed=7)]}).replace('"speed": 7', '"speed": 1' + "0" * 400)
        .encode(), "malformed values"),
}


@pytest.mark.parametrize("name", EDGES)
def test_edges_are_422_with_a_reason(client, name):
    body, reason = EDGES[name]
    status, out = _classify(client, body)
    assert status == 422 and reason in out["detail"], (name, status, out)


def test_a_good_episode_still_classifies(client):
    status, out = _classify(client, {"task": "push", "episodes": [_episode()]})
    assert status == 200 and out["model_id"] == "push-v001-abc", out


def test_json_depth_ignores_brackets_in_strings():
    assert json_depth(b'{"a": "[[[[[[", "b": [[1]]}') == 3
    assert json_depth(json.dumps({"a": 'x\\"[[[', "b": []}).encode()) == 2
    assert json_depth(b"[" * 100 + b"]" * 100) == 100


def _train(c, body, token=TOKEN):
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    return c.post("/v1/models", json=body, headers=headers)


def test_training_needs_the_token_and_reads_only_under_the_data_root(client, tmp_path):
    ok = {"task": "gait", "dataset": "ds"}
    assert _train(client, ok, token=None).status_code == 401
    assert _train(client, ok, token="wrong").status_code == 401
    assert client.post("/v1/models/gait-v001-abc/promote").status_code == 401
    outside = tmp_path / "outside" / "trials"
    outside.mkdir(parents=True)
    cases = {
        "absolute outside": ({"task": "gait", "dataset": str(outside.parent)}, "only under the data root"),
        "dot-dot": ({"task": "gait", "dataset": "../outside"}, "only under the data root"),
        "long component": ({"task": "gait", "dataset": "x" * 256}, "longer than 255 bytes"),
        "NUL": ({"task": "gait", "dataset": "a\x00b"}, "NUL"),
        "missing": ({"task": "gait", "dataset": "nope"}, "no dataset"),
        "wrong task type": ({"task": 5, "dataset": "ds"}, "task"),
        "extra field": ({"task": "gait", "dataset": "ds", "x": 1}, "x"),
        "string bool": ({"task": "gait", "dataset": "ds", "promote": "yes"}, "promote"),
    }
    for name, (body, reason) in cases.items():
        r = _train(client, body)
        assert r.status_code == 422 and isinstance(r.json()["detail"], str) and reason in r.json()["detail"], (
            name, r.status_code, r.text)


def test_the_queue_is_bounded(client):
    """max_queued_jobs=0: one job at a time; the next is refused with 429 while it is pending."""
    first = _train(client, {"task": "gait", "dataset": "ds"})
    assert first.status_code == 202, first.text
    jobs = client.app.state.jobs
    if jobs.pending():
        r = _train(client, {"task": "gait", "dataset": "ds"})
        assert r.status_code == 429 and "pending" in r.json()["detail"]


def test_training_is_off_without_a_token(tmp_path):
    with TestClient(create_app(Settings(models=tmp_path, zenoh=False))) as c:
        r = c.post("/v1/models", json={"task": "gait", "dataset": "x"}, headers={"Authorization": "Bearer x"})
        assert r.status_code == 403 and "no token" in r.json()["detail"]
        assert c.post("/v1/models/x/promote").status_code == 403


def test_promotion_over_the_api(client):
    store = ModelStore(client.app.state.settings.models)
    store.save(make_model("gait-v002-new", "2099-01-01T00:00:00.000+00:00"))
    client.app.state.registry.reload()
    assert client.get("/readyz").json()["models"]["gait"] == "gait-v001-abc"
    auth = {"Authorization": f"Bearer {TOKEN}"}
    assert client.post("/v1/models/nope/promote", headers=auth).status_code == 404
    r = client.post("/v1/models/gait-v002-new/promote", headers=auth)
    assert r.status_code == 200 and r.json()["defaults"]["gait"] == "gait-v002-new"
    assert store.promoted()["gait"] == "gait-v002-new"


def test_metrics_count_every_route_and_status(client):
    client.get("/livez")
    client.get("/v1/models/nope")
    client.get("/no/such/path")
    client.request("BREW", "/livez")
    _classify(client, {"task": "gait"})
    text = client.get("/metrics").text
    assert 'pushlab_classifier_http_requests_total{method="GET",route="/livez",status="200"} 1.0' in text
    assert 'pushlab_classifier_http_requests_total{method="POST",route="/v1/classify",status="422"} 1.0' in text
    assert 'pushlab_classifier_http_requests_total{method="GET",route="/v1/models/{model_id}",status="404"} 1.0' in text
    assert 'pushlab_classifier_http_requests_total{method="GET",route="unmatched",status="404"} 1.0' in text
    assert 'method="other",route="/livez",status="405"' in text and "BREW" not in text


def test_every_answered_status_is_published(client):
    doc = client.get("/openapi.json").json()
    paths = doc["paths"]
    assert set(paths["/v1/classify"]["post"]["responses"]) >= {"200", "404", "413", "422", "503"}
    assert set(paths["/v1/models"]["post"]["responses"]) >= {"202", "401", "403", "422", "429"}
    assert set(paths["/v1/models/{model_id}/promote"]["post"]["responses"]) >= {"200", "401", "403", "404"}
    assert set(paths["/readyz"]["get"]["responses"]) == {"200", "503"}
    assert list(paths["/metrics"]["get"]["responses"]["200"]["content"]) == ["text/plain"]
    assert "HTTPValidationError" not in doc["components"]["schemas"]  # one error shape: {"detail": str}
