"""Versioned model store: ``<root>/<id>/model.json`` + ``arrays.npz`` (+ ``figures.rrd``).

No pickle anywhere: JSON for the description, ``.npz`` read with ``allow_pickle=False``. A model
folder is built under a temporary name and renamed into place, so readers never see half a model.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from pushlab.analysis.model import Model

MODEL_JSON = "model.json"
ARRAYS = "arrays.npz"
FIGURES = "figures.rrd"
FORMAT = 1
_ARRAY_FIELDS = ("feature_index", "mean", "scale", "centroids")


class ModelStore:
    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)

    def staging(self) -> Path:
        """A fresh temporary folder inside the store (same filesystem: rename is atomic)."""
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=self.root, prefix=".staging-"))
        tmp.chmod(0o755)
        return tmp

    def save(self, model: Model, staging: Path | None = None) -> Path:
        """Write ``model`` (into ``staging`` if given, which may already hold extra files)."""
        tmp = staging or self.staging()
        try:
            desc = model.info() | {"format": FORMAT}
            (tmp / MODEL_JSON).write_text(json.dumps(desc, indent=2, sort_keys=True) + "\n")
            with open(tmp / ARRAYS, "wb") as f:
                np.savez(f, **{k: getattr(model, k) for k in _ARRAY_FIELDS})
            for p in tmp.iterdir():
                with open(p, "rb") as f:
                    os.fsync(f.fileno())
            final = self.root / model.id
            if final.exists():
                raise FileExistsError(f"model {model.id} already exists")
            os.rename(tmp, final)
            return final
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def load(self, model_id: str) -> Model:
        d = self.root / model_id
        if model_id.startswith(".") or "/" in model_id or not (d / MODEL_JSON).is_file():
            raise KeyError(model_id)
        desc = json.loads((d / MODEL_JSON).read_text())
        with np.load(d / ARRAYS, allow_pickle=False) as z:
            arrays = {k: z[k] for k in _ARRAY_FIELDS}
        return Model(
            id=desc["id"],
            task=desc["task"],
            created=desc["created"],
            dataset_hash=desc["dataset_hash"],
            all_features=desc["all_features"],
            features=desc["features"],
            cluster_labels=desc["cluster_labels"],
            labels=desc["labels"],
            metrics=desc.get("metrics", {}),
            meta=desc.get("meta", {}),
            **arrays,
        )

    def ids(self) -> list[str]:
        if not self.root.is_dir():
            return []
        return sorted(
            p.name for p in self.root.iterdir() if not p.name.startswith(".") and (p / MODEL_JSON).is_file()
        )

    def load_all(self) -> list[Model]:
        out = []
        for i in self.ids():
            try:
                out.append(self.load(i))
            except (KeyError, ValueError, OSError, json.JSONDecodeError):
                continue  # a foreign or broken folder is skipped, not fatal
        return out

    def count(self, task: str) -> int:
        return sum(1 for i in self.ids() if i.startswith(f"{task}-"))


def latest_by_task(models: list[Model]) -> dict[str, Model]:
    """The newest model of each task (by ``created``, then id)."""
    out: dict[str, Model] = {}
    for m in sorted(models, key=lambda m: (m.created, m.id)):
        out[m.task] = m
    return out
