"""One classify request, the same for REST and Zenoh: ``{"task", "model_id"?, "episodes"}`` or
``{"task", "model_id"?, "features"}`` -> ``{"predictions": [...]}``.

Errors are :class:`ClassifyError` with the HTTP status the REST edge answers (422 bad input,
404 unknown model, 503 no model yet); the Zenoh edge replies with the same status and reason.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from pushlab.analysis import features as F
from pushlab.classifier.registry import ModelNotFound, ModelRegistry, NoModel

SCHEMA = 1
MAX_VECTORS = 100_000
MAX_INT = 2**1023
BODY_KEYS = frozenset({"task", "model_id", "features", "episodes"})
#: Feature requests with at most this many vectors take the pure-Python prediction path.
SMALL_BATCH = 8
#: Smallest step of a posted episode's ``t`` (s): the features count ticks by time, and a step of
#: 5e-324 s makes that count infinite. The control rate is 200 Hz (5 ms).
MIN_T_STEP_S = 1e-6


class ClassifyError(Exception):
    """A classify request the service refuses, with the HTTP status it answers."""

    def __init__(self, status: int, detail: str):
        super().__init__(detail)
        self.status = status
        self.detail = detail


def _model(registry: ModelRegistry, task: Any, model_id: Any):
    if not isinstance(task, str) or task not in F.TASKS:
        raise ClassifyError(422, f"unknown task {task!r}; one of {list(F.TASKS)}")
    if model_id is not None and not isinstance(model_id, str):
        raise ClassifyError(422, "'model_id' must be a string")
    try:
        m = registry.get(task, model_id)
    except ModelNotFound:
        raise ClassifyError(404, f"unknown model {model_id!r}") from None
    except NoModel:
        raise ClassifyError(503, f"no {task} model is promoted yet") from None
    if m.task != task:
        raise ClassifyError(422, f"model {m.id} is a {m.task} model, not {task}")
    return m


def feature_rows(task: str, body: dict) -> np.ndarray:
    """The request's feature matrix (from ``features`` or computed from ``episodes``)."""
    has_f, has_e = "features" in body, "episodes" in body
    if has_f == has_e:
        raise ClassifyError(422, "give exactly one of 'features' or 'episodes'")
    if has_f:
        v = body["features"]
        if not isinstance(v, list) or not v:
            raise ClassifyError(422, "'features' must be a non-empty list of vectors")
        if len(v) > MAX_VECTORS:
            raise ClassifyError(422, f"at most {MAX_VECTORS} vectors per request")
        if not all(isinstance(r, list) for r in v):
            raise ClassifyError(422, "'features' must be a list of lists of numbers")
        n0 = len(v[0])
        if n0 == 0 or any(len(r) != n0 for r in v):
            raise ClassifyError(422, "every feature vector must have the same, non-zero length")
        if not set(map(type, itertools.chain.from_iterable(v))) <= {float, int}:
            raise ClassifyError(422, "'features' must hold numbers only (not strings, booleans or null)")
        try:
            X = np.asarray(v, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ClassifyError(422, "'features' must hold numbers within the float range") from None
        if not np.isfinite(X).all():
            raise ClassifyError(422, "'features' hold NaN or inf")
        return X
    eps = body["episodes"]
    if not isinstance(eps, list) or not eps:
        raise ClassifyError(422, "'episodes' must be a non-empty list of episode rows")
    out = []
    for i, row in enumerate(eps):
        out.append(_episode_row_features(task, i, row))
    return np.stack(out)


def _episode_row_features(task: str, i: int, row: Any) -> np.ndarray:
    """One posted episode's feature vector; every way a row can be malformed is a 422."""
    if isinstance(row, dict):
        if "gait" in row and not isinstance(row["gait"], str | None):
            raise ClassifyError(422, f"episode {i}: 'gait' must be a string")
        if "speed" in row and (isinstance(row["speed"], bool) or not isinstance(row["speed"], int | float | None)):
            raise ClassifyError(422, f"episode {i}: 'speed' must be a number")
        t = row.get("t")
        if isinstance(t, list) and len(t) > 1 and set(map(type, t)) <= {float, int}:
            try:
                step = float(np.min(np.diff(np.asarray(t, dtype=float))))
            except OverflowError:
                step = math.nan
            if step > 0 and not step >= MIN_T_STEP_S:
                raise ClassifyError(422, f"episode {i}: 't' steps must be at least {MIN_T_STEP_S} s")
    try:
        x = F.episode_features(task, row)
    except F.EpisodeError as exc:
        raise ClassifyError(422, f"episode {i}: {exc}") from None
    except (TypeError, ValueError, ArithmeticError) as exc:  # e.g. an integer beyond the float range
        raise ClassifyError(422, f"episode {i}: malformed values ({exc})") from None
    if not np.isfinite(x).all():
        raise ClassifyError(422, f"episode {i}: its features are not finite (values out of range)")
    return x


def _finite_answer(distances: Any) -> None:
    """Distances that overflowed (a feature near 1e308) give no nearest centroid: a 422, never a
    label picked among infinities."""
    if not np.isfinite(distances).all():
        raise ClassifyError(422, "the features are out of the model's range (distances overflow)")


def _small_features(body: dict) -> list[list[float]] | None:
    """The vectors of a small, well-formed ``features`` request (else None: the numpy path
    validates and reports)."""
    v = body.get("features")
    if "episodes" in body or not isinstance(v, list) or not 0 < len(v) <= SMALL_BATCH:
        return None
    n0 = len(v[0]) if isinstance(v[0], list) else 0
    for r in v:
        if not isinstance(r, list) or len(r) != n0 or n0 == 0:
            return None
        for x in r:
            if type(x) is float:
                if not math.isfinite(x):
                    return None
            elif type(x) is not int or not -MAX_INT < x < MAX_INT:  # an int past 1e308 overflows a float
                return None
    return v


def classify(body: Any, registry: ModelRegistry) -> dict[str, Any]:
    """Predictions for one parsed request body; raises :class:`ClassifyError`."""
    if not isinstance(body, dict):
        raise ClassifyError(422, "the body must be a JSON object")
    unknown = body.keys() - BODY_KEYS
    if unknown:
        raise ClassifyError(422, f"unknown fields {sorted(unknown)}; the body takes {sorted(BODY_KEYS)}")
    if "model_id" in body and not isinstance(body["model_id"], str):
        raise ClassifyError(422, "'model_id' must be a string")
    model = _model(registry, body.get("task"), body.get("model_id"))
    small = _small_features(body)
    if small is not None:
        try:
            rows = model.predict_rows(small)
        except ValueError as exc:
            raise ClassifyError(422, str(exc)) from None
        _finite_answer([d for r in rows for d in r[2]])
        mid = model.id
        preds = [{"label": lab, "cluster": c, "distances": d, "margin": g, "model_id": mid} for lab, c, d, g in rows]
        return {"schema": SCHEMA, "task": model.task, "model_id": mid, "predictions": preds}
    X = feature_rows(model.task, body)
    try:
        p = model.predict(X)
    except ValueError as exc:
        raise ClassifyError(422, str(exc)) from None
    _finite_answer(p["distances"])
    labels, clusters = p["label"].tolist(), p["cluster"].tolist()
    dist, margin = p["distances"].tolist(), p["margin"].tolist()
    mid = model.id
    preds = [
        {"label": lab, "cluster": c, "distances": d, "margin": g, "model_id": mid}
        for lab, c, d, g in zip(labels, clusters, dist, margin, strict=True)
    ]
    return {"schema": SCHEMA, "task": model.task, "model_id": model.id, "predictions": preds}
