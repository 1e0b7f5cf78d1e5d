"""A trained classifier as plain arrays: scaler, centroids and the cluster -> label map.

Prediction is a nearest-centroid search in numpy (no scikit-learn at serve time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Model:
    id: str
    task: str
    created: str  # ISO 8601, UTC
    dataset_hash: str
    all_features: list[str]  # the task's full feature vector, in order
    features: list[str]  # the selected ones, in model order
    feature_index: np.ndarray  # (k,) int: positions of ``features`` in ``all_features``
    mean: np.ndarray  # (k,) scaler
    scale: np.ndarray  # (k,)
    centroids: np.ndarray  # (c, k), in scaled units
    cluster_labels: list[str]  # label of each centroid (Hungarian map)
    labels: list[str]  # the task's classes
    metrics: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.feature_index = np.asarray(self.feature_index, dtype=np.int64)
        self.mean = np.asarray(self.mean, dtype=float)
        self.scale = np.asarray(self.scale, dtype=float)
        self.centroids = np.asarray(self.centroids, dtype=float)
        self._inv_scale = 1.0 / self.scale
        # plain-list copies for the pure-Python path of single requests
        self._py = (self.mean.tolist(), self._inv_scale.tolist(), self.centroids.tolist(),
                    self.feature_index.tolist())
        self._c2 = (self.centroids**2).sum(1)
        self._label_arr = np.asarray(self.cluster_labels, dtype=object)

    def select(self, X: np.ndarray) -> np.ndarray:
        """Rows of full feature vectors or of the selected features -> selected features."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2:
            raise ValueError("features must be a list of equal-length vectors")
        n = X.shape[1]
        if n == len(self.features):
            return X
        if n == len(self.all_features):
            return X[:, self.feature_index]
        raise ValueError(
            f"feature vectors must have {len(self.features)} values (the model's features) "
            f"or {len(self.all_features)} (all {self.task} features), got {n}"
        )

    def distances(self, Xsel: np.ndarray) -> np.ndarray:
        z = (Xsel - self.mean) * self._inv_scale
        if len(z) <= 64:  # small batches: direct differences (fewer numpy calls, exact)
            diff = z[:, None, :] - self.centroids[None, :, :]
            return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
        d2 = np.einsum("ij,ij->i", z, z)[:, None] - 2.0 * (z @ self.centroids.T) + self._c2[None, :]
        return np.sqrt(np.maximum(d2, 0.0))

    def predict(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Nearest centroid: cluster, label, distances (n, c) and margin (2nd - 1st distance)."""
        d = self.distances(self.select(X))
        cluster = np.argmin(d, axis=1)
        if d.shape[1] > 1:
            part = np.partition(d, 1, axis=1)
            margin = part[:, 1] - part[:, 0]
        else:
            margin = np.full(len(d), np.inf)
        return {"cluster": cluster, "label": self._label_arr[cluster], "distances": d, "margin": margin}

    def predict_rows(self, rows: list[list[float]]) -> list[tuple[str, int, list[float], float]]:
        """Pure-Python nearest centroid for a few validated vectors: (label, cluster, distances,
        margin) each. Same numbers as :meth:`predict`; it skips numpy's per-call dispatch, which
        dominates (and misses the cache) when a request holds one vector."""
        mean, inv, cents, index = self._py
        n_sel, n_all = len(mean), len(self.all_features)
        out = []
        for x in rows:
            if len(x) != n_sel:
                if len(x) != n_all:
                    self.select(np.zeros((1, len(x))))  # raises the length error
                x = [x[i] for i in index]
            z = [(a - m) * s for a, m, s in zip(x, mean, inv, strict=True)]
            d = [math.sqrt(sum((zi - ci) * (zi - ci) for zi, ci in zip(z, c, strict=True))) for c in cents]
            k = min(range(len(d)), key=d.__getitem__)
            two = sorted(d)[:2]
            out.append((self.cluster_labels[k], k, d, two[1] - two[0] if len(two) > 1 else math.inf))
        return out

    def info(self) -> dict[str, Any]:
        """The JSON description (``GET /v1/models/{id}``)."""
        return {
            "id": self.id,
            "task": self.task,
            "created": self.created,
            "dataset_hash": self.dataset_hash,
            "features": list(self.features),
            "all_features": list(self.all_features),
            "labels": list(self.labels),
            "cluster_labels": list(self.cluster_labels),
            "metrics": self.metrics,
            "meta": self.meta,
        }
