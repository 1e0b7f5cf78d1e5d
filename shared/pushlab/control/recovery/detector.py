"""Push detection from the pelvis accelerometer (the paper's sensor) and the capture point.

A push is detected when the horizontal pelvis acceleration jumps away from the acceleration the
pattern expects, or when the capture point runs away from the pattern's (far and moving further).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Detection thresholds (documented in the README; false detections are tested over 60 s walks).
ACCEL_THRESHOLD = 7.0  # m/s^2 of horizontal pelvis acceleration beyond the pattern's (10 ms mean)
CP_THRESHOLD_M = 0.04  # capture-point error against the pattern
CP_GROWTH_MPS = 0.15  # ... and growing at least this fast
DETECT_REFRACTORY_S = 0.6


@dataclass
class PushDetector:
    dt: float
    accel_threshold: float = ACCEL_THRESHOLD
    cp_threshold: float = CP_THRESHOLD_M
    last_detection_t: float = -math.inf
    _last_err: float = 0.0
    detections: list[float] = field(default_factory=list)

    def update(self, t: float, accel_h: np.ndarray, accel_ref_h: np.ndarray, cp_err: np.ndarray) -> bool:
        """True on the tick a push is detected."""
        err = math.hypot(cp_err[0], cp_err[1])  # hot path (every tick): floats
        growth = (err - self._last_err) / self.dt
        self._last_err = err
        if t - self.last_detection_t < DETECT_REFRACTORY_S:
            return False
        jump = math.hypot(accel_h[0] - accel_ref_h[0], accel_h[1] - accel_ref_h[1])
        runaway = err > self.cp_threshold and growth > CP_GROWTH_MPS
        if jump > self.accel_threshold or runaway:
            self.last_detection_t = t
            self.detections.append(t)
            return True
        return False

    def push_over(self, accel_h: np.ndarray, accel_ref_h: np.ndarray) -> bool:
        """The acceleration is back near the pattern's: the push has stopped acting."""
        return math.hypot(accel_h[0] - accel_ref_h[0], accel_h[1] - accel_ref_h[1]) < 0.5 * self.accel_threshold
