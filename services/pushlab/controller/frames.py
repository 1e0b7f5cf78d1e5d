"""Moving a resumed segment's plan to where the robot stands.

A controller core plans its walk from the world origin. When control is handed back after a
lost controller, the sim starts a new segment whose ``origin`` is the midpoint of the feet; the
controller core then sees states shifted by ``-origin`` and its Cartesian references are shifted
back by ``+origin``. Joint-space outputs need no change. (Heading is assumed unchanged.)
"""

from __future__ import annotations

from dataclasses import replace

from pushlab.state import JointCommand, RobotState


def is_zero(origin: list[float]) -> bool:
    return origin[0] == 0.0 and origin[1] == 0.0


def _xy(v: list[float], ox: float, oy: float) -> list[float]:
    return [v[0] + ox, v[1] + oy, *v[2:]]


def shift_state(s: RobotState, origin: list[float]) -> RobotState:
    """``s`` seen from ``origin`` (world positions minus origin in x, y)."""
    ox, oy = -origin[0], -origin[1]
    return replace(
        s,
        base_pos=_xy(s.base_pos, ox, oy),
        com=_xy(s.com, ox, oy),
        foot_pos=[_xy(p, ox, oy) for p in s.foot_pos],
        zmp=None if s.zmp is None else _xy(s.zmp, ox, oy),
        foot_cop=[None if c is None else _xy(c, ox, oy) for c in s.foot_cop],
    )


def unshift_command(c: JointCommand, origin: list[float]) -> JointCommand:
    """``c``'s Cartesian references back in the world frame."""
    ox, oy = origin[0], origin[1]
    return replace(c, zmp_ref=_xy(c.zmp_ref, ox, oy), com_ref=_xy(c.com_ref, ox, oy))
