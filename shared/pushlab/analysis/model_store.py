"""Versioned model store: ``<root>/<id>/model.json`` + ``arrays.npz`` (+ ``figures.rrd``), and
``<root>/promoted.json`` naming each task's default model.

The store is untrusted input: :meth:`ModelStore.load` checks every field, type, shape and number
and raises :class:`InvalidModel` with the reason, and nothing that leaves the store is followed
(a symlinked model folder or file is refused). No pickle anywhere: JSON for the description,
``.npz`` read with ``allow_pickle=False``. A model folder is built under a temporary name and
renamed into place, so readers never see half a model; the promotion file is replaced atomically.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import tempfile
import zipfile
from datetime import datetime
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np

from pushlab.analysis.model import Model

MODEL_JSON = "model.json"
ARRAYS = "arrays.npz"
FIGURES = "figures.rrd"
PROMOTED = "promoted.json"
FORMAT = 1
_ARRAY_FIELDS = ("feature_index", "mean", "scale", "centroids")
#: A model id: ``<task>-v<NNN>-<hex>`` as training names them, or any short name of these characters.
MODEL_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")
#: Size caps of the files read (a real model.json is a few kB, arrays.npz under 1 MB).
MAX_JSON_BYTES = 4 * 2**20
MAX_ARRAY_BYTES = 64 * 2**20
_STR_LIST_FIELDS = ("all_features", "features", "cluster_labels", "labels")


class InvalidModel(ValueError):
    """A model folder that cannot be served; the text is the reason."""


_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)


def _read_inside(folder: Path, name: str, limit: int) -> bytes:
    """The bytes of ``folder/name``: a regular file, not a symlink, in a folder that is not one
    (both opened without following links, so a swap after the checks is refused too), at most
    ``limit`` bytes."""
    try:
        dfd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _NOFOLLOW)
    except OSError as exc:
        raise InvalidModel(f"the folder cannot be opened ({exc.strerror}; symlinks are refused)") from None
    try:
        fd = os.open(name, os.O_RDONLY | _NOFOLLOW, dir_fd=dfd)
    except FileNotFoundError:
        raise InvalidModel(f"no {name}") from None
    except OSError as exc:
        raise InvalidModel(f"{name} cannot be opened ({exc.strerror}; symlinks are refused)") from None
    finally:
        os.close(dfd)
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise InvalidModel(f"{name} is not a regular file")
        if st.st_size > limit:
            raise InvalidModel(f"{name} is larger than {limit} bytes")
        return f.read(limit + 1)


def _str_list(desc: dict, key: str) -> list[str]:
    v = desc.get(key)
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise InvalidModel(f"{key!r} must be a list of strings")
    return v


def _description(raw: bytes, model_id: str) -> dict[str, Any]:
    try:
        desc = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise InvalidModel(f"{MODEL_JSON} is not JSON ({exc.__class__.__name__})") from None
    if not isinstance(desc, dict):
        raise InvalidModel(f"{MODEL_JSON} must hold an object, not {type(desc).__name__}")
    if desc.get("id") != model_id:
        raise InvalidModel(f"'id' {desc.get('id')!r} does not name its folder {model_id!r}")
    from pushlab.analysis.features import TASKS

    if desc.get("task") not in TASKS:
        raise InvalidModel(f"'task' must be one of {list(TASKS)}")
    for key in ("created", "dataset_hash"):
        if not isinstance(desc.get(key), str):
            raise InvalidModel(f"{key!r} must be a string")
    try:
        datetime.fromisoformat(desc["created"])
    except ValueError:
        raise InvalidModel("'created' must be an ISO 8601 time") from None
    for key in _STR_LIST_FIELDS:
        _str_list(desc, key)
    for key in ("metrics", "meta"):
        if not isinstance(desc.get(key, {}), dict):
            raise InvalidModel(f"{key!r} must be an object")
    return desc


def _arrays(raw: bytes) -> dict[str, np.ndarray]:
    try:
        with zipfile.ZipFile(BytesIO(raw)) as zf:
            if sum(i.file_size for i in zf.infolist()) > MAX_ARRAY_BYTES:
                raise InvalidModel(f"{ARRAYS} unpacks to more than {MAX_ARRAY_BYTES} bytes")
        with np.load(BytesIO(raw), allow_pickle=False) as z:
            return {k: z[k] for k in _ARRAY_FIELDS}
    except InvalidModel:
        raise
    except KeyError as exc:
        raise InvalidModel(f"{ARRAYS} lacks {exc}") from None
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise InvalidModel(f"{ARRAYS} cannot be read ({exc.__class__.__name__}: {exc})") from None


def _check_arrays(desc: dict, a: dict[str, np.ndarray]) -> None:
    """Shapes, dtypes and values that a nearest-centroid search over ``desc``'s features needs."""
    k, c, n_all = len(desc["features"]), len(desc["cluster_labels"]), len(desc["all_features"])
    idx = a["feature_index"]
    if k == 0 or c == 0:
        raise InvalidModel("a model needs at least one feature and one centroid")
    if idx.shape != (k,) or idx.dtype.kind not in "iu":
        raise InvalidModel(f"'feature_index' must be {k} integers")
    if ((idx < 0) | (idx >= n_all)).any():
        raise InvalidModel(f"'feature_index' must index the {n_all} features")
    if [desc["all_features"][i] for i in idx.tolist()] != desc["features"]:
        raise InvalidModel("'feature_index' does not point at 'features'")
    for key, shape in (("mean", (k,)), ("scale", (k,)), ("centroids", (c, k))):
        v = a[key]
        if v.shape != shape or v.dtype.kind not in "fiu":
            raise InvalidModel(f"{key!r} must be numbers of shape {shape}, got {v.dtype} {v.shape}")
        if not np.isfinite(v).all():
            raise InvalidModel(f"{key!r} holds NaN or inf")
    s = a["scale"].astype(float)
    if (s <= 0).any() or not np.isfinite(1.0 / s).all():
        raise InvalidModel("'scale' must be positive")
    if not set(desc["cluster_labels"]) <= set(desc["labels"]):
        raise InvalidModel("'cluster_labels' must be among 'labels'")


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
            if final.exists() or final.is_symlink():
                raise FileExistsError(f"model {model.id} already exists")
            os.rename(tmp, final)
            return final
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def folder(self, model_id: str) -> Path:
        """The model's folder, a real directory of the store (raises KeyError / InvalidModel)."""
        if not isinstance(model_id, str) or not MODEL_ID.match(model_id):
            raise KeyError(model_id)
        d = self.root / model_id
        if d.is_symlink():
            raise InvalidModel("the model folder is a symlink (nothing outside the store is followed)")
        if not d.is_dir():
            raise KeyError(model_id)
        if d.resolve().parent != self.root.resolve():
            raise InvalidModel("the model folder resolves outside the store")
        return d

    def load(self, model_id: str) -> Model:
        """The checked model; KeyError when there is no such folder, :class:`InvalidModel` (with the
        reason) when there is one that cannot be served."""
        d = self.folder(model_id)
        desc = _description(_read_inside(d, MODEL_JSON, MAX_JSON_BYTES), model_id)
        arrays = _arrays(_read_inside(d, ARRAYS, MAX_ARRAY_BYTES))
        _check_arrays(desc, arrays)
        try:
            return Model(
                id=desc["id"], task=desc["task"], created=desc["created"], dataset_hash=desc["dataset_hash"],
                all_features=desc["all_features"], features=desc["features"],
                cluster_labels=desc["cluster_labels"], labels=desc["labels"],
                metrics=desc.get("metrics", {}), meta=desc.get("meta", {}), **arrays,
            )
        except (TypeError, ValueError, ArithmeticError) as exc:
            raise InvalidModel(f"the model cannot be built ({exc})") from None

    def ids(self) -> list[str]:
        """Every entry of the store that looks like a model (valid or not): not hidden, a
        directory or a symlink, a well-formed id."""
        if not self.root.is_dir():
            return []
        return sorted(
            p.name for p in self.root.iterdir()
            if not p.name.startswith(".") and p.name != PROMOTED and MODEL_ID.match(p.name)
            and (p.is_symlink() or p.is_dir())
        )

    def load_all(self) -> list[Model]:
        out = []
        for i in self.ids():
            try:
                out.append(self.load(i))
            except (KeyError, InvalidModel):
                continue  # a foreign or broken folder is skipped, not fatal
        return out

    def count(self, task: str) -> int:
        return sum(1 for i in self.ids() if i.startswith(f"{task}-"))

    def promoted(self) -> dict[str, str]:
        """The promotion file's ``{task: model_id}``; raises :class:`InvalidModel` when it is
        malformed, ``{}`` when there is none."""
        p = self.root / PROMOTED
        if not p.exists() and not p.is_symlink():
            return {}
        try:
            raw = _read_inside(self.root.resolve(), PROMOTED, MAX_JSON_BYTES)  # the root may be a link
            doc = json.loads(raw)
        except (ValueError, RecursionError) as exc:
            raise InvalidModel(f"{PROMOTED}: {exc}") from None
        if not isinstance(doc, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in doc.items()):
            raise InvalidModel(f"{PROMOTED} must map task names to model ids")
        return doc

    def promote(self, model: Model) -> dict[str, str]:
        """Make ``model`` its task's default (atomically replaces the promotion file)."""
        try:
            current = self.promoted()
        except InvalidModel:
            current = {}
        current[model.task] = model.id
        self.root.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.root, prefix=".promoted-")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(current, f, indent=2, sort_keys=True)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.root / PROMOTED)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return current


def latest_by_task(models: list[Model]) -> dict[str, Model]:
    """The newest model of each task (by ``created``, then id)."""
    out: dict[str, Model] = {}
    for m in sorted(models, key=lambda m: (m.created, m.id)):
        out[m.task] = m
    return out
