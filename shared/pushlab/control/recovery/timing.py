"""Step timing and location from the estimated DCM (Khadiv et al., T-RO 2020, arXiv 1704.01271).

With the CoP on the stance sole u0, the DCM xi = c + c'/omega runs away as
xi(T) = u0 + (xi(t) - u0) exp(omega (T - t)). A step that lands at u_T at time T leaves the DCM
offset b = xi(T) - u_T. With sigma = exp(omega * remaining time) and du = u_T - u0 the touchdown
is linear: du + b = (xi(t) - u0) sigma. Substituting b, the cost

    w_u |du - du_nom|^2 + w_s (sigma - sigma_nom)^2 + w_b |b - b_nom|^2

is a box-bounded linear least-squares problem in (du_x, du_y, sigma) (``scipy.optimize.lsq_linear``),
solved again every control tick: the step lands where the DCM will be, minus the offset the walk
expects, as soon as the leg allows. The box is the leg's kinematic region (no cross-over) and the
swing time the foot needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

#: Weights on (du_x, du_y), sigma and (b_x, b_y) (reactive_planners' demo: 10, 10, 1, 100, 100).
W_STEP = 10.0
W_SIGMA = 1.0
W_OFFSET = 100.0


@dataclass(frozen=True)
class StepRegion:
    """Where and when the swing foot may land, relative to the stance sole centre (m, s)."""

    dx_min: float
    dx_max: float
    lateral_min: float  # toward the swing leg's own side (> 0: no cross-over)
    lateral_max: float
    side: float  # +1 for a left swing foot, -1 for a right one
    remaining_min: float
    remaining_max: float


@dataclass(frozen=True)
class StepSolution:
    target: np.ndarray  # (x, y) touchdown, world
    remaining: float  # s until touchdown
    offset: np.ndarray  # the DCM offset b at touchdown this gives


def solve_step(xi: np.ndarray, u0: np.ndarray, omega: float, nominal_du: np.ndarray, nominal_remaining: float,
               nominal_offset: np.ndarray, region: StepRegion) -> StepSolution:
    """The touchdown (position and time) closest to the nominal that keeps the DCM offset near its nominal."""
    e = np.asarray(xi, dtype=float) - np.asarray(u0, dtype=float)
    ru, rs, rb = math.sqrt(W_STEP), math.sqrt(W_SIGMA), math.sqrt(W_OFFSET)
    rem_lo = max(region.remaining_min, 1e-3)
    rem_hi = max(region.remaining_max, rem_lo + 1e-3)
    sig_lo, sig_hi = math.exp(omega * rem_lo), math.exp(omega * rem_hi)
    sig_nom = math.exp(omega * min(max(nominal_remaining, rem_lo), rem_hi))
    a = np.array([
        [ru, 0.0, 0.0],
        [0.0, ru, 0.0],
        [0.0, 0.0, rs],
        [-rb, 0.0, rb * e[0]],
        [0.0, -rb, rb * e[1]],
    ])
    y = np.array([ru * nominal_du[0], ru * nominal_du[1], rs * sig_nom, rb * nominal_offset[0], rb * nominal_offset[1]])
    lat = sorted((region.side * region.lateral_min, region.side * region.lateral_max))
    lo = np.array([region.dx_min, lat[0], sig_lo])
    hi = np.array([region.dx_max, lat[1], sig_hi])
    z = lsq_linear(a, y, bounds=(lo, hi), method="bvls").x
    du, sigma = z[:2], float(z[2])
    return StepSolution(np.asarray(u0, dtype=float) + du, math.log(sigma) / omega, e * sigma - du)


def reference_dcm(zmp_ref: np.ndarray, k: int, dt: float, omega: float) -> np.ndarray:
    """The DCM the ZMP reference implies at tick ``k``: xi(t) = int omega exp(-omega (s - t)) p(s) ds."""
    future = zmp_ref[k:]
    w = np.exp(-omega * dt * np.arange(len(future)))
    w *= (1.0 - math.exp(-omega * dt))
    tail = math.exp(-omega * dt * len(future))  # the last reference held beyond the end
    return w @ future + tail * future[-1]


class DcmTracker:
    """The estimated DCM the touchdown is solved from: low-passed (touchdown impacts shake the
    velocity estimate), less its steady lead on the pattern's, learnt while walking unpushed."""

    def __init__(self, dt: float, filter_s: float, learn_s: float):
        self.alpha = 1.0 - math.exp(-dt / filter_s)
        self.learn = dt / learn_s
        self.xi: np.ndarray | None = None
        self.bias = np.zeros(2)

    def update(self, xi: np.ndarray, xi_err: np.ndarray, walking: bool) -> None:
        self.xi = xi.copy() if self.xi is None else self.xi + self.alpha * (xi - self.xi)
        if walking:
            self.bias += self.learn * (xi_err - self.bias)

    @property
    def value(self) -> np.ndarray:
        return self.xi - self.bias
