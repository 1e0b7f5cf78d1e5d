"""How well the controller's estimator tracked the plant: its telemetry against ground truth.

Each command carries the estimate it was computed from (``JointCommand.est_*``); the command
answers the readings of a tick whose ground truth the plant knows. Errors are RMS over the
episode's ticks. Position and yaw are not observable from the robot's sensors, so
``com_pos_rms_m`` includes the estimator's drift and ``orientation_rms_rad`` its yaw drift;
``tilt_rms_rad`` is the observable part (roll and pitch).
"""

from __future__ import annotations

import math

from pushlab.state import JointCommand
from pushlab.world.truth import GroundTruth


def _quat_angle(a, b) -> float:
    """The rotation angle between two unit quaternions (w, x, y, z)."""
    dot = abs(sum(x * y for x, y in zip(a, b, strict=True)))
    return 2.0 * math.acos(min(1.0, dot))


def _tilt(quat) -> tuple[float, float, float]:
    """The body's up axis in the world, ``R e_z``."""
    w, x, y, z = quat
    return 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)


def _sq(a, b) -> float:
    return sum((x - y) * (x - y) for x, y in zip(a, b, strict=True))


class EstimationScore:
    """Squared errors summed over the ticks of an episode.

    Hot path (every tick): ``add`` keeps the compared values; the errors are summed ``FOLD_TICKS``
    ticks at a time and when the score is read (``n``, ``summary``), in the same order and the same
    arithmetic as tick by tick."""

    FOLD_TICKS = 256

    def __init__(self) -> None:
        self._n = 0
        self._sums = dict.fromkeys(("base_vel", "com_vel", "com_pos", "orientation", "tilt"), 0.0)
        self._pending: list[tuple] = []  # (estimate, truth) of base velocity, COM velocity, COM, orientation

    def add(self, truth: GroundTruth, cmd: JointCommand) -> None:
        self._pending.append((cmd.est_base_linvel, truth.base_linvel, cmd.est_com_vel, truth.com_vel, cmd.est_com,
                              truth.com, cmd.est_base_quat, truth.base_quat))
        if len(self._pending) >= self.FOLD_TICKS:
            self._fold()

    @property
    def n(self) -> int:
        """The ticks scored."""
        return self._n + len(self._pending)

    def _fold(self) -> None:
        s = self._sums
        for est_vel, vel, est_com_vel, com_vel, est_com, com, est_quat, quat in self._pending:
            s["base_vel"] += _sq(est_vel, vel)
            s["com_vel"] += _sq(est_com_vel, com_vel)
            s["com_pos"] += _sq(est_com, com)
            s["orientation"] += _quat_angle(est_quat, quat) ** 2
            a, b = _tilt(est_quat), _tilt(quat)
            cos_tilt = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
            s["tilt"] += math.acos(min(1.0, max(-1.0, cos_tilt))) ** 2
        self._n += len(self._pending)
        self._pending.clear()

    def summary(self) -> dict:
        """``base_vel_rms_mps``, ``com_vel_rms_mps``, ``com_pos_rms_m``, ``orientation_rms_rad``, ``tilt_rms_rad``."""
        names = {"base_vel": "base_vel_rms_mps", "com_vel": "com_vel_rms_mps", "com_pos": "com_pos_rms_m",
                 "orientation": "orientation_rms_rad", "tilt": "tilt_rms_rad"}
        self._fold()
        if not self._n:
            return dict.fromkeys(names.values())
        return {names[k]: math.sqrt(v / self._n) for k, v in self._sums.items()}
