"""The robot's own model at the measured joint angles, seen from the trunk (base frame).

Gives what the estimator needs from the leg kinematics: each sole's and ankle's pose and velocity
relative to the trunk, and the COM and its velocity relative to the trunk. A private ``MjData``
with the free joint at the origin: positions are in the trunk frame, and the Jacobians' joint
columns map joint velocities to velocities in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from pushlab import robot


@dataclass
class LegKinematics:
    """One leg at the measured joints, in the trunk frame."""

    sole: np.ndarray  # sole centre, m
    sole_vel: np.ndarray  # its velocity from the joint velocities alone, m/s
    ankle: np.ndarray  # the ankle point (the F/T sensor's origin), m
    foot_rot: np.ndarray  # foot frame -> trunk frame (3, 3)


class BodyKinematics:
    """Forward kinematics and COM of the robot model at joint angles ``q``."""

    def __init__(self):
        self.model = m = robot.load_model()
        self.data = mujoco.MjData(m)
        self.data.qpos[0:7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # the trunk at the origin, upright
        self.trunk = m.body(robot.ROOT_BODY).id
        self.qadr = np.array([m.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in robot.JOINT_NAMES])
        self.sole = {leg: m.site(s).id for leg, s in robot.SOLE_SITES.items()}
        self.ankle = {leg: m.site(s).id for leg, s in robot.ANKLE_SITES.items()}
        self._jac = np.zeros((3, m.nv))
        self.com = np.zeros(3)
        self.com_vel = np.zeros(3)
        self.legs: dict[str, LegKinematics] = {}

    def update(self, q, qd) -> None:
        """Evaluate the model at joint angles ``q`` and velocities ``qd`` (trunk at rest)."""
        m, d = self.model, self.data
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        qd = np.asarray(qd, dtype=float)
        jq = self._jac
        mujoco.mj_jacSubtreeCom(m, d, jq, self.trunk)
        self.com = d.subtree_com[self.trunk].copy()
        self.com_vel = jq[:, self.vadr] @ qd
        for leg in robot.LEGS:
            sid = self.sole[leg]
            mujoco.mj_jacSite(m, d, jq, None, sid)
            aid = self.ankle[leg]
            self.legs[leg] = LegKinematics(
                sole=d.site_xpos[sid].copy(), sole_vel=jq[:, self.vadr] @ qd,
                ankle=d.site_xpos[aid].copy(), foot_rot=d.site_xmat[aid].reshape(3, 3).copy(),
            )
