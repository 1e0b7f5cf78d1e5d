"""The walking pattern: the footstep plan, its ZMP reference and the preview-control COM pattern.

The pattern knows where the feet stand (``feet``: the footholds the plan was made from) and
which phase of the plan runs; the controller advances it one control period at a time.
"""

from __future__ import annotations

import numpy as np

from pushlab.config import Gait
from pushlab.control.footsteps import FootstepPlan, Phase, plan_walk, swing_profile
from pushlab.control.preview import PreviewController, preview_gains
from pushlab.control.tuning import FOLLOW_LANDING_MIN_M, PREVIEW_HORIZON_S


class WalkPattern:
    def __init__(self, gait: Gait, steps: int, speed: float, dt: float, z_c: float, com0: np.ndarray,
                 feet: dict[str, np.ndarray]):
        self.dt = dt
        self.plan = plan_walk(gait, steps, speed)
        self.feet = feet
        self.gains = preview_gains(dt, z_c, PREVIEW_HORIZON_S)
        self.preview = PreviewController(self.gains, com0[:2])
        self.phase_index = 0
        self.rebuild_reference()

    @property
    def phase(self) -> Phase:
        return self.plan.phases[self.phase_index]

    def rebuild_reference(self) -> None:
        self.zmp_ref = self.plan.zmp_reference(self.dt, self.plan.end_time + PREVIEW_HORIZON_S + self.dt)

    def zmp_ref_at(self, k: int) -> np.ndarray:
        return self.zmp_ref[min(k, len(self.zmp_ref) - 1)]

    def advance_preview(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(ZMP reference now, COM reference x y) after one preview-control period at tick ``k``."""
        n = self.gains.horizon
        last = len(self.zmp_ref) - 1
        future = self.zmp_ref[min(k + 1, last) : min(k + 1 + n, last + 1)]
        if len(future) < n:
            future = np.vstack([future, np.repeat(self.zmp_ref[-1:], n - len(future), axis=0)])
        ref_now = self.zmp_ref[min(k, last)]
        return ref_now, self.preview.step(ref_now, future)[:, 0]

    def replace_plan(self, plan: FootstepPlan, index: int) -> None:
        """A re-plan from phase ``index`` on (a capture step or an early touchdown)."""
        self.plan = plan
        self.phase_index = index
        self.rebuild_reference()

    def restart(self, com_xy: np.ndarray, com_vel_xy: np.ndarray, zmp_xy: np.ndarray | None,
                report: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The COM pattern restarts from a measured state; returns its jump (position, velocity),
        zero unless ``report``."""
        old = self.preview.state[:, :2].copy()
        self.preview.reset(com_xy, com_vel_xy, zmp_xy)
        if not report:
            return np.zeros(2), np.zeros(2)
        return self.preview.state[:, 0] - old[:, 0], self.preview.state[:, 1] - old[:, 1]

    def follow_landing(self, i: int, leg: str, landed: np.ndarray) -> np.ndarray | None:
        """A planned step landed off its target (after a slip or a push): the plan and the
        pattern translate by the landing error, so the walk goes on from where the robot is.

        Feet, footholds, ZMP reference and pattern move together, so the joint targets do not
        jump; only the pattern's notion of "where" changes. Returns the translation, if any.
        """
        delta = landed - self.plan.phases[i].swing_to
        if float(np.hypot(*delta)) < FOLLOW_LANDING_MIN_M:
            return None
        for ph in self.plan.phases[i + 1 :]:
            for name in ("zmp_from", "zmp_to", "swing_from", "swing_to"):
                pos = getattr(ph, name)
                if pos is not None:
                    setattr(ph, name, pos + delta)
        self.plan.phases[i].swing_to = landed.copy()
        for foot in self.feet.values():
            foot[:2] += delta
        self.preview.state[:, 0] += delta
        self.rebuild_reference()
        return delta


class PatternBlend:
    """What a target still lags a restarted pattern by, faded out with continuous position and
    velocity: offset(s) = (dp + dv s) (1 - h(s / T)), h the minimum-jerk profile."""

    def __init__(self, duration: float):
        self.duration = duration
        self.dp = np.zeros(2)
        self.dv = np.zeros(2)
        self.age = duration

    def _at(self, age: float) -> tuple[np.ndarray, np.ndarray]:
        if age >= self.duration:
            return np.zeros(2), np.zeros(2)
        s = age / self.duration
        h, _ = swing_profile(s)
        dh = 30.0 * s * s * (1.0 - s) ** 2 / self.duration
        base = self.dp + self.dv * age
        return base * (1.0 - h), self.dv * (1.0 - h) - base * dh

    def restart(self, dp: np.ndarray, dv: np.ndarray) -> None:
        """The pattern jumped by ``dp`` (position) and ``dv`` (velocity): carry it over from here."""
        off, vel = self._at(self.age)
        self.dp, self.dv, self.age = off + dp, vel + dv, 0.0

    def step(self, dt: float) -> np.ndarray:
        """This tick's offset (then one period older)."""
        off, _ = self._at(self.age)
        self.age += dt
        return off
