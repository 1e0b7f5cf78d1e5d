"""Episode labels that are computed from the log (the region of the paper's Fig. 1).

Region rule (documented in ``docs/classifier.md``): over the post-push window
``[t_push, t_push + REGION_WINDOW_S]`` the per-tick ZMP regions of ``log["region"]`` are counted
and the label is the region where the ZMP spent the most ticks (ties broken in ``Region``
order); a fall inside the window makes it ``outside``. "Outside if it ever leaves" is not used:
the measured ZMP of an unpushed walk already touches the sole edge for a few ticks at every heel
strike, so every episode would be ``outside``. Without a push the whole episode counts.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pushlab.analysis.features import REGION_WINDOW_S
from pushlab.vocabulary import Region

OUTSIDE = Region.OUTSIDE


def region_label(t: np.ndarray, region: Sequence[str], t_push: float | None, fell: bool = False) -> str:
    """The Fig. 1 region where the post-push ZMP dwelt most (``outside`` after a fall)."""
    t = np.asarray(t, dtype=float)
    reg = np.asarray(region, dtype=object)
    if t_push is not None:
        end = t_push + REGION_WINDOW_S
        if fell and len(t) and t[-1] <= end:
            return OUTSIDE
        reg = reg[(t >= t_push) & (t <= end)]
    if len(reg) == 0:
        return OUTSIDE
    counts = [int(np.sum(reg == r)) for r in Region]
    return list(Region)[int(np.argmax(counts))]
