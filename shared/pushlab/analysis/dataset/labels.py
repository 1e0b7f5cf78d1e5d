"""Episode labels computed from the log: the ZMP region (the paper's Fig. 1) and the strategy
the recovery needed.

Region rule (documented in ``docs/classifier.md``), predictive: ``t0`` is the push as the robot
detects it (``features.detect_push``, from the sensed arrays), and over ``[t0 + EARLY_S,
t0 + REGION_WINDOW_S]`` (after everything the region features read) the per-tick ZMP regions of
``log["region"]`` are counted; the label is the region where the ZMP spent the most ticks (ties
broken in ``Region`` order). A tick counts as ``outside`` only when the ZMP is outside the support
polygon itself (``log["margin"]`` < 0, or no ZMP): ticks in the safety margin band between the
shrunk and the real polygon count for no region. A fall inside the window makes it ``outside``.
Without a push the whole episode counts.

Strategy need: ``fall`` when the robot fell, else the strongest recovery strategy the controller
used (step > hip > ankle; ``ankle`` also when the walking controller's ankle control alone held it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pushlab.analysis.features import EARLY_S, REGION_WINDOW_S
from pushlab.vocabulary import FALL_NEED, RECOVERY_STRATEGIES, Region

OUTSIDE = Region.OUTSIDE
FALL = FALL_NEED
STRATEGY_NEEDS: tuple[str, ...] = (*(str(s) for s in RECOVERY_STRATEGIES), FALL)


def region_label(
    t: np.ndarray,
    region: Sequence[str],
    t_detect: float | None,
    fell: bool = False,
    margin: Sequence[float] | None = None,
) -> str:
    """The Fig. 1 region where the ZMP dwelt most after the features' window (``outside`` after a
    fall, or when the ZMP was mostly outside the support polygon itself)."""
    t = np.asarray(t, dtype=float)
    reg = np.asarray(region, dtype=object)
    keep = np.ones(len(t), dtype=bool)
    if margin is not None:
        m = np.asarray(margin, dtype=float)
        band = (reg == OUTSIDE) & np.isfinite(m) & (m >= 0.0)  # inside the polygon, in the safety band
        keep &= ~band
    if t_detect is not None:
        start, end = t_detect + EARLY_S, t_detect + REGION_WINDOW_S
        if fell and len(t) and t[-1] <= end:
            return OUTSIDE
        keep &= (t >= start) & (t <= end)
    reg = reg[keep]
    if len(reg) == 0:
        return OUTSIDE
    counts = [int(np.sum(reg == r)) for r in Region]
    return list(Region)[int(np.argmax(counts))]


def strategy_need(fell: bool, strongest_used: str | None) -> str:
    """``fall``, or the strongest strategy used (``ankle`` when none beyond walking was needed)."""
    if fell:
        return FALL
    return strongest_used if strongest_used in STRATEGY_NEEDS else str(RECOVERY_STRATEGIES[0])
