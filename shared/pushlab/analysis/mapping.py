"""Cluster -> label assignment (Hungarian, scipy) and the clustering scores."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment


def contingency(clusters: np.ndarray, y: np.ndarray, n_clusters: int, labels: Sequence[str]) -> np.ndarray:
    """Counts (n_clusters, n_labels) of each label in each cluster (other labels ignored)."""
    idx = {lab: i for i, lab in enumerate(labels)}
    c = np.zeros((n_clusters, len(labels)), dtype=np.int64)
    for k, lab in zip(clusters, y, strict=True):
        if lab in idx:
            c[int(k), idx[lab]] += 1
    return c


def hungarian_map(clusters: np.ndarray, y: np.ndarray, n_clusters: int, labels: Sequence[str]) -> list[str]:
    """Label of each cluster maximising the matched count (one label per cluster; clusters left
    over when k > labels take their majority label)."""
    c = contingency(clusters, y, n_clusters, labels)
    rows, cols = linear_sum_assignment(-c)
    out = [labels[int(np.argmax(c[k]))] if c[k].any() else labels[0] for k in range(n_clusters)]
    for r, col in zip(rows, cols, strict=True):
        out[int(r)] = labels[int(col)]
    return out


def confusion(y_true: Sequence[str], y_pred: Sequence[str], labels: Sequence[str]) -> list[list[int]]:
    """Rows: true label, columns: predicted label (both in ``labels`` order)."""
    idx = {lab: i for i, lab in enumerate(labels)}
    m = np.zeros((len(labels), len(labels)), dtype=np.int64)
    for t, p in zip(y_true, y_pred, strict=True):
        if t in idx and p in idx:
            m[idx[t], idx[p]] += 1
    return m.tolist()


def scores(
    y_true: np.ndarray, y_pred: np.ndarray, clusters: np.ndarray, Z: np.ndarray | None, labels: Sequence[str]
) -> dict:
    """accuracy, confusion, ARI, NMI (clusters vs truth) and silhouette (of ``Z`` by cluster)."""
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score, silhouette_score

    out = {
        "n": int(len(y_true)),
        "accuracy": float(np.mean(np.asarray(y_true) == np.asarray(y_pred))) if len(y_true) else None,
        "confusion": confusion(list(y_true), list(y_pred), labels),
        "ari": float(adjusted_rand_score(y_true, clusters)),
        "nmi": float(normalized_mutual_info_score(y_true, clusters)),
        "silhouette": None,
    }
    if Z is not None and 1 < len(set(clusters.tolist())) < len(Z):
        out["silhouette"] = float(silhouette_score(Z, clusters))
    return out
