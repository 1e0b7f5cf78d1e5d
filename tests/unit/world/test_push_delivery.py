"""The world's pushes: exact impulses along their direction, ball pushes measured, the schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab.config import BALL_PARK_AFTER_S, IMPULSE_WINDOW_S, PUSH_LEVELS
from pushlab.vocabulary import PushLevel, PushMode
from pushlab.world.push_delivery import BALL_PARK, ActivePush
from pushlab.world.pushes import PushSpec


def run_until_delivered(world, hold, max_ticks: int = 400):
    for _ in range(max_ticks):
        world.step(hold)
        if world.pushes and world.delivery.active is None and not world.pending:
            return world.pushes
    raise AssertionError("push not delivered")


@pytest.mark.parametrize("angle", [0.0, 90.0, -135.0, 180.0])
def test_an_exact_impulse_is_delivered_along_its_direction(angle, standing_world):
    world, _, hold = standing_world()
    impulse = 4.0
    world.schedule_push(PushSpec(PushMode.IMPULSE, 0.2, angle, impulse_ns=impulse))
    (rec,) = run_until_delivered(world, hold)
    heading = math.atan2(world.data.xmat[world.trunk][3], world.data.xmat[world.trunk][0])
    direction = np.array([math.cos(heading + math.radians(angle)), math.sin(heading + math.radians(angle)), 0.0])
    assert rec.mode == PushMode.IMPULSE and rec.level == PushMode.IMPULSE and rec.ball_speed_mps == 0.0
    assert rec.time_s == pytest.approx(0.2, abs=1e-9)
    assert rec.impulse_ns == pytest.approx(impulse, rel=1e-9)
    acted = np.asarray(rec.impulse_vec) / impulse  # the push's direction, fixed by the heading at its start
    assert np.allclose(acted, direction, atol=1e-3)
    dv = np.subtract(rec.com_vel_after, rec.com_vel_before)
    along = float(np.dot(dv, acted))
    assert rec.delta_v_mps == pytest.approx(along, rel=1e-9)
    assert along > 0.5 * impulse / world.geo.mass  # the COM moves the way the push acts (the feet resist)
    assert np.all(world.data.xfrc_applied[world.trunk] == 0.0)  # the force ends with its window


def test_the_impulse_force_acts_only_during_its_window(standing_world):
    world, _, hold = standing_world(control_hz=1000)
    world.schedule_push(PushSpec(PushMode.IMPULSE, 0.1, 0.0, impulse_ns=2.0))
    on = []
    for _ in range(200):
        world.step(hold)
        on.append(bool(np.any(world.data.xfrc_applied[world.trunk] != 0.0)))
    assert sum(on) == pytest.approx(IMPULSE_WINDOW_S * 1000, abs=1)


def test_a_ball_push_is_the_balls_momentum_change_and_the_ball_is_parked_after(standing_world):
    world, _, hold = standing_world(seed=5)
    ball = world.delivery
    assert np.allclose(world.data.qpos[ball.ball_qadr : ball.ball_qadr + 3], BALL_PARK)
    world.schedule_push(PushSpec(PushLevel.MEDIUM, 0.2, 0.0))
    world.step(hold)
    while world.delivery.active is None:
        world.step(hold)
    active = world.delivery.active
    assert isinstance(active, ActivePush) and active.mode == PushMode.BALL
    lvl = PUSH_LEVELS[PushLevel.MEDIUM]
    assert lvl.speed_min <= active.speed <= lvl.speed_max  # drawn from the level by the seed
    (rec,) = run_until_delivered(world, hold)
    assert rec.mode == PushMode.BALL and rec.level == PushLevel.MEDIUM
    assert rec.ball_speed_mps == active.speed
    assert 0.0 < rec.impulse_ns <= float(np.linalg.norm(rec.impulse_vec)) + 1e-12
    assert rec.delta_v_mps > 0.0
    assert np.allclose(world.data.qpos[ball.ball_qadr : ball.ball_qadr + 3], BALL_PARK)
    assert world.t - rec.time_s <= BALL_PARK_AFTER_S + 0.01


def test_pushes_start_in_time_order_one_at_a_time(standing_world):
    world, _, hold = standing_world()
    world.schedule_push(PushSpec(PushMode.IMPULSE, 0.4, 0.0, impulse_ns=1.0))
    world.schedule_push(PushSpec(PushMode.IMPULSE, 0.2, 90.0, impulse_ns=1.0))
    assert [p.time_s for p in world.pending] == [0.2, 0.4]
    for _ in range(120):
        world.step(hold)
    assert [(r.time_s, r.angle_deg) for r in world.pushes] == [(pytest.approx(0.2), 90.0), (pytest.approx(0.4), 0.0)]


def test_a_given_ball_speed_is_used_and_the_seed_draws_the_others(standing_world):
    speeds = []
    for seed in (1, 1, 2):
        world, _, hold = standing_world(seed=seed)
        world.schedule_push(PushSpec(PushLevel.LOW, 0.1, 0.0))
        world.schedule_push(PushSpec(PushLevel.LOW, 0.6, 0.0, speed_mps=1.75))
        for _ in range(200):
            world.step(hold)
        speeds.append([r.ball_speed_mps for r in world.pushes])
    assert speeds[0] == speeds[1] and speeds[0][0] != speeds[2][0]
    assert speeds[0][1] == speeds[2][1] == 1.75


@pytest.mark.parametrize(
    "spec",
    [PushSpec("huge", 1.0), PushSpec(PushLevel.LOW, -1.0), PushSpec(PushMode.IMPULSE, 1.0, impulse_ns=0.0)],
)
def test_an_invalid_push_is_refused_and_not_scheduled(spec, standing_world):
    world, _, _ = standing_world()
    with pytest.raises(ValueError):
        world.schedule_push(spec)
    assert world.pending == []
