"""The commanded posture: closed-form leg IK for soles below the trunk, and the robot's own
model evaluated at that posture (its COM and the gravity-compensating joint torques).

Hot path (every control tick): ``LegIK.solve`` (plain floats), ``PostureModel.com`` and
``gravity_torques`` (MuJoCo, the soles' wrenches in closed form)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from pushlab import robot
from pushlab.control.kinematics import leg_ik_level
from pushlab.control.vec3 import cross, mat_vec, sub
from pushlab.vocabulary import Support

LEG_SLICE = {"left": slice(0, 6), "right": slice(6, 12)}
HIP_YAW, HIP_ROLL, HIP_PITCH, ANKLE_PITCH, ANKLE_ROLL = 0, 1, 2, 4, 5  # offsets inside a leg's slice
EYE3 = np.eye(3)

def span(idx: np.ndarray) -> slice | np.ndarray:
    """A slice for contiguous indices (a view), else the indices."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


@dataclass
class InitialPose:
    """Where the episode starts: the standing posture the controller plans from."""

    base_pos: list[float]
    base_quat: list[float]
    q: list[float]


class LegIK:
    """Joint angles that put level soles at given centres below an upright trunk."""

    def __init__(self, geo: robot.Geometry):
        self.geo = geo
        self.sole_offset = np.array([geo.sole_center_x, 0.0, -geo.ankle_height])

    def solve(self, base: np.ndarray, left_sole: np.ndarray, right_sole: np.ndarray) -> np.ndarray:
        q = np.empty(robot.NUM_JOINTS)
        for leg, sole in (("left", left_sole), ("right", right_sole)):
            q[LEG_SLICE[leg]] = self.leg(leg, base, sole)
        return q

    def leg(self, leg: str, base: np.ndarray, sole: np.ndarray) -> np.ndarray:
        """``leg_ik`` of the hip ``base + (0, +-hip_offset_y, 0)`` and the ankle above the sole
        centre, trunk and foot level (in floats: ``leg_ik_level``)."""
        side = 1.0 if leg == "left" else -1.0
        bx, by, bz = base.tolist() if isinstance(base, np.ndarray) else base
        sx, sy, sz = sole.tolist() if isinstance(sole, np.ndarray) else sole
        ox, oy, oz = self.sole_offset.tolist()
        hip = (bx + 0.0, by + (side * self.geo.hip_offset_y + 0.0), bz + 0.0)  # base + I @ offset
        ankle = (sx - ox, sy - oy, sz - oz)
        return leg_ik_level(hip, ankle, self.geo.thigh, self.geo.shank, clamp=True)


class PostureModel:
    """The robot's own model evaluated at a commanded posture (a private MjData).

    Gives the COM of the posture and the joint torques that hold it statically when the feet
    carry the weight in a given split (gravity compensation through the support legs).
    """

    def __init__(self):
        self.model = m = robot.load_model()
        self.data = mujoco.MjData(m)
        self.trunk = m.body(robot.ROOT_BODY).id
        self.qadr = np.array([m.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in robot.JOINT_NAMES])
        self._q, self._v = span(self.qadr), span(self.vadr)
        self.sites = {leg: m.site(s).id for leg, s in robot.SOLE_SITES.items()}
        self.data.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
        self._jac = np.zeros((6, m.nv))
        self._bias = np.zeros(m.nv)
        self._qfrc = np.zeros(m.nv)
        self._f, self._t = np.zeros(3), np.zeros(3)
        self._root_joint = int(m.body_jntadr[self.trunk])  # the free joint
        self._site_body = {leg: int(m.site_bodyid[sid]) for leg, sid in self.sites.items()}

    def com(self, base_pos: np.ndarray, q: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        d.qpos[0:3] = base_pos
        d.qpos[self._q] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        return d.subtree_com[self.trunk].copy()

    def gravity_torques(self, share_left: float) -> np.ndarray:
        """Static joint torques for the posture of the last ``com`` call.

        The weight is carried by the left sole for ``share_left`` and by the right for the rest:
        each sole's wrench balances its share of the floating-base gravity load ``b`` (the free
        joint's rows of ``qfrc_bias``). Hot path (every control tick), in closed form: the free
        joint's Jacobian rows of a point ``p`` give ``J^T (f, m) = (f, R^T (r x f + m))`` with
        ``r = p - anchor``, so the sole's wrench is ``f = s b_lin``, ``m = R s b_ang - r x f``;
        ``mj_applyFT`` then adds ``J^T (f, m)`` over all joints (``reference_gravity_torques``
        solves the 6x6 system instead)."""
        m, d = self.model, self.data
        mujoco.mj_rne(m, d, 0, self._bias)  # gravity only: the posture model has zero velocity
        bias = self._bias.tolist()
        b_lin, b_ang = bias[0:3], bias[3:6]
        rot = d.xmat[self.trunk].tolist()
        anchor = d.xanchor[self._root_joint].tolist()
        qfrc = self._qfrc
        qfrc[:] = 0.0
        for leg, share in (("left", share_left), ("right", 1.0 - share_left)):
            if share <= 0.0:
                continue
            site = self.sites[leg]
            point = d.site_xpos[site]
            f = (share * b_lin[0], share * b_lin[1], share * b_lin[2])
            rf = cross(sub(point.tolist(), anchor), f)
            torque = sub(mat_vec(rot, (share * b_ang[0], share * b_ang[1], share * b_ang[2])), rf)
            self._f[:], self._t[:] = f, torque
            mujoco.mj_applyFT(m, d, self._f, self._t, point, self._site_body[leg], qfrc)
        return self._bias[self._v] - qfrc[self._v]

    def reference_gravity_torques(self, share_left: float) -> np.ndarray:
        """``gravity_torques`` by solving each sole's 6x6 system ``J_base^T w = s b`` (the
        definition; slower)."""
        m, d = self.model, self.data
        mujoco.mj_rne(m, d, 0, self._bias)
        base_load = self._bias[0:6]
        tau = self._bias[self._v].copy()
        for leg, share in (("left", share_left), ("right", 1.0 - share_left)):
            if share <= 0.0:
                continue
            mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self.sites[leg])
            wrench = np.linalg.solve(self._jac[:, 0:6].T, share * base_load)
            tau -= self._jac[:, self.vadr].T @ wrench
        return tau


def stand_pose(ik: LegIK, posture: PostureModel, feet: dict[str, np.ndarray], hip_height: float):
    """(q, base, com): standing on ``feet`` with the COM above their midpoint."""
    mid = (feet["left"] + feet["right"]) / 2.0
    base = np.array([mid[0], mid[1], hip_height])
    for _ in range(4):
        q = ik.solve(base, feet["left"], feet["right"])
        com = posture.com(base, q)
        base[:2] += mid[:2] - com[:2]
    q = ik.solve(base, feet["left"], feet["right"])
    return q, base, posture.com(base, q)


def left_share(support: Support, feet: dict[str, np.ndarray], zmp_ref: np.ndarray) -> float:
    """Fraction of the weight on the left sole: from the ZMP reference between the soles."""
    if support != Support.DOUBLE:
        return 1.0 if support == Support.LEFT else 0.0
    ax, ay = feet["right"][:2].tolist()  # hot path (every tick): floats
    ex, ey = feet["left"][0] - ax, feet["left"][1] - ay
    s = ((zmp_ref[0] - ax) * ex + (zmp_ref[1] - ay) * ey) / max(ex * ex + ey * ey, 1e-9)
    return min(max(float(s), 0.0), 1.0)
