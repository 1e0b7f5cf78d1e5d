"""Leg-to-leg clearance of a planned swing: the robot's own model posed along the swing.

A cross-over step passes close to the stance leg. The legs collide in the model (``biped.xml``,
class 4), so a swing planned through the other leg would trip on it: it is checked before it is
planned, with the trunk upright, moving from where it is to where the push takes it, at the
gait's hip height, both legs by the controller's IK, and MuJoCo's distance between every pair of
leg geoms (thigh, shank, sole) at samples of the swing. Planning time only (a capture step),
never per tick; one model per thread (``mujoco.MjData`` is not shared).
"""

from __future__ import annotations

import threading

import mujoco
import numpy as np

from pushlab import robot
from pushlab.control.footsteps import Phase, swing_sole
from pushlab.control.posture import LegIK

#: The parts of each leg checked against the other leg's.
LEG_PARTS: tuple[str, ...] = ("thigh", "shank", "sole")
#: Swing phase fractions at which the posture is checked (touchdown included).
SAMPLES: tuple[float, ...] = (0.3, 0.45, 0.6, 0.7, 0.8, 0.9, 1.0)
#: Distances beyond this are not computed exactly (``mj_geomDistance``'s cut-off), m.
CUTOFF_M = 0.2


class LegClearance:
    """The smallest distance between the two legs' geoms in given postures."""

    def __init__(self) -> None:
        self.model = m = robot.load_model()
        self.data = mujoco.MjData(m)
        self.ik = LegIK(robot.geometry())
        self.qadr = np.array([m.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        name = lambda leg, part: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_{part}")  # noqa: E731
        self.pairs = [(name("left", a), name("right", b)) for a in LEG_PARTS for b in LEG_PARTS]
        self.data.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]

    def posture(self, base: np.ndarray, left_sole: np.ndarray, right_sole: np.ndarray) -> float:
        """Smallest leg-to-leg distance (m, negative when they overlap) with the trunk upright at
        ``base`` and the soles' centres at ``left_sole`` / ``right_sole`` (x y z)."""
        m, d = self.model, self.data
        d.qpos[0:3] = base
        d.qpos[self.qadr] = self.ik.solve(base, left_sole, right_sole)
        mujoco.mj_kinematics(m, d)
        return min(mujoco.mj_geomDistance(m, d, a, b, CUTOFF_M, None) for a, b in self.pairs)

    def swing(self, ph: Phase, lift: float, hip_height: float, trunk_from: np.ndarray,
              trunk_to: np.ndarray) -> float:
        """Smallest leg-to-leg distance over ``SAMPLES`` of single-support swing ``ph``, the trunk
        (x y) moving from ``trunk_from`` (where it is) to ``trunk_to`` (where it will be at
        touchdown, e.g. the capture point) at ``hip_height``."""
        stance = np.array([*ph.zmp_from[:2], 0.0])
        a, b = np.asarray(trunk_from, dtype=float)[:2], np.asarray(trunk_to, dtype=float)[:2]
        out = CUTOFF_M
        for s in SAMPLES:
            _, sole = swing_sole(ph, ph.t0 + s * ph.duration, lift)
            xy = a + s * (b - a)
            left, right = (stance, sole) if ph.stance == "left" else (sole, stance)
            out = min(out, self.posture(np.array([xy[0], xy[1], hip_height]), left, right))
        return out


_local = threading.local()


def leg_clearance() -> LegClearance:
    """This thread's checker (built on first use)."""
    c = getattr(_local, "checker", None)
    if c is None:
        c = _local.checker = LegClearance()
    return c
