"""Training jobs: a bounded queue, state that survives a restart, and a worker process that dies
with the service (SIGTERM of a real server, SIGKILL of the process holding the jobs)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from pushlab.classifier.jobs import JOBS_DIR, QueueFull, TrainingJobs
from pushlab.transport.zenoh_config import free_port
from tests.helpers.waiting import wait_until

ROOT = Path(__file__).parents[2]


def slow_job(*args) -> dict:
    """A training job that never finishes by itself (the worker must be stopped)."""
    time.sleep(600)
    return {"id": "never"}


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _worker_pid(get_job) -> int:
    assert wait_until(lambda: (get_job() or {}).get("worker_pid") is not None), get_job()
    return int(get_job()["worker_pid"])


def test_queue_bound_shutdown_and_restart(tmp_path):
    jobs = TrainingJobs(tmp_path, max_queued=1)
    jobs.target = slow_job
    a = jobs.submit("gait", "d", None, "anova")
    b = jobs.submit("gait", "d", None, "anova")
    with pytest.raises(QueueFull):
        jobs.submit("gait", "d", None, "anova")
    pid = _worker_pid(lambda: jobs.get(a["job_id"]))
    assert alive(pid) and jobs.get(b["job_id"])["status"] == "queued"
    jobs.shutdown()
    assert not alive(pid)
    again = TrainingJobs(tmp_path)  # a restarted service
    for j in (a, b):
        got = again.get(j["job_id"])
        assert got["status"] == "failed" and "stopped" in got["error"], got
    assert again.get("../../etc/passwd") is None and again.get("0" * 12) is None
    (tmp_path / JOBS_DIR / "abcdefabcdef.json").write_text("[]")  # a foreign file is ignored
    assert TrainingJobs(tmp_path).get("abcdefabcdef") is None


HOLDER = """
import sys, time
from pushlab.classifier.jobs import TrainingJobs
from tests.unit.test_classifier_jobs import slow_job
jobs = TrainingJobs(sys.argv[1])
jobs.target = slow_job
jobs.submit("gait", "d", None, "anova")
print("ok", flush=True)
time.sleep(600)
"""


def test_the_worker_dies_when_its_service_is_killed(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE)
    try:
        assert proc.stdout.readline().strip() == b"ok"
        pid = _worker_pid(lambda: _stored(tmp_path))
        assert alive(pid)
        proc.kill()
        proc.wait(10)
        assert wait_until(lambda: not alive(pid)), f"worker {pid} outlived SIGKILL of its service"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    restored = TrainingJobs(tmp_path).jobs
    assert [j["status"] for j in restored.values()] == ["failed"]


def _stored(models: Path) -> dict | None:
    files = list((models / JOBS_DIR).glob("*.json"))
    return json.loads(files[0].read_text()) if files else None


SERVER = """
import sys
from pushlab.classifier.api import create_app, serve
from pushlab.classifier.settings import Settings
from tests.unit.test_classifier_jobs import slow_job
settings = Settings()
app = create_app(settings)
app.state.jobs.target = slow_job
serve(settings, app)
"""


def test_the_worker_dies_when_the_server_gets_sigterm(tmp_path):
    (tmp_path / "data" / "ds" / "trials").mkdir(parents=True)
    port = free_port()
    env = os.environ | {"PUSHLAB_CLASSIFIER_PORT": str(port), "PUSHLAB_CLASSIFIER_MODELS": str(tmp_path / "m"),
                        "PUSHLAB_CLASSIFIER_ZENOH": "false", "PUSHLAB_CLASSIFIER_TOKEN": "t",
                        "PUSHLAB_CLASSIFIER_DATA_ROOT": str(tmp_path / "data")}
    proc = subprocess.Popen([sys.executable, "-c", SERVER], cwd=ROOT, env=env, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        assert wait_until(lambda: _answers(url), 60), "server did not start"
        r = httpx.post(url + "/v1/models", json={"task": "gait", "dataset": "ds"},
                       headers={"Authorization": "Bearer t"})
        assert r.status_code == 202, r.text
        job_id = r.json()["job_id"]
        pid = _worker_pid(lambda: httpx.get(f"{url}/v1/jobs/{job_id}").json())
        assert alive(pid)
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)
        assert not alive(pid), f"worker {pid} outlived SIGTERM of the server"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    job = TrainingJobs(tmp_path / "m").get(job_id)
    assert job["status"] == "failed" and "stopped" in job["error"]


def _answers(url: str) -> bool:
    try:
        return httpx.get(url + "/livez", timeout=1).status_code == 200
    except httpx.HTTPError:
        return False

