"""The paper's Figs. 10 and 11 as a Rerun recording beside the model (the only Rerun import of
the classifier): a PCA of the selected features coloured by cluster and by true label, the
centroids, and the confusion matrix."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pushlab.analysis.model import Model

APP_ID = "pushlab_classifier"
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
    """Write ``path`` (.rrd): train/test points by cluster and by label, centroids, confusion."""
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
    rec.flush()
    rec.disconnect()  # closes the file before the model folder is renamed into place
