"""Feedback around the walking pattern (after Kajita et al., ICRA 2010 "Biped walking
stabilization based on linear inverted pendulum tracking").

- Ankle damping control: each loaded sole's ankle pitch and roll move so that the sole's measured
  centre of pressure follows its reference (a leaky integrator).
- Foot force difference control: in double support the soles' heights move so that the measured
  left-right force difference follows the planned weight split.
- Trunk attitude: the stance hips correct the measured trunk roll and pitch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pushlab.robot import LEGS


@dataclass
class StabilizerGains:
    ankle_damping: float = 0.0  # rad/s of ankle angle per metre of CoP error (double support)
    ankle_damping_single: float = 1.0  # the same in single support
    ankle_leak_s: float = 0.4  # time constant pulling the ankle offsets back to zero
    ankle_limit_rad: float = 0.15
    force_diff: float = 1.0e-4  # m/s of height difference per newton of force-difference error
    force_leak_s: float = 0.2
    force_limit_m: float = 0.02
    heading: float = 1.0  # rad of stance-hip yaw per rad of trunk heading error
    trunk: float = 0.5  # rad of stance-hip correction per rad of trunk tilt


@dataclass
class StabilizerOutput:
    ankle_pitch: dict[str, float]
    ankle_roll: dict[str, float]
    foot_dz: dict[str, float]


def _clip(x: float, limit: float) -> float:
    return min(limit, max(-limit, float(x)))


@dataclass
class Stabilizer:
    gains: StabilizerGains = field(default_factory=StabilizerGains)
    dt: float = 0.005
    pitch: dict[str, float] = field(default_factory=lambda: dict.fromkeys(LEGS, 0.0))
    roll: dict[str, float] = field(default_factory=lambda: dict.fromkeys(LEGS, 0.0))
    dz: float = 0.0  # left sole raised by dz / 2, right lowered by dz / 2

    def update(
        self,
        foot_cop: list[list[float] | None],
        foot_force: list[float],
        cop_ref: dict[str, np.ndarray | None],
        share_left: float,
        double_support: bool,
        force_gain_scale: float = 1.0,
        ankle_gain_double: float | None = None,
    ) -> StabilizerOutput:
        g, dt = self.gains, self.dt
        for i, leg in enumerate(LEGS):
            ref = cop_ref.get(leg)
            cop = foot_cop[i]
            dp, dr = -self.pitch[leg] / g.ankle_leak_s, -self.roll[leg] / g.ankle_leak_s
            if ref is not None and cop is not None:
                ex, ey = ref[0] - cop[0], ref[1] - cop[1]
                k = g.ankle_damping_single
                if double_support:
                    k = g.ankle_damping if ankle_gain_double is None else ankle_gain_double
                dp += k * ex  # toe down moves the CoP forward
                dr -= k * ey  # right edge down moves the CoP to the right
            self.pitch[leg] = _clip(self.pitch[leg] + dp * dt, g.ankle_limit_rad)
            self.roll[leg] = _clip(self.roll[leg] + dr * dt, g.ankle_limit_rad)
        ddz = -self.dz / g.force_leak_s
        if double_support:
            total = foot_force[0] + foot_force[1]
            diff_ref = (2.0 * share_left - 1.0) * total
            diff = foot_force[0] - foot_force[1]
            ddz += force_gain_scale * g.force_diff * (diff - diff_ref)  # the overloaded sole goes up
        self.dz = _clip(self.dz + ddz * dt, g.force_limit_m)
        return StabilizerOutput(
            ankle_pitch=dict(self.pitch),
            ankle_roll=dict(self.roll),
            foot_dz={"left": self.dz / 2.0, "right": -self.dz / 2.0},
        )
