"""Delivering pushes on the plant: the ball launched at the trunk, or an exact impulse (a constant
force on the trunk over ``IMPULSE_WINDOW_S``), and the measurement of what each one delivered
(``PushRecord``).

The ball flies along the push line, horizontally through the trunk's COM, at the trunk's bumper
(a massless vertical cylinder around the torso in ``biped.xml``): the contact normal of a sphere
on a cylinder it meets head-on is the line from the cylinder's axis to the sphere's centre, so the
ball pushes along its line at every angle (the flat torso box turned it towards the face normal).

``PushDelivery`` holds the schedule and the one push in flight (``ActivePush``); the world calls
``start`` before a control period's physics and ``update`` after it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from pushlab import robot
from pushlab.config import (
    BALL_GAP_M,
    BALL_MASS_KG,
    BALL_PARK_AFTER_S,
    IMPULSE_WINDOW_S,
    PUSH_LEVELS,
)
from pushlab.vocabulary import PushMode
from pushlab.world.pushes import PushRecord, PushSpec

#: Where the ball waits between pushes (below the floor, out of every contact).
BALL_PARK = np.array([0.0, 0.0, -5.0])


@dataclass
class ActivePush:
    """The push in flight, from its start until its delivered impulse is measured."""

    spec: PushSpec
    mode: PushMode
    direction: np.ndarray  # unit vector, world frame
    heading: float  # trunk yaw at the start, rad (the frame of angle_deg)
    t0: float  # sim time of the start, s
    com_vel0: np.ndarray  # COM velocity at the start, m/s
    speed: float  # ball speed relative to the trunk, m/s (0 for an impulse)
    force: np.ndarray | None = None  # impulse mode: the constant force on the trunk, N
    ball_v0: np.ndarray | None = None  # ball mode: the ball's launch velocity, m/s
    contact: bool = False  # ball mode: the ball has touched something


class PushDelivery:
    """The pushes of one episode on one MuJoCo model: scheduled, in flight, delivered."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        self.model, self.data = model, data
        self.trunk = model.body(robot.ROOT_BODY).id
        self.ball_qadr = model.joint(robot.BALL_BODY).qposadr[0]
        self.ball_vadr = model.joint(robot.BALL_BODY).dofadr[0]
        self.ball_geom = model.geom(robot.BALL_BODY).id
        self.bumper = model.geom(robot.BUMPER_GEOM).id
        self.pending: list[PushSpec] = []
        self.delivered: list[PushRecord] = []
        self.active: ActivePush | None = None
        self._rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        """Park the ball and clear the schedule; ``seed`` draws the ball speeds of level pushes."""
        self.park_ball()
        self.pending, self.delivered, self.active = [], [], None
        self._rng = np.random.default_rng(seed)

    def schedule(self, spec: PushSpec) -> None:
        spec.validate()
        self.pending.append(spec)
        self.pending.sort(key=lambda p: p.time_s)

    @property
    def t(self) -> float:
        return float(self.data.time)

    def _heading(self) -> float:
        mat = self.data.xmat[self.trunk]
        return math.atan2(mat[3], mat[0])

    def start(self) -> None:
        """Start the next scheduled push if it is due and none is in flight."""
        if self.active is not None or not self.pending or self.pending[0].time_s > self.t + 1e-9:
            return
        spec = self.pending.pop(0)
        d = self.data
        heading = self._heading()
        ang = heading + math.radians(spec.angle_deg)
        direction = np.array([math.cos(ang), math.sin(ang), 0.0])
        mujoco.mj_subtreeVel(self.model, d)
        com_vel = d.subtree_linvel[self.trunk].copy()
        if spec.impulse_ns is not None:
            force = direction * (spec.impulse_ns / IMPULSE_WINDOW_S)
            act = ActivePush(spec, PushMode.IMPULSE, direction, heading, self.t, com_vel, 0.0, force=force)
            d.xfrc_applied[self.trunk, 0:3] = act.force
        else:
            lvl = PUSH_LEVELS[spec.level]
            speed = (
                spec.speed_mps
                if spec.speed_mps is not None
                else self._rng.uniform(lvl.speed_min, lvl.speed_max)
            )
            act = ActivePush(spec, PushMode.BALL, direction, heading, self.t, com_vel, float(speed))
            self._launch_ball(direction, float(speed))
            act.ball_v0 = d.qvel[self.ball_vadr : self.ball_vadr + 3].copy()
        self.active = act

    def _launch_ball(self, direction: np.ndarray, speed: float) -> None:
        """The ball ``BALL_GAP_M`` off the bumper, flying along ``direction`` at the trunk's COM
        (on the bumper's axis) at ``speed`` relative to the trunk."""
        d = self.data
        reach = self.model.geom_size[self.bumper][0] + self.model.geom_size[self.ball_geom][0]
        start = d.xipos[self.trunk] - direction * (reach + BALL_GAP_M)
        trunk_vel = d.qvel[0:3].copy()
        trunk_vel[2] = 0.0
        d.qpos[self.ball_qadr : self.ball_qadr + 3] = start
        d.qpos[self.ball_qadr + 3 : self.ball_qadr + 7] = [1.0, 0.0, 0.0, 0.0]
        d.qvel[self.ball_vadr : self.ball_vadr + 6] = 0.0
        d.qvel[self.ball_vadr : self.ball_vadr + 3] = trunk_vel + direction * speed

    def park_ball(self) -> None:
        d = self.data
        d.qpos[self.ball_qadr : self.ball_qadr + 3] = BALL_PARK
        d.qpos[self.ball_qadr + 3 : self.ball_qadr + 7] = [1.0, 0.0, 0.0, 0.0]
        d.qvel[self.ball_vadr : self.ball_vadr + 6] = 0.0

    def _ball_touching(self) -> bool:
        d = self.data
        g1 = d.contact.geom1[: d.ncon]
        g2 = d.contact.geom2[: d.ncon]
        return bool(np.any((g1 == self.ball_geom) | (g2 == self.ball_geom)))

    def _delivered_impulse(self, act: ActivePush) -> np.ndarray | None:
        """The impulse vector once the push is over (the force window ended, or the ball left
        the robot or its time ran out: the ball is then parked); None while it goes on."""
        d = self.data
        elapsed = self.t - act.t0
        if act.mode == PushMode.IMPULSE:
            if elapsed < IMPULSE_WINDOW_S - 1e-9:
                return None
            d.xfrc_applied[self.trunk, 0:3] = 0.0
            return act.force * IMPULSE_WINDOW_S
        touching = self._ball_touching()
        act.contact |= touching
        if not (act.contact and not touching) and elapsed < BALL_PARK_AFTER_S:
            return None
        v_now = d.qvel[self.ball_vadr : self.ball_vadr + 3].copy()
        impulse_vec = BALL_MASS_KG * (act.ball_v0 - v_now)
        self.park_ball()
        return impulse_vec

    def update(self) -> None:
        """After a control period's physics: end the push in flight if it is over and record it."""
        act = self.active
        if act is None:
            return
        impulse_vec = self._delivered_impulse(act)
        if impulse_vec is None:
            return
        d = self.data
        mujoco.mj_forward(self.model, d)
        mujoco.mj_subtreeVel(self.model, d)
        com_vel = d.subtree_linvel[self.trunk].copy()
        spec = act.spec
        c, s = math.cos(act.heading), math.sin(act.heading)
        local = [float(c * impulse_vec[0] + s * impulse_vec[1]), float(c * impulse_vec[1] - s * impulse_vec[0])]
        self.delivered.append(
            PushRecord(
                level=spec.level,
                time_s=float(act.t0),
                angle_deg=float(spec.angle_deg),
                mode=act.mode,
                ball_speed_mps=act.speed,
                impulse_ns=float(np.dot(impulse_vec, act.direction)),
                impulse_vec=[float(v) for v in impulse_vec],
                impulse_vec_ns=local,
                delivered_angle_deg=math.degrees(math.atan2(local[1], local[0])),
                delta_v_mps=float(np.dot(com_vel - act.com_vel0, act.direction)),
                com_vel_before=[float(v) for v in act.com_vel0],
                com_vel_after=[float(v) for v in com_vel],
            )
        )
        self.active = None


__all__ = ["BALL_PARK", "ActivePush", "PushDelivery"]
