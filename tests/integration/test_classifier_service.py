"""The classifier end to end on real simulated episodes: datasets from the in-process episode
runner, ``pushlab train``, then a real uvicorn server on loopback (a subprocess on a free port)
answering held-out episodes over REST and Zenoh; bad bodies; training over the API; restart."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from pushlab.analysis.dataset.generate import generate
from pushlab.analysis.dataset.schema import LABEL_COLUMNS, row_to_jsonable
from pushlab.analysis.dataset.store import read_rows
from pushlab.analysis.model_store import ModelStore
from pushlab.classifier.client import ClassifierError, query
from pushlab.transport.zenoh_config import free_port, loopback_endpoint

PUSHLAB = [sys.executable, "-m", "pushlab.cli"]
TOKEN = "integration-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
GAIT_TRAIN, GAIT_TEST = 20, 10
PUSH_TRAIN, PUSH_TEST = 24, 12
#: Accuracy floors for these small datasets (the issue's targets are reported in docs/classifier.md).
FLOORS = {"gait": 0.9, "push": 0.75}
#: The datasets are one fixture (66 episodes): about 2 minutes on 2 cores, several times that beside other work.
pytestmark = pytest.mark.timeout(900)


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    """The four datasets, generated in this process (the pool is tested in test_dataset_runners.py: here
    its workers would only add their start-up to the suite's CPU)."""
    root = tmp_path_factory.mktemp("classifier")
    generate("gait", root / "gait_train", GAIT_TRAIN, seed=1, progress=False)
    generate("gait", root / "gait_test", GAIT_TEST, seed=2, progress=False)
    generate("push", root / "push_train", PUSH_TRAIN, seed=1, progress=False)
    generate("push", root / "push_test", PUSH_TEST, seed=2, progress=False)
    return root


class Server:
    def __init__(self, models: Path):
        self.models = models
        self.port, self.zport = free_port(), free_port()
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> Server:
        cmd = PUSHLAB + ["serve", "classifier", "--port", str(self.port), "--models", str(self.models),
                         "--listen", loopback_endpoint(self.zport)]
        env = os.environ | {"PUSHLAB_CLASSIFIER_TOKEN": TOKEN, "PUSHLAB_CLASSIFIER_DATA_ROOT": str(self.models.parent)}
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
        t_end = time.time() + 60
        while time.time() < t_end:
            assert self.proc.poll() is None, self.proc.stderr.read().decode()
            try:
                httpx.get(self.url + "/livez", timeout=1)
                return self
            except httpx.HTTPError:
                time.sleep(0.2)
        raise TimeoutError("classifier did not start")

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.terminate()
            self.proc.wait(10)
            self.proc = None


@pytest.fixture(scope="module")
def server(data):
    s = Server(data / "models").start()
    yield s
    s.stop()


def _train_cli(data: Path, task: str, kind: str) -> dict:
    out = subprocess.run(
        PUSHLAB + ["train", "--task", task, "--dataset", str(data / f"{kind}_train"), "--test-dataset",
                   str(data / f"{kind}_test"), "--models", str(data / "models"), "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)


def _check_figures(path: Path) -> None:
    """The Rerun recording beside a model holds the Fig. 10 / 11 analogues."""
    from rerun.chunk import RrdReader

    entities = {str(c.entity_path) for c in RrdReader(str(path)).stream().to_chunks()}
    for e in ("/train/by_cluster", "/train/by_label", "/test/by_cluster", "/centroids", "/confusion",
              "/learning_curve/kmeans", "/learning_curve/logistic_regression"):
        assert e in entities, (e, entities)


def _sensed_only(row: dict) -> dict:
    """A held-out row as a client would post it: no labels, no true push parameters."""
    return {k: v for k, v in row_to_jsonable(row).items() if k not in LABEL_COLUMNS and k != "config"}


def test_before_any_model_the_service_is_not_ready(server):
    assert httpx.get(server.url + "/livez").status_code == 200
    assert httpx.get(server.url + "/readyz").status_code == 503
    paths = httpx.get(server.url + "/openapi.json").json()["paths"]
    assert "/v1/classify" in paths and "/v1/ping" not in paths  # the benchmark's baseline is not served
    assert httpx.post(server.url + "/v1/ping", json={"task": "gait"}).status_code == 404
    r = httpx.post(server.url + "/v1/classify", json={"task": "gait", "features": [[0.0]]})
    assert r.status_code == 503 and "no gait model" in r.json()["detail"]


def test_train_over_the_api(server, data):
    body = {"task": "gait", "dataset": str(data / "gait_train"), "test_dataset": "gait_test", "promote": True}
    assert httpx.post(server.url + "/v1/models", json=body).status_code == 401  # no token
    r = httpx.post(server.url + "/v1/models", json=body, headers=AUTH)
    assert r.status_code == 202, r.text
    job = r.json()["job_id"]
    t_end = time.time() + 120
    while time.time() < t_end:
        j = httpx.get(f"{server.url}/v1/jobs/{job}").json()
        if j["status"] != "running":
            break
        time.sleep(0.5)
    assert j["status"] == "done", j
    assert httpx.get(server.url + "/readyz").json()["models"]["gait"] == j["model_id"]
    info = httpx.get(f"{server.url}/v1/models/{j['model_id']}").json()
    assert info["task"] == "gait" and info["metrics"]["held_out"]["n"] == GAIT_TEST
    for bad in ({"task": "gait", "dataset": str(data / "nope")}, {"task": "walk", "dataset": "x"},
                {"task": "gait", "dataset": "/etc"}, {"task": "gait", "dataset": "x" * 300}):
        r = httpx.post(server.url + "/v1/models", json=bad, headers=AUTH)
        assert r.status_code == 422 and isinstance(r.json()["detail"], str), (bad, r.text)


@pytest.mark.parametrize("task, kind", [("gait", "gait"), ("push", "push"), ("region", "push")])
def test_held_out_episodes_over_rest(server, data, task, kind):
    trained = _train_cli(data, task, kind)
    _check_figures(data / "models" / trained["id"] / "figures.rrd")
    server.stop()
    server.start()  # the restarted service loads the new model, promoted by `pushlab train`, as the default
    rows = read_rows(data / f"{kind}_test")
    label_col = {"gait": "gait", "push": "push_level", "region": "region"}[task]
    body = {"task": task, "episodes": [_sensed_only(x) for x in rows]}
    r = httpx.post(server.url + "/v1/classify", json=body, timeout=60)
    assert r.status_code == 200, r.text
    preds = r.json()["predictions"]
    assert {p["model_id"] for p in preds} == {trained["id"]}
    acc = float(np.mean([p["label"] == x[label_col] for p, x in zip(preds, rows, strict=True)]))
    assert abs(acc - trained["metrics"]["held_out"]["accuracy"]) < 1e-9  # server == training evaluation
    print(f"{task}: held-out accuracy {acc:.3f} on {len(rows)} episodes, features {trained['features']}")
    if task in FLOORS:
        assert acc >= FLOORS[task], (task, acc, trained["metrics"]["held_out"]["confusion"])
    info = httpx.get(f"{server.url}/v1/models/{trained['id']}").json()
    assert info["features"] == trained["features"]
    for p in preds:
        assert len(p["distances"]) == len(info["cluster_labels"]) and p["label"] in info["cluster_labels"]
        assert p["margin"] >= 0


def test_bad_requests(server, data):
    row = _sensed_only(read_rows(data / "gait_test")[0])
    post = lambda body, **kw: httpx.post(server.url + "/v1/classify", content=body, timeout=30, **kw)  # noqa: E731
    short = dict(row, left_knee=row["left_knee"][:-1])
    empty = {k: ([] if isinstance(v, list) else v) for k, v in row.items()}
    cases = {
        "not json": (b"{nope", "not valid JSON"),
        "wrong length": (json.dumps({"task": "gait", "episodes": [short]}), "ticks"),
        "nan": (json.dumps({"task": "gait", "features": [[float("nan")] * 3]}), "NaN or inf"),
        "inf": (json.dumps({"task": "gait", "episodes": [dict(row, left_knee=[1e999] * len(row["t"]))]}),
                "NaN or inf"),
        "unknown task": (json.dumps({"task": "dance", "features": [[1.0]]}), "unknown task"),
        "empty episode": (json.dumps({"task": "gait", "episodes": [empty]}), "empty episode"),
        "no episodes": (json.dumps({"task": "gait", "episodes": []}), "non-empty"),
        "vector length": (json.dumps({"task": "gait", "features": [[1.0] * 999]}), "must have"),
    }
    for name, (body, reason) in cases.items():
        r = post(body)
        assert r.status_code == 422 and reason in r.json()["detail"], (name, r.status_code, r.text)
    r = post(json.dumps({"task": "gait", "model_id": "gait-v999-none", "features": [[1.0]]}))
    assert r.status_code == 404
    assert httpx.get(server.url + "/v1/models/nope").status_code == 404
    big = b'{"task": "gait", "features": [[' + b"0.0, " * (17 * 1024 * 1024 // 5) + b"0.0]]}"
    assert post(big).status_code == 413

    def chunks():  # no Content-Length: the limit is enforced while the body streams in
        yield b'{"task": "gait", "features": [['
        for _ in range(900):
            yield b"0.0, " * 4000
        yield b"0.0]]}"

    assert post(chunks()).status_code == 413
    metrics = httpx.get(server.url + "/metrics").text
    assert 'pushlab_classifier_requests_total{status="422"}' in metrics


@pytest.fixture
def gait_ready(server, data):
    """A gait model is served (trained here when the tests before did not run)."""
    if "gait" not in httpx.get(server.url + "/readyz").json()["models"]:
        _train_cli(data, "gait", "gait")
        server.stop()
        server.start()


def test_zenoh_queryable_answers_like_rest(server, data, gait_ready):
    import zenoh

    from pushlab.transport.zenoh_config import ZenohOptions, build_config

    rows = read_rows(data / "gait_test")[:3]
    body = {"episodes": [_sensed_only(x) for x in rows]}
    rest = httpx.post(server.url + "/v1/classify", json={"task": "gait", **body}, timeout=30).json()
    conf = build_config(ZenohOptions(mode="peer", connect=[loopback_endpoint(server.zport)]))
    with zenoh.open(conf) as s:
        time.sleep(0.5)
        assert query(s, "gait", body, timeout=10)["predictions"] == rest["predictions"]
        with pytest.raises(ClassifierError) as e:
            query(s, "gait", {"features": [[float("nan")]]}, timeout=10)
        assert e.value.status == 422 and "NaN" in e.value.detail
        for payload in (b"{x", b"[" * 2000 + b"]" * 2000):  # not JSON; nested past the depth limit
            bad = [r.err for r in s.get("pushlab/classifier/gait", payload=payload, timeout=10) if r.err]
            assert bad and json.loads(bad[0].payload.to_bytes())["status"] == 422
        with pytest.raises(ClassifierError) as e:
            query(s, "nope", {"features": [[1.0]]}, timeout=1)
        assert e.value.status == 504
    metrics = httpx.get(server.url + "/metrics").text  # every Zenoh query counted, refusals by code
    assert 'pushlab_classifier_zenoh_queries_total{status="ok",task="gait"} 1.0' in metrics
    assert 'pushlab_classifier_zenoh_queries_total{status="422",task="gait"} 3.0' in metrics


def test_restart_serves_the_same_model(server, gait_ready):
    before = httpx.get(server.url + "/v1/models").json()["defaults"]
    server.stop()
    server.start()
    assert httpx.get(server.url + "/readyz").status_code == 200
    assert httpx.get(server.url + "/v1/models").json()["defaults"] == before


def test_environment_configures_the_process_and_flags_win(data, tmp_path):
    """``PUSHLAB_CLASSIFIER_*`` configure ``pushlab serve classifier``; a flag overrides its variable."""
    import os

    env_port, flag_port = free_port(), free_port()
    env = os.environ | {"PUSHLAB_CLASSIFIER_PORT": str(env_port), "PUSHLAB_CLASSIFIER_MODELS": str(data / "models"),
                        "PUSHLAB_CLASSIFIER_ZENOH": "false", "PUSHLAB_CLASSIFIER_MAX_BODY": "1000"}
    proc = subprocess.Popen(PUSHLAB + ["serve", "classifier", "--port", str(flag_port)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        url = f"http://127.0.0.1:{flag_port}"
        t_end = time.time() + 60
        while time.time() < t_end:
            assert proc.poll() is None, proc.stderr.read().decode()
            try:
                httpx.get(url + "/livez", timeout=1)
                break
            except httpx.HTTPError:
                time.sleep(0.2)
        with pytest.raises(httpx.HTTPError):
            httpx.get(f"http://127.0.0.1:{env_port}/livez", timeout=1)
        models = httpx.get(url + "/v1/models").json()["models"]
        assert {m["id"] for m in models} == set(ModelStore(data / "models").ids())
        r = httpx.post(url + "/v1/classify", content=b'{"task": "gait", "features": [[' + b"0.0, " * 300 + b"0.0]]}")
        assert r.status_code == 413 and "1000 bytes" in r.json()["detail"]
    finally:
        proc.terminate()
        proc.wait(10)
