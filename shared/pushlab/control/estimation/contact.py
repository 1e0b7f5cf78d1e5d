"""Foot contact from the measured normal force: a Schmitt trigger with a dwell time."""

from __future__ import annotations

from dataclasses import dataclass

#: Thresholds for the 31 kg robot (W = 304 N): make at 0.3 W, break at 0.15 W, each held 10 ms.
MAKE_N = 90.0
BREAK_N = 45.0
DWELL_S = 0.010


@dataclass
class ContactDetector:
    """In contact once the force stays above ``MAKE_N`` for ``DWELL_S``; out once below ``BREAK_N``."""

    dt: float
    in_contact: bool = True  # the walk starts standing on both feet
    _held: float = 0.0

    def update(self, force_n: float) -> bool:
        crossing = force_n < BREAK_N if self.in_contact else force_n > MAKE_N
        self._held = self._held + self.dt if crossing else 0.0
        if crossing and self._held >= DWELL_S - 1e-12:
            self.in_contact, self._held = not self.in_contact, 0.0
        return self.in_contact
