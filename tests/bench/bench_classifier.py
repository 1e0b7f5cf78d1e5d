"""Classifier benchmark: prints one JSON object (run: ``python -m tests.bench.bench_classifier``).

- ``/v1/classify`` with one feature vector: req/s, p50, p99 at 1 and 10 keep-alive connections,
  beside ``/v1/ping`` (same body, parses it and does nothing): the benchmark's own route, added
  to the production app, which then runs as ``pushlab serve classifier`` runs it (:func:`serve_with_baseline`);
- one raw episode: HTTP p50 / p99 and the in-process split parse / features / predict;
- a batch of 10k feature vectors: in-process predict and the HTTP round trip;
- the Zenoh ``pushlab/classifier/gait`` round trip p50 / p99;
- dataset generation trials/s with 1 and 2 workers.

The load generator is a minimal asyncio HTTP/1.1 client on the same 2 cores as the server.
"""

from __future__ import annotations

import asyncio
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import Response

from pushlab.classifier.responses import json_response
from pushlab.transport import codec

PY = sys.executable
PUSHLAB = [PY, "-m", "pushlab.cli"]
REPO = Path(__file__).resolve().parents[2]
#: The server with the baseline route: this module run with ``serve``, configured by the environment.
SERVE_WITH_BASELINE = [PY, "-m", "tests.bench.bench_classifier", "serve"]
BASELINE = "/v1/ping"
GEN_TRIALS = int(os.environ.get("BENCH_TRIALS", "10"))
DURATION_S = float(os.environ.get("BENCH_SECONDS", "4.5"))  # per endpoint and connection count
ROUNDS = 3


def with_baseline(app):
    """``app`` plus ``POST /v1/ping``: reads and parses the same body as classify, does nothing."""
    router = APIRouter(tags=["benchmark"])

    @router.post(BASELINE)
    async def ping(request: Request) -> Response:
        try:
            codec.loads(await request.body())
        except (ValueError, UnicodeDecodeError):
            return json_response({"detail": "the body is not valid JSON"}, 422)
        return json_response({"ok": True})

    app.include_router(router)
    return app


def serve_with_baseline() -> None:
    """The production app from the ``PUSHLAB_CLASSIFIER_*`` environment, with the baseline route."""
    from pushlab.classifier.api import create_app, serve
    from pushlab.classifier.settings import Settings

    settings = Settings()
    serve(settings, with_baseline(create_app(settings)))


def _pct(ts: list[float]) -> dict:
    a = np.asarray(ts) * 1e3
    return {"p50_ms": round(float(np.percentile(a, 50)), 3), "p99_ms": round(float(np.percentile(a, 99)), 3)}


async def _conn_loop(port: int, req: bytes, until: float, lat: list[float]) -> None:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        while time.perf_counter() < until:
            t0 = time.perf_counter()
            writer.write(req)
            await _read_response(reader)
            lat.append(time.perf_counter() - t0)
    finally:
        writer.close()


async def _read_response(reader: asyncio.StreamReader) -> tuple[int, bytes]:
    head = await reader.readuntil(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    n = 0
    for line in head.split(b"\r\n"):
        if line.lower().startswith(b"content-length:"):
            n = int(line.split(b":")[1])
    return status, await reader.readexactly(n)


def _request(path: str, body: bytes) -> bytes:
    return (
        f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(body)}\r\n\r\n"
    ).encode() + body


def load(port: int, path: str, body: bytes, conns: int, seconds: float = DURATION_S) -> dict:
    lat: list[float] = []
    req = _request(path, body)

    async def run():
        until = time.perf_counter() + seconds
        await asyncio.gather(*(_conn_loop(port, req, until, lat) for _ in range(conns)))

    asyncio.run(run())  # warm-up is the first 10 % of requests, dropped below
    kept = lat[len(lat) // 10 :]
    return {"connections": conns, "req_per_s": round(len(lat) / seconds, 1), **_pct(kept)}


def paired_load(port: int, body: bytes, conns: int, rounds: int = ROUNDS) -> tuple[dict, dict]:
    """Alternate short rounds of ``/v1/classify`` and the baseline (other load on the machine
    then hits both alike); each endpoint's round with the median rate is reported."""
    runs: dict[str, list[dict]] = {"/v1/classify": [], BASELINE: []}
    for _ in range(rounds):
        for path in runs:
            runs[path].append(load(port, path, body, conns, DURATION_S / rounds))
    pick = lambda rs: sorted(rs, key=lambda r: r["req_per_s"])[len(rs) // 2]  # noqa: E731
    return pick(runs["/v1/classify"]), pick(runs[BASELINE])


def one_shot(port: int, path: str, body: bytes, n: int) -> tuple[list[float], int, bytes]:
    lat: list[float] = []
    out: list = []

    async def run():
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        for _ in range(n):
            t0 = time.perf_counter()
            writer.write(_request(path, body))
            out[:] = await _read_response(reader)
            lat.append(time.perf_counter() - t0)
        writer.close()

    asyncio.run(run())
    return lat, out[0], out[1]


def _run(cmd: list[str]) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def _generate(out: Path, kind: str, trials: int, seed: int, workers: int) -> dict:
    args = ["dataset", "generate", "--kind", kind, "--out", str(out), "--trials", str(trials)]
    args += ["--seed", str(seed), "--workers", str(workers), "--json", "--no-progress"]
    t0 = time.perf_counter()
    m = json.loads(_run(PUSHLAB + args))
    wall = time.perf_counter() - t0
    return {"workers": workers, "trials": trials, "trials_per_s": m["trials_per_s"],
            "trials_per_s_with_startup": round(trials / wall, 3)}


def _free_port() -> int:
    from pushlab.transport.zenoh_config import free_port

    return free_port()


def _wait_ready(port: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    import httpx

    t_end = time.time() + timeout
    while time.time() < t_end:
        if proc.poll() is not None:
            raise RuntimeError("classifier exited early")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise TimeoutError("classifier not ready")


def _zenoh_rtt(zport: int, body: bytes, n: int = 300) -> dict:
    import zenoh

    from pushlab.transport.zenoh_config import ZenohOptions, build_config, loopback_endpoint

    conf = build_config(ZenohOptions(mode="peer", connect=[loopback_endpoint(zport)]))
    lat = []
    with zenoh.open(conf) as s:
        time.sleep(0.5)
        for _ in range(n + 20):
            t0 = time.perf_counter()
            replies = [r for r in s.get("pushlab/classifier/gait", payload=body, timeout=5.0) if r.ok]
            lat.append(time.perf_counter() - t0)
            assert replies, "no zenoh reply"
    return {"n": n, **_pct(lat[20:])}


def _episode_split(models: Path, row: dict, n: int = 30) -> tuple[dict, bytes, object]:
    from pushlab.analysis import features as F
    from pushlab.analysis.dataset.schema import row_to_jsonable
    from pushlab.analysis.model_store import ModelStore
    from pushlab.classifier.registry import ModelRegistry
    from pushlab.transport import codec

    reg = ModelRegistry(ModelStore(models))
    reg.reload()
    model = reg.get("gait")
    raw = json.dumps({"task": "gait", "episodes": [row_to_jsonable(row)]}).encode()
    parse, feat, pred = [], [], []
    for _ in range(n):
        t0 = time.perf_counter()
        body = codec.loads(raw)  # what the service parses with
        t1 = time.perf_counter()
        x = F.episode_features("gait", body["episodes"][0])
        t2 = time.perf_counter()
        model.predict(x[None])
        t3 = time.perf_counter()
        parse.append(t1 - t0)
        feat.append(t2 - t1)
        pred.append(t3 - t2)
    ms = lambda v: round(float(np.median(v)) * 1e3, 3)  # noqa: E731
    return {"body_bytes": len(raw), "ticks": len(row["t"]), "parse_ms": ms(parse), "features_ms": ms(feat),
            "predict_ms": ms(pred)}, raw, model


def _batch(port: int, model, n: int = 10_000) -> dict:
    """``n`` feature vectors: in-process predict and the HTTP round trip."""
    rng = np.random.default_rng(0)
    X = rng.standard_normal((n, len(model.features)))
    ts = []
    for _ in range(20):
        t0 = time.perf_counter()
        model.predict(X)
        ts.append(time.perf_counter() - t0)
    batch = json.dumps({"task": "gait", "features": X.tolist()}).encode()
    blat, status, _ = one_shot(port, "/v1/classify", batch, 5)
    assert status == 200
    return {"predict_ms": round(float(np.median(ts)) * 1e3, 3),
            "http_round_trip_ms": round(float(np.median(blat)) * 1e3, 1), "body_bytes": len(batch)}


def main() -> dict:
    from pushlab.analysis.dataset.store import read_rows

    result: dict = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                    "python": platform.python_version(), "loadavg_at_start": os.getloadavg()},
    }
    with tempfile.TemporaryDirectory(prefix="pushlab-bench-") as tmp:
        tmp = Path(tmp)
        result["dataset"] = [
            _generate(tmp / "g1", "gait", GEN_TRIALS, 11, 1),
            _generate(tmp / "g2", "gait", GEN_TRIALS, 12, 2),
        ]
        models = tmp / "models"
        _run(PUSHLAB + ["train", "--task", "gait", "--dataset", str(tmp / "g1"), "--test-dataset",
                        str(tmp / "g2"), "--models", str(models), "--no-record", "--json"])
        row = read_rows(tmp / "g2")[0]
        split, raw_episode, model = _episode_split(models, row)
        port, zport = _free_port(), _free_port()
        env = os.environ | {"PUSHLAB_CLASSIFIER_PORT": str(port), "PUSHLAB_CLASSIFIER_MODELS": str(models),
                            "PUSHLAB_CLASSIFIER_ZENOH_LISTEN": json.dumps([f"tcp/127.0.0.1:{zport}"])}
        proc = subprocess.Popen(SERVE_WITH_BASELINE, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            _wait_ready(port, proc)
            vec = json.dumps({"task": "gait", "features": [[0.1] * len(model.features)]}).encode()
            http = {}
            for conns in (1, 10):
                c, b = paired_load(port, vec, conns)
                http[f"{conns}_connections"] = {"classify": c, "ping": b,
                                                "ratio": round(c["req_per_s"] / b["req_per_s"], 3)}
            result["feature_vector"] = http
            lat, status, _ = one_shot(port, "/v1/classify", raw_episode, 50)
            assert status == 200
            result["raw_episode"] = {**_pct(lat[5:]), "split_in_process": split}
            result["batch_10k"] = _batch(port, model)
            result["zenoh_round_trip"] = _zenoh_rtt(zport, vec)
        finally:
            proc.terminate()
            proc.wait(10)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    if sys.argv[1:] == ["serve"]:
        serve_with_baseline()
    else:
        main()
