"""ZMP preview control of the cart-table (linear inverted pendulum) model, Kajita et al. 2003.

State per horizontal axis x = [c, c', c''] (COM position, velocity, acceleration), input the COM
jerk, output the table-cart ZMP p = c - (z_c / g) c''. The servo form with integral action
(Katayama et al. 1985) gives u(k) = -Ki sum e - Kx x(k) - sum_j Gp(j) p_ref(k + j), gains from
the discrete algebraic Riccati equation (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from pushlab.config import GRAVITY


@dataclass(frozen=True)
class PreviewGains:
    dt: float
    z_c: float
    a: np.ndarray  # (3, 3)
    b: np.ndarray  # (3,)
    c: np.ndarray  # (3,)
    ki: float
    kx: np.ndarray  # (3,)
    gp: np.ndarray  # (N,) preview gains for p_ref(k+1) .. p_ref(k+N)

    @property
    def horizon(self) -> int:
        return len(self.gp)


def preview_gains(
    dt: float, z_c: float, horizon_s: float = 1.6, q_e: float = 1.0, r: float = 1e-6
) -> PreviewGains:
    a = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
    c = np.array([1.0, 0.0, -z_c / GRAVITY])
    # augmented system on [e, dx]: e(k+1) = e(k) + C A dx + C B du
    at = np.zeros((4, 4))
    at[0, 0] = 1.0
    at[0, 1:] = c @ a
    at[1:, 1:] = a
    bt = np.concatenate([[c @ b], b]).reshape(4, 1)
    qt = np.zeros((4, 4))
    qt[0, 0] = q_e
    p = solve_discrete_are(at, bt, qt, np.array([[r]]))
    s = float(r + (bt.T @ p @ bt)[0, 0])
    k = (bt.T @ p @ at) / s
    ki, kx = float(k[0, 0]), k[0, 1:].copy()
    ac = at - bt @ k
    n = int(round(horizon_s / dt))
    gp = np.zeros(n)
    gp[0] = -ki
    x = -ac.T @ p @ np.array([[1.0], [0.0], [0.0], [0.0]])
    for j in range(1, n):
        gp[j] = float((bt.T @ x)[0, 0]) / s
        x = ac.T @ x
    return PreviewGains(dt, z_c, a, b, c, ki, kx, gp)


class PreviewController:
    """Two decoupled axes (x, y) of the preview servo; ``step`` advances one control period."""

    def __init__(self, gains: PreviewGains, com_xy: np.ndarray):
        self.g = gains
        self.state = np.zeros((2, 3))
        self.state[:, 0] = com_xy
        self.err_sum = np.zeros(2)
        self._coef = (gains.c.tolist(), gains.kx.tolist(), gains.a.ravel().tolist(), gains.b.tolist())  # floats

    def reset(
        self, com_xy: np.ndarray, com_vel_xy: np.ndarray | None = None, zmp_xy: np.ndarray | None = None
    ):
        """Restart from a (measured) COM state, keeping the preview servo consistent with it."""
        self.state[:, 0] = com_xy
        self.state[:, 1] = 0.0 if com_vel_xy is None else com_vel_xy
        self.err_sum[:] = 0.0
        if zmp_xy is not None:  # acceleration that makes the table-cart ZMP equal zmp_xy
            self.state[:, 2] = (self.state[:, 0] - zmp_xy) * GRAVITY / self.g.z_c
        else:
            self.state[:, 2] = 0.0

    def zmp(self) -> np.ndarray:
        return self.state @ self.g.c

    def step(self, zmp_ref_now: np.ndarray, zmp_ref_future: np.ndarray) -> np.ndarray:
        """Advance one period with p_ref(k) and ``zmp_ref_future`` (N, 2) = p_ref(k+1 .. k+N).

        Hot path (every tick): the preview sum ``gp @ future`` in numpy, the 3-state servo of each
        axis in floats (``u = -ki e - kx x - gp p_ref``, ``x' = A x + B u``)."""
        g = self.g
        (c0, c1, c2), (k0, k1, k2), (a0, a1, a2, a3, a4, a5, a6, a7, a8), (b0, b1, b2) = self._coef
        preview = (g.gp @ zmp_ref_future).tolist()
        ref = zmp_ref_now.tolist()
        err = self.err_sum
        rows = []
        for i, (x0, x1, x2) in enumerate(self.state.tolist()):
            err[i] += (x0 * c0 + x1 * c1 + x2 * c2) - ref[i]
            u = -g.ki * err[i] - (x0 * k0 + x1 * k1 + x2 * k2) - preview[i]
            rows.append((a0 * x0 + a1 * x1 + a2 * x2 + b0 * u, a3 * x0 + a4 * x1 + a5 * x2 + b1 * u,
                         a6 * x0 + a7 * x1 + a8 * x2 + b2 * u))
        self.state = np.array(rows)
        return self.state
