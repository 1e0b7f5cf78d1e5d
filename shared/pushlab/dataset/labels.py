"""Episode labels that are computed from the log (the region of the paper's Fig. 1).

Region rule (documented in ``docs/classifier.md``): over the post-push window
``[t_push, t_push + REGION_WINDOW_S]`` the per-tick ZMP regions of ``log["region"]`` are counted;
if any tick is ``outside`` the label is ``outside``, else it is the safe region where the ZMP
spent the most ticks (ties broken in ``REGIONS`` order). Without a push the whole episode counts.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pushlab.support import REGIONS

#: Length of the post-push window that decides the region label, s.
REGION_WINDOW_S = 1.0
OUTSIDE = "outside"
SAFE_REGIONS: tuple[str, ...] = tuple(r for r in REGIONS if r != OUTSIDE)


def region_label(t: np.ndarray, region: Sequence[str], t_push: float | None) -> str:
    """The Fig. 1 region of a (pushed) trajectory: ``outside`` if the ZMP ever leaves."""
    t = np.asarray(t, dtype=float)
    reg = np.asarray(region, dtype=object)
    if t_push is not None:
        m = (t >= t_push) & (t <= t_push + REGION_WINDOW_S)
        reg = reg[m]
    if len(reg) == 0:
        return OUTSIDE
    if np.any(reg == OUTSIDE):
        return OUTSIDE
    counts = [int(np.sum(reg == r)) for r in SAFE_REGIONS]
    return SAFE_REGIONS[int(np.argmax(counts))]
