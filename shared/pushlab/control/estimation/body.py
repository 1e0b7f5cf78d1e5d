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
from pushlab.control.posture import span
from pushlab.control.vec3 import Mat3, Vec3


@dataclass
class LegKinematics:
    """One leg at the measured joints, in the trunk frame (floats: ``control.vec3``)."""

    sole: Vec3  # sole centre, m
    sole_vel: Vec3  # its velocity from the joint velocities alone, m/s
    ankle: Vec3  # the ankle point (the F/T sensor's origin), m
    foot_rot: Mat3  # foot frame -> trunk frame, row-major


class BodyKinematics:
    """Forward kinematics and COM of the robot model at joint angles ``q``.

    Hot path (every control tick): MuJoCo's kinematics and Jacobians, the three Jacobians'
    joint columns times ``qd`` as one product, the results as floats."""

    def __init__(self):
        self.model = m = robot.load_model()
        self.data = mujoco.MjData(m)
        self.data.qpos[0:7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # the trunk at the origin, upright
        self.trunk = m.body(robot.ROOT_BODY).id
        self.qadr = np.array([m.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in robot.JOINT_NAMES])
        self._q, self._v = span(self.qadr), span(self.vadr)
        self.sole = {leg: m.site(s).id for leg, s in robot.SOLE_SITES.items()}
        self.ankle = {leg: m.site(s).id for leg, s in robot.ANKLE_SITES.items()}
        self._jac = np.zeros((3 * (1 + len(robot.LEGS)), m.nv))  # COM, then each sole (3 rows each)
        self.com: Vec3 = (0.0, 0.0, 0.0)
        self.com_vel: Vec3 = (0.0, 0.0, 0.0)
        self.legs: dict[str, LegKinematics] = {}

    def update(self, q, qd) -> None:
        """Evaluate the model at joint angles ``q`` and velocities ``qd`` (trunk at rest)."""
        m, d = self.model, self.data
        d.qpos[self._q] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        rows = [self._jac[3 * i : 3 * i + 3] for i in range(1 + len(robot.LEGS))]  # contiguous views (taken here:
        # a view kept in an attribute would be copied as an array of its own by a forked walk's deepcopy)
        mujoco.mj_jacSubtreeCom(m, d, rows[0], self.trunk)
        for i, leg in enumerate(robot.LEGS):
            mujoco.mj_jacSite(m, d, rows[1 + i], None, self.sole[leg])
        vel = (self._jac[:, self._v] @ np.asarray(qd, dtype=float)).tolist()
        self.com = tuple(d.subtree_com[self.trunk].tolist())
        self.com_vel = (vel[0], vel[1], vel[2])
        xpos, xmat = d.site_xpos, d.site_xmat
        for i, leg in enumerate(robot.LEGS):
            aid, j = self.ankle[leg], 3 + 3 * i
            self.legs[leg] = LegKinematics(
                sole=tuple(xpos[self.sole[leg]].tolist()), sole_vel=(vel[j], vel[j + 1], vel[j + 2]),
                ankle=tuple(xpos[aid].tolist()), foot_rot=tuple(xmat[aid].tolist()),
            )

