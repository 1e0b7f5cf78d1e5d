"""Figures as PNG files: matplotlib's Agg canvas, no pyplot and no display.

A :class:`matplotlib.figure.Figure` bound to an Agg canvas holds no global state, so figures can
be drawn from worker threads (the classifier's training jobs) and from tests alike.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DPI = 150  # print quality at a column width of about 3.5 in
#: One colour per escalation step (matplotlib's tab10): grey for nothing, then blue, orange, green.
STEP_COLORS: tuple[str, ...] = ("#7f7f7f", "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure of ``width_in`` x ``height_in`` inches on an Agg canvas, laid out by constrained layout."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` as PNG (the parent folder is created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=DPI)
    return path
