"""Training on a tiny synthetic gait dataset writes the figures beside the model: the Rerun
recording and the same pictures as PNG (confusion matrix, PCA by cluster and by label)."""

from __future__ import annotations

import numpy as np
from PIL import Image

from pushlab.analysis.dataset import store
from pushlab.analysis.dataset.schema import FLOAT_TICK_COLUMNS, STR_TICK_COLUMNS
from pushlab.analysis.model_store import FIGURES
from pushlab.analysis.plotting import DPI
from pushlab.analysis.training import train
from pushlab.classifier.figures import CONFUSION_PNG, PCA_PNG, record_figures
from pushlab.config import GAITS
from pushlab.robot import CLASSIFIED_JOINTS
from pushlab.vocabulary import Region, Strategy, Support

T = 400
DT = 1 / 200
EPISODES_PER_GAIT = 12
GAIT_PAIR = ("normal", "crouch3")


def gait_row(trial: int, gait: str, rng: np.random.Generator) -> dict:
    """One episode row: joints swinging at the gait cycle, deeper knees and a lower COM when crouched."""
    crouch = GAIT_PAIR.index(gait)
    t = np.arange(T) * DT
    phase = 2 * np.pi * t / (2 * GAITS[gait].step_period)
    row: dict = {name: 0.01 * rng.standard_normal(T) for name in FLOAT_TICK_COLUMNS}
    for j in CLASSIFIED_JOINTS:
        row[j] = (0.3 + 0.2 * crouch) * np.sin(phase) + 0.2 * crouch + 0.02 * rng.standard_normal(T)
        row[f"{j}_vel"] = np.gradient(row[j], DT)
    row.update(t=t, com_z=(0.60 - 0.05 * crouch) + 0.002 * rng.standard_normal(T),
               accel_z=9.81 + np.sin(phase) + 0.05 * rng.standard_normal(T))
    strings = {"region_ticks": Region.SINGLE_SUPPORT_SAFE, "support_ticks": Support.LEFT,
               "strategy_ticks": Strategy.WALK}
    row |= {name: [str(strings[name])] * T for name in STR_TICK_COLUMNS}
    row.update(trial=trial, seed=100 + trial, kind="gait", gait=gait, speed=0.25, steps=6, control_hz=200, config="{}",
               push_level=None, region=None, impulse=None, push_time=None, phase=None, direction=None,
               strategy=None, recovered=None, fallen=False, n_ticks=T)
    return row


def _png_shape(path) -> tuple[int, ...]:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB")).shape


def test_training_writes_the_confusion_and_pca_pngs_beside_the_recording(tmp_path):
    rng = np.random.default_rng(0)
    for i in range(2 * EPISODES_PER_GAIT):
        store.write_row(tmp_path / "data", gait_row(i, GAIT_PAIR[i % 2], rng))
    model, folder = train("gait", tmp_path / "data", tmp_path / "models", figures=record_figures)
    assert model.metrics["held_out"]["accuracy"] == 1.0  # two well separated gaits
    assert {FIGURES, CONFUSION_PNG, PCA_PNG} <= {p.name for p in folder.iterdir()}
    assert _png_shape(folder / PCA_PNG) == (round(4.8 * DPI), round(11.0 * DPI), 3)
    side = 2.2 + 0.75 * len(model.metrics["classes"])  # the confusion matrix grows with the classes
    assert _png_shape(folder / CONFUSION_PNG) == (round(side * DPI), round((side + 1.0) * DPI), 3)
    assert not [p for p in (tmp_path / "models").iterdir() if p.name.startswith(".")]  # staging renamed


def test_without_a_figure_writer_no_pictures_are_written(tmp_path):
    rng = np.random.default_rng(1)
    for i in range(2 * EPISODES_PER_GAIT):
        store.write_row(tmp_path / "data", gait_row(i, GAIT_PAIR[i % 2], rng))
    _, folder = train("gait", tmp_path / "data", tmp_path / "models")
    assert not {FIGURES, CONFUSION_PNG, PCA_PNG} & {p.name for p in folder.iterdir()}
