"""Training: features -> ranking -> scaler + KMeans(k = classes) -> Hungarian map -> held-out
evaluation, with references beside it, each named for what it is:

- the model (``held_out``): K-means on ANOVA-selected features. The selection is supervised (the
  ANOVA F score and the choice of k read the training labels), the clustering is not; the
  Hungarian map reads the training labels to name the clusters.
- ``kmeans_laplacian_selected``: the same K-means on features chosen without labels (Laplacian
  score on a k-nearest-neighbour graph, k features by silhouette): unsupervised up to the map.
- ``kmeans_all_features``, ``kmeans_joint_features``, ``kmeans_raw_trajectories`` (the paper's).
- supervised ceilings on the same features: ``logistic_regression`` and ``hist_gradient_boosting``.
- gait only: ``kmeans_with_com_height`` and ``kmeans_com_height_alone``, the estimated COM height
  the gait features leave out (the commanded hip height read back).
- ``learning_curve``: held-out accuracy against the number of training episodes (PNG beside the model).

Every held-out score has accuracy after the Hungarian map, ARI and NMI (``mapping.scores``).

Held-out data: either a second dataset (``test_dataset``, other seeds), or a stratified split of
the one dataset by episode seed (within each class, every ``TEST_EVERY``-th seed in seed order
is held out), so no test episode's seed is ever seen in training.

Figures are the caller's: :func:`train` takes a :class:`FigureWriter` (the classifier service
passes its Rerun one), so this module imports no service and no recording library.
"""

from __future__ import annotations

import functools
import hashlib
import io
import time
from collections.abc import Sequence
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
    """The same selection restricted to the hip / knee / ankle statistics (the paper's joints),
    per leg or pooled over the stance legs."""
    cols = np.array([i for i, n in enumerate(names) if n.split("_")[0] in (*LEGS, F.STANCE_PREFIX)])
    _, idx, _ = choose_features(Xtr[:, cols], ytr, labels, ranking, seed)
    sel = cols[idx]
    out = _reference_kmeans(Xtr[:, sel], ytr, Xte[:, sel], yte, labels, seed, scaled=True)
    out["features"] = [names[i] for i in sel]
    return out


def _supervised(name: str, Xtr, ytr, Xte, yte, seed: int) -> dict:
    """A supervised classifier's held-out accuracy, ARI and NMI (its predictions as clusters)."""
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if len(set(ytr)) < 2:
        return {"accuracy": None}
    if name == "logistic_regression":
        clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=5000))
    else:
        # the default 20 rows a leaf would leave a few dozen episodes unsplit
        clf = HistGradientBoostingClassifier(min_samples_leaf=max(2, min(20, len(ytr) // 8)), random_state=seed)
    pred = clf.fit(Xtr, ytr).predict(Xte)
    return {
        "accuracy": float(np.mean(pred == yte)),
        "ari": float(adjusted_rand_score(yte, pred)),
        "nmi": float(normalized_mutual_info_score(yte, pred)),
        "n": int(len(yte)),
    }


def _majority(ytr: np.ndarray, yte: np.ndarray) -> dict:
    """The floor: every held-out episode given the training split's most frequent class."""
    values, counts = np.unique(ytr.astype(str), return_counts=True)
    top = str(values[int(np.argmax(counts))])
    return {"accuracy": float(np.mean(yte.astype(str) == top)), "class": top, "ari": 0.0, "nmi": 0.0,
            "n": int(len(yte))}


def laplacian_scores(X: np.ndarray, n_neighbors: int = 5) -> np.ndarray:
    """Laplacian score of each feature (He, Cai & Niyogi 2005), no labels: how well it keeps the
    neighbourhoods of the standardised data (heat-kernel k-NN graph). Lower is better; a
    constant feature scores ``inf``."""
    from sklearn.neighbors import kneighbors_graph

    Z = _standardise(X)
    k = max(1, min(n_neighbors, len(Z) - 1))
    dist = kneighbors_graph(Z, k, mode="distance").toarray()
    d2 = dist**2
    t = float(d2[dist > 0].mean()) if (dist > 0).any() else 1.0
    S = np.where(dist > 0, np.exp(-d2 / t), 0.0)
    S = np.maximum(S, S.T)
    deg = S.sum(1)
    L = np.diag(deg) - S
    out = np.full(X.shape[1], np.inf)
    for j in range(X.shape[1]):
        f = X[:, j] - (X[:, j] @ deg) / deg.sum()
        den = float(f @ (deg * f))
        if den > 1e-12 and np.ptp(X[:, j]) > 0:
            out[j] = float(f @ L @ f) / den
    return out


def _standardise(X: np.ndarray) -> np.ndarray:
    sd = X.std(0)
    sd[sd == 0] = 1.0
    return (X - X.mean(0)) / sd


def choose_unsupervised(X: np.ndarray, n_clusters: int, seed: int) -> tuple[np.ndarray, list[dict]]:
    """Features ranked by Laplacian score, k by the silhouette of K-means on them (no labels)."""
    from sklearn.metrics import silhouette_score

    order = np.argsort(laplacian_scores(X), kind="stable")
    finite = int(np.sum(np.isfinite(laplacian_scores(X))))
    sweep, best = [], None
    for k in sorted({min(k, max(1, finite)) for k in K_CANDIDATES}):
        idx = order[:k]
        Z = _standardise(X[:, idx])
        km = _kmeans(Z, n_clusters, seed)
        sil = float(silhouette_score(Z, km.labels_)) if 1 < len(set(km.labels_)) < len(Z) else -1.0
        sweep.append({"k": int(k), "silhouette": sil})
        if best is None or sil > best[1] + 1e-9:
            best = (idx, sil)
    return best[0], sweep


def _laplacian_kmeans(d: _Data, seed: int) -> dict:
    idx, sweep = choose_unsupervised(d.Xtr, len(d.labels), seed)
    out = _reference_kmeans(d.Xtr[:, idx], d.ytr, d.Xte[:, idx], d.yte, d.labels, seed, scaled=True)
    return out | {"features": [d.names[i] for i in idx], "k_sweep": sweep,
                  "selection": "Laplacian score, k by silhouette (no labels)"}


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


def check_detector(task: str, *datasets: str | Path | None) -> None:
    """ValueError if a region dataset's labels were counted from another push detector than the
    one its features use (a generated folder's manifest says which; a folder without a manifest
    is taken as it is)."""
    if task != "region":
        return
    for p in datasets:
        manifest = dstore.read_manifest(Path(p)) if p is not None else None
        if manifest is not None and manifest.get("push_detector") != F.PUSH_DETECTOR:
            raise ValueError(f"{p}: its region labels were counted from the push detector "
                             f"{manifest.get('push_detector') or 'before ' + F.PUSH_DETECTOR!r}, its features "
                             f"use {F.PUSH_DETECTOR!r}: generate the dataset again")


def _load(task: str, dataset: str | Path, test_dataset: str | Path | None) -> _Data:
    check_detector(task, dataset, test_dataset)
    label_col = F.TASK_LABEL[task]
    rows = dstore.read_rows(Path(dataset))
    if test_dataset is not None:
        split = Split(rows, dstore.read_rows(Path(test_dataset)))
    else:
        split = split_by_seed(rows, label_col)
    if not split.train or not split.test:
        raise ValueError("need training and held-out episodes (dataset too small?)")
    if any(r.get(label_col) is None for r in split.train + split.test):
        raise ValueError(f"the dataset has no {label_col!r} labels (written before they existed): generate it again")
    ytr, yte = F.labels(task, split.train), F.labels(task, split.test)
    labels = clustered_classes(ytr)
    every_class = sorted(set(ytr.tolist()) | set(yte.tolist()))
    if len(labels) < 2:
        raise ValueError(f"the training split holds one {label_col} class only: {labels}")
    Xtr, Xte = F.feature_matrix(task, split.train), F.feature_matrix(task, split.test)
    return _Data(split, ytr, yte, Xtr, Xte, labels, every_class, list(F.feature_names(task)))


def _references(task: str, d: _Data, idx: np.ndarray, ranking: str, seed: int) -> dict:
    """The reference classifiers beside ours, and the literature's numbers."""
    Rtr, Rte = F.raw_matrix(d.split.train), F.raw_matrix(d.split.test)
    out = {
        "kmeans_laplacian_selected": _laplacian_kmeans(d, seed),
        "kmeans_raw_trajectories": _reference_kmeans(Rtr, d.ytr, Rte, d.yte, d.labels, seed, scaled=False),
        "kmeans_all_features": _reference_kmeans(d.Xtr, d.ytr, d.Xte, d.yte, d.labels, seed, scaled=True),
        "kmeans_joint_features": _joint_only(d.Xtr, d.ytr, d.Xte, d.yte, d.labels, d.names, ranking, seed),
        "logistic_regression": _supervised("logistic_regression", d.Xtr, d.ytr, d.Xte, d.yte, seed),
        "logistic_regression_selected": _supervised(
            "logistic_regression", d.Xtr[:, idx], d.ytr, d.Xte[:, idx], d.yte, seed),
        "hist_gradient_boosting": _supervised("hist_gradient_boosting", d.Xtr, d.ytr, d.Xte, d.yte, seed),
        "majority_class": _majority(d.ytr, d.yte),
        "paper_kmeans": PAPER_KMEANS,
        "semwal_2017_deep": SEMWAL_2017_DEEP,
    }
    if task == "gait":  # what the COM height (the commanded hip height read back) does
        Htr, Hte = F.com_height_matrix(d.split.train), F.com_height_matrix(d.split.test)
        with_h = (np.c_[d.Xtr[:, idx], Htr], np.c_[d.Xte[:, idx], Hte])
        out["kmeans_with_com_height"] = _reference_kmeans(*with_h[:1], d.ytr, with_h[1], d.yte, d.labels, seed,
                                                          scaled=True)
        out["kmeans_com_height_alone"] = _reference_kmeans(Htr, d.ytr, Hte, d.yte, d.labels, seed, scaled=True)
    return out


#: The training-set sizes of the learning curve, as fractions of the training split.
CURVE_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)


def _subset(y: np.ndarray, fraction: float) -> np.ndarray:
    """The first ``fraction`` of each class's training rows (they are in seed order per class)."""
    keep = []
    for c in np.unique(y.astype(str)):
        rows = np.flatnonzero(y.astype(str) == c)
        keep.extend(rows[: max(1, int(np.ceil(fraction * len(rows))))])
    return np.sort(np.asarray(keep, dtype=int))


def learning_curve(d: _Data, ranking: str, seed: int, fractions=CURVE_FRACTIONS,
                   fixed: np.ndarray | None = None) -> list[dict]:
    """Held-out accuracy of the whole pipeline (selection, unless ``fixed`` features, and K-means
    refitted) and of the supervised ceilings, trained on growing shares of the training episodes."""
    out = []
    for f in fractions:
        sub = _subset(d.ytr, f)
        Xtr, ytr = d.Xtr[sub], d.ytr[sub]
        labels = clustered_classes(ytr)
        point: dict = {"n_train": int(len(sub)), "fraction": f}
        if len(labels) >= 2:
            idx = fixed if fixed is not None else choose_features(Xtr, ytr, labels, ranking, seed)[1]
            point["kmeans"] = _reference_kmeans(Xtr[:, idx], ytr, d.Xte[:, idx], d.yte, labels, seed,
                                                scaled=True)["accuracy"]
        else:
            point["kmeans"] = None
        for name in ("logistic_regression", "hist_gradient_boosting"):
            point[name] = _supervised(name, Xtr, ytr, d.Xte, d.yte, seed)["accuracy"]
        out.append(point)
    return out


LEARNING_CURVE_PNG = "learning_curve.png"


def learning_curve_png(curve: list[dict], task: str, n_test: int) -> bytes:
    """The learning curve as PNG bytes: accuracy against training episodes, the paper's and
    Semwal et al.'s figures as lines."""
    from pushlab.analysis.plotting import DPI, new_figure

    fig = new_figure(5.0, 3.4)
    ax = fig.add_subplot()
    n = [p["n_train"] for p in curve]
    for key, label, style in (
        ("kmeans", "K-means (ANOVA-selected features)", "o-"),
        ("logistic_regression", "logistic regression (supervised)", "s--"),
        ("hist_gradient_boosting", "gradient boosting (supervised)", "^--"),
    ):
        ax.plot(n, [np.nan if p.get(key) is None else p[key] for p in curve], style, label=label)
    ax.axhline(PAPER_KMEANS, color="grey", lw=0.8, ls=":", label="paper, K-means (60.3 %)")
    ax.axhline(SEMWAL_2017_DEEP, color="black", lw=0.8, ls=":", label="Semwal et al. 2017 (89.3 %)")
    ax.set_xlabel("training episodes")
    ax.set_ylabel(f"held-out accuracy (n = {n_test})")
    ax.set_ylim(0.0, 1.02)
    ax.set_title(f"{task}: learning curve")
    ax.legend(fontsize=7, loc="lower right")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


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
        # files in the datasets' trials/ folders that are not theirs: not read
        "ignored_files": {str(p): dstore.foreign_files(Path(p)) for p in (dataset, test_dataset) if p},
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


def _one_thread(fn):
    """Run ``fn`` with BLAS / OpenMP held to one thread: the data are small, and K-means' threads
    spinning on a busy machine made each fit ten times slower."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        import sklearn.cluster  # noqa: F401  (loads the OpenMP runtime, so that the limit reaches it)
        import sklearn.ensemble  # noqa: F401
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):
            return fn(*args, **kwargs)

    return wrapper


@_one_thread
def train(
    task: str,
    dataset: str | Path,
    models: str | Path | None = None,
    test_dataset: str | Path | None = None,
    ranking: str = "anova",
    seed: int = 0,
    figures: FigureWriter | None = None,
    curve_png: str | Path | None = None,
    features: Sequence[str] | None = None,
) -> tuple[Model, Path | None]:
    """Train and evaluate one model; save it when ``models`` is given, with the figures that
    ``figures`` writes (none without a writer) and the learning curve's PNG (also written to
    ``curve_png`` when given). ``features``: use exactly these (no selection; e.g. what the
    controller can sense in the loop)."""
    t0 = time.perf_counter()
    F.check_task(task)
    d = _load(task, dataset, test_dataset)
    fixed = None
    if features is None:
        rank, idx, sweep = choose_features(d.Xtr, d.ytr, d.labels, ranking, seed)
    else:
        unknown = [f for f in features if f not in d.names]
        if unknown or not features or len(set(features)) != len(features):
            raise ValueError(f"unknown features {unknown or list(features)} for task {task!r} (give each once); "
                             f"one of {list(d.names)}")
        rank, sweep = F.rank_features(d.Xtr, d.ytr, ranking, seed), []
        idx = fixed = np.asarray([d.names.index(f) for f in features], dtype=int)
    fit = _fit_selected(d.Xtr[:, idx], d.ytr, d.labels, seed)
    mean, scale, train_acc = fit[0], fit[1], fit[4]
    store = ModelStore(models) if models is not None else None
    model = _new_model(task, d, idx, fit, dataset, store)
    pred = model.predict(d.Xte)
    Zte = (d.Xte[:, idx] - mean) / scale
    held = scores(d.yte, pred["label"], pred["cluster"], Zte, d.every_class) | {"classes": d.every_class}
    split_name = "test_dataset" if test_dataset is not None else f"every {TEST_EVERY}th seed per class"
    model.metrics = _metrics(d, held, train_acc, rank, sweep, split_name, ranking)
    model.metrics["selection"] = (f"fixed by the caller: {list(features or [])}" if fixed is not None else
                                  f"{ranking} (supervised: ranks and picks k with the training labels)")
    model.metrics["references"] = _references(task, d, idx, ranking, seed)
    model.metrics["learning_curve"] = learning_curve(d, ranking, seed, fixed=fixed)
    model.meta = _meta(dataset, test_dataset, seed, t0)
    png = learning_curve_png(model.metrics["learning_curve"], task, len(d.split.test))
    if curve_png is not None:
        dstore.atomic_write_bytes(Path(curve_png), png)
    if store is None:
        return model, None
    staging = store.staging()
    (staging / LEARNING_CURVE_PNG).write_bytes(png)
    if figures is not None:
        Ztr = (d.Xtr[:, idx] - mean) / scale
        tr_clusters = model.predict(d.Xtr)["cluster"]
        figures(staging / FIGURES, model, Ztr, d.ytr, tr_clusters, Zte, d.yte, pred["cluster"], held)
    return model, store.save(model, staging)
