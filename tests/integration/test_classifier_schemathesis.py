"""schemathesis with every check against a real classifier on loopback (a promoted model per
task, training and promotion on with a token, a data root holding one empty dataset folder):
the published API is the one the server answers. Bounded: a fixed seed, at most
``MAX_EXAMPLES`` examples per operation and ``MAX_TIME_S`` for the run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pushlab.analysis.features import TASKS
from pushlab.analysis.model_store import ModelStore
from tests.helpers.classifier_server import running_classifier
from tests.unit.test_classifier_model import make_model

CONFIG = Path(__file__).parents[1] / "data" / "classifier_schemathesis.toml"
MAX_EXAMPLES = 100
MAX_TIME_S = 40
TOKEN = "schemathesis-token"
SCHEMATHESIS = shutil.which("schemathesis", path=str(Path(sys.executable).parent))

pytestmark = pytest.mark.skipif(SCHEMATHESIS is None, reason="schemathesis is not installed (dev extra)")


@pytest.fixture
def server(tmp_path):
    store = ModelStore(tmp_path / "models")
    for task in TASKS:  # every task the API accepts has a model: a 503 would be a finding
        m = make_model(f"{task}-v001-abc", task=task)
        store.save(m)
        store.promote(store.load(m.id))
    (tmp_path / "data" / "ds" / "trials").mkdir(parents=True)
    env = os.environ | {"PUSHLAB_CLASSIFIER_TOKEN": TOKEN, "PUSHLAB_CLASSIFIER_DATA_ROOT": str(tmp_path / "data"),
                        "PUSHLAB_CLASSIFIER_MAX_QUEUED_JOBS": "0"}
    with running_classifier(store.root, env=env) as url:
        yield url


def test_schemathesis_all_checks_find_nothing(server, tmp_path):
    cmd = [SCHEMATHESIS, "--config-file", str(CONFIG), "run", server + "/openapi.json", "--checks", "all",
           "--max-examples", str(MAX_EXAMPLES), "--max-time", str(MAX_TIME_S), "--seed", "1", "--no-color",
           "--header", f"Authorization: Bearer {TOKEN}", "--request-timeout", "20", "--workers", "1"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=MAX_TIME_S + 60)
    summary = out.stdout[out.stdout.find("=== SUMMARY"):]
    print(summary)
    assert out.returncode == 0, out.stdout[-20000:] + out.stderr[-2000:]
