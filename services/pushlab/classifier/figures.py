"""The paper's Figs. 10 and 11 beside the model: a Rerun recording (the only Rerun import of the
classifier) and the same pictures as PNG for a paper or a README: a PCA of the selected features
coloured by cluster and by true label with the centroids (``pca_clusters.png``), and the held-out
confusion matrix (``confusion_matrix.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pushlab.analysis.model import Model
from pushlab.analysis.plotting import new_figure, save_png

APP_ID = "pushlab_classifier"
CONFUSION_PNG = "confusion_matrix.png"
PCA_PNG = "pca_clusters.png"
PALETTE = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75]],
    dtype=np.uint8,
)


def _colors(idx) -> np.ndarray:
    return PALETTE[np.asarray(idx, dtype=int) % len(PALETTE)]


def pca_basis(Z: np.ndarray, k: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Mean and the first ``k`` principal axes of ``Z`` (zero-padded below ``k`` features)."""
    mu = Z.mean(0)
    _, _, vt = np.linalg.svd(Z - mu, full_matrices=False)
    comp = vt[:k]
    if comp.shape[0] < k:
        comp = np.vstack([comp, np.zeros((k - comp.shape[0], Z.shape[1]))])
    return mu, comp


def _log_points(rec, rr, path: str, p: np.ndarray, color_idx, text: list[str]) -> None:
    rec.log(path, rr.Points2D(p, colors=_colors(color_idx), labels=text, radii=0.05))


def _log_confusion(rec, rr, model: Model, conf: np.ndarray, held: dict) -> None:
    rec.log("confusion", rr.Tensor(conf.astype(np.float32), dim_names=("true", "predicted")))
    classes = held.get("classes", model.labels)
    rows = ["| true \\ predicted | " + " | ".join(classes) + " |"]
    rows.append("|---" * (len(classes) + 1) + "|")
    for lab, r in zip(classes, conf, strict=True):
        rows.append(f"| {lab} | " + " | ".join(str(int(v)) for v in r) + " |")
    text = (
        f"# {model.id}\n\nheld-out accuracy {held['accuracy']:.3f}, ARI {held['ari']:.3f}, "
        f"NMI {held['nmi']:.3f}\n\nfeatures: {', '.join(model.features)}\n\n" + "\n".join(rows)
    )
    rec.log("summary", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN))


def record_figures(path: Path, model: Model, Ztr, ytr, ctr, Zte, yte, cte, held: dict) -> None:
    """Write ``path`` (.rrd): train/test points by cluster and by label, centroids, confusion, and
    the learning curve (``learning_curve/*`` on the ``training_episodes`` timeline)."""
    import rerun as rr

    rec = rr.RecordingStream(APP_ID, recording_id=model.id)
    rec.save(str(path))
    mu, comp = pca_basis(Ztr)
    lab_idx = {lab: i for i, lab in enumerate(model.labels)}
    for split, Z, y, c in (("train", Ztr, ytr, ctr), ("test", Zte, yte, cte)):
        p = (Z - mu) @ comp.T
        _log_points(rec, rr, f"{split}/by_cluster", p, c, [model.cluster_labels[int(k)] for k in c])
        _log_points(rec, rr, f"{split}/by_label", p, [lab_idx.get(str(v), 0) for v in y], [str(v) for v in y])
    cen = (model.centroids - mu) @ comp.T
    rec.log("centroids", rr.Points2D(cen, colors=_colors(np.arange(len(cen))), labels=model.cluster_labels,
                                     radii=0.15))
    _log_confusion(rec, rr, model, np.asarray(held["confusion"]), held)
    _log_learning_curve(rec, rr, model.metrics.get("learning_curve") or [])
    rec.flush()
    rec.disconnect()  # closes the file before the model folder is renamed into place
    write_confusion_png(path.parent / CONFUSION_PNG, model, held)
    write_pca_png(path.parent / PCA_PNG, model, (Ztr, ytr, ctr), (Zte, yte, cte), held)


#: The learning curve's series: K-means and the two supervised ceilings (``training.learning_curve``).
CURVE_SERIES: tuple[str, ...] = ("kmeans", "logistic_regression", "hist_gradient_boosting")
#: The learning curve's timeline in the recording.
CURVE_TIMELINE = "training_episodes"


def _log_learning_curve(rec, rr, curve: list[dict]) -> None:
    """Held-out accuracy per series against the number of training episodes (its own timeline)."""
    for name in CURVE_SERIES:
        points = [(p["n_train"], p[name]) for p in curve if p.get(name) is not None]
        if points:
            n, acc = zip(*points, strict=True)
            rec.send_columns(f"learning_curve/{name}", indexes=[rr.TimeColumn(CURVE_TIMELINE, sequence=n)],
                             columns=rr.Scalars.columns(scalars=np.asarray(acc, dtype=float)))


def _scores_line(held: dict) -> str:
    return f"held-out accuracy {held['accuracy']:.3f}, ARI {held['ari']:.3f}, NMI {held['nmi']:.3f} (n = {held['n']})"


def write_confusion_png(path: Path, model: Model, held: dict) -> Path:
    """The held-out confusion matrix: counts, shaded by the share of each true class (recall)."""
    conf = np.asarray(held["confusion"], dtype=float)
    classes = list(held.get("classes", model.labels))
    share = conf / np.maximum(conf.sum(1, keepdims=True), 1.0)
    size = 2.2 + 0.75 * len(classes)
    fig = new_figure(size + 1.0, size)
    ax = fig.add_subplot()
    im = ax.imshow(share, cmap="Blues", vmin=0.0, vmax=1.0)
    for (i, j), n in np.ndenumerate(conf):
        ax.text(j, i, f"{int(n)}\n{100 * share[i, j]:.0f} %", ha="center", va="center", fontsize=8,
                color="white" if share[i, j] > 0.6 else "black")
    ticks = np.arange(len(classes))
    ax.set_xticks(ticks, classes, rotation=30, ha="right")
    ax.set_yticks(ticks, classes)
    ax.set_xlabel("predicted label")
    ax.set_ylabel("true label")
    ax.set_title(f"{model.id}\n{_scores_line(held)}", fontsize=9)
    fig.colorbar(im, ax=ax, label="share of the true class", shrink=0.8)
    return save_png(fig, path)


def write_pca_png(path: Path, model: Model, train: tuple, test: tuple, held: dict) -> Path:
    """Train (dots) and held-out (crosses) episodes on the first two principal axes of the scaled
    selected features, coloured by cluster (left) and by true label (right), with the centroids."""
    Ztr = train[0]
    mu, comp = pca_basis(Ztr)
    total = float(np.var(Ztr - mu, axis=0).sum()) or 1.0
    share = np.var((Ztr - mu) @ comp.T, axis=0) / total
    classes = list(held.get("classes", model.labels))
    color = {lab: _colors(i) / 255.0 for i, lab in enumerate(classes)}  # a cluster in its label's colour
    fig = new_figure(11.0, 4.8)
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    for ax, by_cluster in zip(axes, (True, False), strict=True):
        _scatter_split(ax, model, train, mu, comp, color, by_cluster, "o")
        _scatter_split(ax, model, test, mu, comp, color, by_cluster, "x")
        cen = (model.centroids - mu) @ comp.T
        ax.scatter(cen[:, 0], cen[:, 1], marker="X", s=160, c=[color[lab] for lab in model.cluster_labels],
                   edgecolors="black", linewidths=1.0, zorder=3)
        ax.set_xlabel(f"principal axis 1 ({100 * share[0]:.0f} % of the variance)")
        ax.set_title("by cluster (X: centroids)" if by_cluster else "by true label", fontsize=9)
        ax.grid(True, color="0.92", linewidth=0.6)
        ax.legend(fontsize=7, loc="best", markerscale=0.8)
    axes[0].set_ylabel(f"principal axis 2 ({100 * share[1]:.0f} % of the variance)")
    fig.suptitle(f"{model.id}: K-means on {len(model.features)} scaled features; dots train, crosses held out\n"
                 f"{_scores_line(held)}", fontsize=10)
    return save_png(fig, path)


def _scatter_split(ax, model: Model, split: tuple, mu, comp, color: dict, by_cluster: bool, marker: str) -> None:
    """One split's points by cluster or by true label (legend entries from the training dots only)."""
    Z, y, c = split
    p = (np.asarray(Z) - mu) @ comp.T
    keys = np.asarray(c, dtype=int) if by_cluster else np.asarray(y, dtype=str)
    for key in np.unique(keys):
        lab = model.cluster_labels[int(key)] if by_cluster else str(key)
        mask = keys == key
        ax.scatter(p[mask, 0], p[mask, 1], s=18, marker=marker, c=[color.get(lab, (0.5, 0.5, 0.5))], alpha=0.8,
                   linewidths=1.0, label=(f"cluster {int(key)} \u2192 {lab}" if by_cluster else lab)
                   if marker == "o" else None)
