"""Training: features -> ranking -> scaler + KMeans(k = classes) -> Hungarian map -> held-out
evaluation, with the paper's raw-trajectory K-means and a logistic-regression ceiling beside it.

Held-out data: either a second dataset (``test_dataset``, other seeds), or a stratified split of
the one dataset by episode seed (within each class, every ``TEST_EVERY``-th seed in seed order
is held out), so no test episode's seed is ever seen in training.

Figures are the caller's: :func:`train` takes a :class:`FigureWriter` (the classifier service
passes its Rerun one), so this module imports no service and no recording library.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Protocol

import numpy as np

from pushlab.analysis import features as F
from pushlab.analysis.dataset import store as dstore
from pushlab.analysis.mapping import hungarian_map, scores
from pushlab.analysis.model import Model
from pushlab.analysis.model_store import FIGURES, ModelStore
from pushlab.robot import LEGS

TEST_EVERY = 4
#: A class needs this share of the training rows (and 2 rows) to get a cluster: K-means cannot
#: give a cluster to one or two points. Held-out rows of a class without one count as errors.
MIN_CLASS_FRACTION = 0.1
K_CANDIDATES: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 24)
N_INIT = 10
#: Overall K-means accuracy the paper reports, and the deep-learning study of Semwal, Mondal & Nandi (2017).
PAPER_KMEANS = 0.60275
SEMWAL_2017_DEEP = 0.8928


@dataclass
class Split:
    train: list[dict]
    test: list[dict]


def clustered_classes(y: np.ndarray, min_fraction: float = MIN_CLASS_FRACTION) -> list[str]:
    """The classes frequent enough in the training split to be given a cluster."""
    values, counts = np.unique(np.asarray(y, dtype=str), return_counts=True)
    need = max(2, int(np.ceil(min_fraction * len(y))))
    return [str(v) for v, c in zip(values, counts, strict=True) if c >= need]


def split_by_seed(rows: list[dict], label: str, every: int = TEST_EVERY) -> Split:
    train, test = [], []
    for lab in sorted({str(r[label]) for r in rows}):
        group = sorted((r for r in rows if str(r[label]) == lab), key=lambda r: int(r["seed"]))
        for i, r in enumerate(group):
            (test if i % every == every - 1 else train).append(r)
    return Split(train, test)


def _kmeans(X: np.ndarray, k: int, seed: int):
    from sklearn.cluster import KMeans

    return KMeans(n_clusters=k, n_init=N_INIT, random_state=seed).fit(X)


def _fit_selected(X: np.ndarray, y: np.ndarray, labels: list[str], seed: int):
    """Scaler + KMeans on ``X``; returns (mean, scale, centroids, cluster labels, train acc)."""
    mean = X.mean(0)
    scale = X.std(0)
    scale[scale == 0] = 1.0
    Z = (X - mean) / scale
    km = _kmeans(Z, len(labels), seed)
    cl = hungarian_map(km.labels_, y, len(labels), labels)
    acc = float(np.mean(np.asarray(cl, dtype=object)[km.labels_] == y))
    return mean, scale, km.cluster_centers_, cl, acc


def choose_features(
    X: np.ndarray, y: np.ndarray, labels: list[str], ranking: str, seed: int
) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Rank features on the training split and keep the top k with the best training accuracy
    (the smallest k among ties). Returns (scores, selected indices, the k sweep)."""
    sc = F.rank_features(X, y, ranking, seed)
    sweep, best = [], None
    for k in sorted({min(k, X.shape[1]) for k in K_CANDIDATES}):
        idx = F.select_top(sc, k)
        acc = _fit_selected(X[:, idx], y, labels, seed)[4]
        sweep.append({"k": int(k), "train_accuracy": acc})
        if best is None or acc > best[1] + 1e-9:
            best = (idx, acc)
    return sc, best[0], sweep


def _reference_kmeans(Xtr, ytr, Xte, yte, labels, seed, scaled: bool) -> dict:
    if scaled:
        mean, scale = Xtr.mean(0), Xtr.std(0)
        scale[scale == 0] = 1.0
        Xtr, Xte = (Xtr - mean) / scale, (Xte - mean) / scale
    km = _kmeans(Xtr, len(labels), seed)
    cl = np.asarray(hungarian_map(km.labels_, ytr, len(labels), labels), dtype=object)
    pred = km.predict(Xte)
    out = scores(yte, cl[pred], pred, None, labels)
    out["train_accuracy"] = float(np.mean(cl[km.labels_] == ytr))
    return out


def _joint_only(Xtr, ytr, Xte, yte, labels, names, ranking, seed) -> dict:
    """The same selection restricted to the hip / knee / ankle statistics (the paper's joints)."""
    cols = np.array([i for i, n in enumerate(names) if n.split("_")[0] in LEGS])
    _, idx, _ = choose_features(Xtr[:, cols], ytr, labels, ranking, seed)
    sel = cols[idx]
    out = _reference_kmeans(Xtr[:, sel], ytr, Xte[:, sel], yte, labels, seed, scaled=True)
    out["features"] = [names[i] for i in sel]
    return out


def _reference_logreg(Xtr, ytr, Xte, yte, labels) -> dict:
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if len(set(ytr)) < 2:
        return {"accuracy": None}
    clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=5000)).fit(Xtr, ytr)
    pred = clf.predict(Xte)
    return {"accuracy": float(np.mean(pred == yte)), "n": int(len(yte))}


class FigureWriter(Protocol):
    """Writes a model's figures to ``path`` (the service passes the Rerun writer; the core knows
    no recording library): scaled train / test points with their labels and clusters, the
    held-out scores."""

    def __call__(
        self, path: Path, model: Model, Ztr: np.ndarray, ytr: np.ndarray, ctr: np.ndarray,
        Zte: np.ndarray, yte: np.ndarray, cte: np.ndarray, held: dict,
    ) -> None: ...


@dataclass
class _Data:
    """The training and held-out rows of one task as labels and feature matrices."""

    split: Split
    ytr: np.ndarray
    yte: np.ndarray
    Xtr: np.ndarray
    Xte: np.ndarray
    labels: list[str]  # the classes given a cluster
    every_class: list[str]
    names: list[str]


def _load(task: str, dataset: str | Path, test_dataset: str | Path | None) -> _Data:
    label_col = F.TASK_LABEL[task]
    rows = dstore.read_rows(Path(dataset))
    if test_dataset is not None:
        split = Split(rows, dstore.read_rows(Path(test_dataset)))
    else:
        split = split_by_seed(rows, label_col)
    if not split.train or not split.test:
        raise ValueError("need training and held-out episodes (dataset too small?)")
    ytr, yte = F.labels(task, split.train), F.labels(task, split.test)
    labels = clustered_classes(ytr)
    every_class = sorted(set(ytr.tolist()) | set(yte.tolist()))
    if len(labels) < 2:
        raise ValueError(f"the training split holds one {label_col} class only: {labels}")
    Xtr, Xte = F.feature_matrix(task, split.train), F.feature_matrix(task, split.test)
    return _Data(split, ytr, yte, Xtr, Xte, labels, every_class, list(F.feature_names(task)))


def _references(d: _Data, idx: np.ndarray, ranking: str, seed: int) -> dict:
    """The reference classifiers beside ours, and the literature's numbers."""
    Rtr, Rte = F.raw_matrix(d.split.train), F.raw_matrix(d.split.test)
    return {
        "kmeans_raw_trajectories": _reference_kmeans(Rtr, d.ytr, Rte, d.yte, d.labels, seed, scaled=False),
        "kmeans_all_features": _reference_kmeans(d.Xtr, d.ytr, d.Xte, d.yte, d.labels, seed, scaled=True),
        "kmeans_joint_features": _joint_only(d.Xtr, d.ytr, d.Xte, d.yte, d.labels, d.names, ranking, seed),
        "logistic_regression": _reference_logreg(d.Xtr, d.ytr, d.Xte, d.yte, d.labels),
        "logistic_regression_selected": _reference_logreg(d.Xtr[:, idx], d.ytr, d.Xte[:, idx], d.yte, d.labels),
        "paper_kmeans": PAPER_KMEANS,
        "semwal_2017_deep": SEMWAL_2017_DEEP,
    }


def _metrics(d: _Data, held: dict, train_acc: float, rank: np.ndarray, sweep: list[dict], split_name: str,
             ranking: str) -> dict:
    return {
        "held_out": held,
        "classes": d.every_class,
        "class_counts_train": {c: int(np.sum(d.ytr == c)) for c in d.every_class},
        "train_accuracy": train_acc,
        "n_train": len(d.split.train),
        "n_test": len(d.split.test),
        "test_seeds": sorted(int(r["seed"]) for r in d.split.test),
        "split": split_name,
        "ranking": ranking,
        "feature_scores": {d.names[i]: float(rank[i]) for i in np.argsort(-rank)},
        "k_sweep": sweep,
    }


def _meta(dataset: str | Path, test_dataset: str | Path | None, seed: int, t0: float) -> dict:
    cores = {str((dstore.read_manifest(Path(p)) or {}).get("core_sha256")) for p in (dataset, test_dataset) if p}
    return {
        "core_sha256": sorted(cores),
        "core_mismatch": len(cores) > 1,  # train and test data came from different simulator code
        "dataset": str(Path(dataset).resolve()),
        "test_dataset": str(Path(test_dataset).resolve()) if test_dataset else None,
        "test_dataset_hash": dstore.dataset_hash(Path(test_dataset)) if test_dataset else None,
        "seed": seed,
        "train_seconds": round(time.perf_counter() - t0, 3),
    }


def _new_model(task: str, d: _Data, idx: np.ndarray, fit: tuple, dataset: str | Path,
               store: ModelStore | None) -> Model:
    """The fitted model, named ``<task>-v<NNN>-<8 hex>`` (version: the store's count + 1)."""
    mean, scale, cent, cl, _ = fit
    dhash = dstore.dataset_hash(Path(dataset))
    created = datetime.now(UTC)
    digest = hashlib.sha256(cent.tobytes() + dhash.encode() + created.isoformat().encode()).hexdigest()[:8]
    version = (store.count(task) + 1) if store else 1
    return Model(
        id=f"{task}-v{version:03d}-{digest}",
        task=task,
        created=created.isoformat(timespec="milliseconds"),
        dataset_hash=dhash,
        all_features=d.names,
        features=[d.names[i] for i in idx],
        feature_index=idx,
        mean=mean,
        scale=scale,
        centroids=cent,
        cluster_labels=cl,
        labels=d.labels,
    )


def train(
    task: str,
    dataset: str | Path,
    models: str | Path | None = None,
    test_dataset: str | Path | None = None,
    ranking: str = "anova",
    seed: int = 0,
    figures: FigureWriter | None = None,
) -> tuple[Model, Path | None]:
    """Train and evaluate one model; save it when ``models`` is given, with the figures that
    ``figures`` writes (none without a writer)."""
    t0 = time.perf_counter()
    F.check_task(task)
    d = _load(task, dataset, test_dataset)
    rank, idx, sweep = choose_features(d.Xtr, d.ytr, d.labels, ranking, seed)
    fit = _fit_selected(d.Xtr[:, idx], d.ytr, d.labels, seed)
    mean, scale, train_acc = fit[0], fit[1], fit[4]
    store = ModelStore(models) if models is not None else None
    model = _new_model(task, d, idx, fit, dataset, store)
    pred = model.predict(d.Xte)
    Zte = (d.Xte[:, idx] - mean) / scale
    held = scores(d.yte, pred["label"], pred["cluster"], Zte, d.every_class) | {"classes": d.every_class}
    split_name = "test_dataset" if test_dataset is not None else f"every {TEST_EVERY}th seed per class"
    model.metrics = _metrics(d, held, train_acc, rank, sweep, split_name, ranking)
    model.metrics["references"] = _references(d, idx, ranking, seed)
    model.meta = _meta(dataset, test_dataset, seed, t0)
    if store is None:
        return model, None
    staging = store.staging()
    if figures is not None:
        Ztr = (d.Xtr[:, idx] - mean) / scale
        tr_clusters = model.predict(d.Xtr)["cluster"]
        figures(staging / FIGURES, model, Ztr, d.ytr, tr_clusters, Zte, d.yte, pred["cluster"], held)
    return model, store.save(model, staging)
