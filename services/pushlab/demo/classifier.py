"""The demo's use of the classifier: train a push model if none exists, then ask it over Zenoh.

Training runs the ordinary commands (``pushlab dataset generate`` into a cached dataset, then
``pushlab train``) as subprocesses, so a classifier that is missing or broken costs the demo its
predictions, never the run: every failure comes back as a short reason.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TASK = "push"
PUSHLAB = [sys.executable, "-m", "pushlab.cli"]
QUERY_TIMEOUT_S = 30.0


@dataclass
class Outcome:
    ok: bool
    message: str
    detail: dict | None = None


def model_ids(models: Path, task: str = TASK) -> list[str]:
    """Model folders of ``task`` in a model store (``<id>/model.json``, ids start with the task)."""
    if not models.is_dir():
        return []
    return sorted(p.name for p in models.iterdir() if p.name.startswith(f"{task}-") and (p / "model.json").is_file())


def _run(argv: list[str], timeout: float) -> tuple[int, str, str]:
    try:
        p = subprocess.run([*PUSHLAB, *argv], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return 124, "", f"timed out after {timeout:.0f} s"
    return p.returncode, p.stdout, p.stderr


def ensure_model(models: Path, dataset: Path, trials: int, workers: int, timeout: float = 240.0) -> Outcome:
    """A push model in ``models``, promoted: the newest one, or one trained on a cached dataset of ``trials``."""
    have = model_ids(models)
    if have:  # the store serves only a promoted model: promote the one the demo reuses
        rc, _, err = _run(["promote", have[-1], "--models", str(models)], timeout)
        if rc != 0:
            return Outcome(False, f"promoting {have[-1]} failed ({_last_line(err)})")
        return Outcome(True, f"using model {have[-1]}", {"id": have[-1], "trained": False})
    generate = ["dataset", "generate", "--kind", "push", "--out", str(dataset), "--trials", str(trials),
                "--workers", str(workers), "--no-progress", "--json"]
    rc, out, err = _run(generate, timeout)
    if rc != 0 and "refusing to mix" in err:  # a cache written by other code (e.g. another push detector)
        shutil.rmtree(dataset, ignore_errors=True)
        rc, out, err = _run(generate, timeout)
    if rc != 0:
        return Outcome(False, f"dataset generation failed ({_last_line(err)})")
    rc, out, err = _run(["train", "--task", TASK, "--dataset", str(dataset), "--models", str(models),
                         "--no-record", "--json"], timeout)
    if rc != 0:
        return Outcome(False, f"training failed ({_last_line(err)})")
    try:
        info = json.loads(out.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return Outcome(False, "training printed no model description")
    acc = info.get("metrics", {}).get("held_out", {}).get("accuracy")
    acc_s = f", held-out accuracy {acc:.2f}" if isinstance(acc, float) else ""
    return Outcome(True, f"trained {info.get('id')} on {trials} episodes{acc_s}",
                   {"id": info.get("id"), "trained": True})


def _last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1][:200] if lines else "no output"


def ask(session: Any, row: dict, task: str = TASK, timeout: float = QUERY_TIMEOUT_S) -> tuple[dict | None, str]:
    """Ask ``pushlab/classifier/<task>`` about one episode; ``(prediction, "")`` or ``(None, reason)``."""
    try:
        from pushlab.classifier.client import ClassifierError, query
    except ImportError as exc:  # the classifier package is not installed
        return None, f"no classifier client ({exc})"
    try:
        out = query(session, task, {"task": task, "episodes": [row]}, timeout=timeout)
    except ClassifierError as exc:
        return None, str(exc)
    preds = out.get("predictions") or []
    return (preds[0], "") if preds else (None, "empty answer")
