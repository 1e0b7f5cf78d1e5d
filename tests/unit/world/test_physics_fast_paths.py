"""The world's hot paths give MuJoCo's own numbers bit for bit: the first physics step of a tick
without the position and velocity stages, the contact forces summed from ``efc_force``, the
index slices, and the deferred measurement (a walking episode's worlds, real MuJoCo)."""

from __future__ import annotations

import mujoco
import numpy as np

from pushlab import robot
from pushlab.config import CONTACT_FRACTION
from pushlab.episode.runner import Episode, EpisodeConfig
from pushlab.world.measurement import DeferredMeasurement, measure
from pushlab.world.sensors import index_span


def _walking_episode(ticks: int = 300) -> Episode:
    """An episode a few steps into its walk (single and double support, sole contacts)."""
    ep = Episode(EpisodeConfig(gait="normal", steps=4, seed=2))
    for _ in range(ticks):
        assert ep.tick()
    return ep


def _contact_forces_one_by_one(world) -> tuple[dict, list | None]:
    """The per-leg normal force and the ZMP as ``mj_contactForce`` gives them, contact by contact."""
    m, d = world.model, world.data
    force = dict.fromkeys(robot.LEGS, 0.0)
    moment = {leg: np.zeros(2) for leg in robot.LEGS}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        leg = world.geom_leg.get(c.geom2 if c.geom1 == world.floor else c.geom1 if c.geom2 == world.floor else -1)
        if leg is None:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        if f6[0] > 0.0:
            force[leg] += float(f6[0])
            moment[leg] += f6[0] * c.pos[:2]
    total = sum(force.values())
    zmp = ((moment["left"] + moment["right"]) / total).tolist() if total > 1e-6 else None
    return force, zmp


def test_contact_forces_from_efc_force_are_mj_contact_force_bit_for_bit():
    ep = _walking_episode()
    seen = set()
    for _ in range(120):
        force, zmp, _ = ep.world._contact_forces()
        ref_force, ref_zmp = _contact_forces_one_by_one(ep.world)
        assert force == ref_force and zmp == ref_zmp
        seen.add(tuple(f > 0.0 for f in force.values()))
        assert ep.tick()
    assert len(seen) >= 2  # single and double support both checked


def test_the_first_step_without_position_and_velocity_stages_is_mj_step_bit_for_bit():
    ep = _walking_episode()
    w = ep.world
    m, d = w.model, w.data
    assert w._forwarded is not None and w._first_step == w._step_skip
    w.apply(ep.controller.step(ep.state))  # a new command after the tick's closing mj_forward
    ref = mujoco.MjData(m)
    mujoco.mj_copyData(ref, m, d)
    mujoco.mj_step(m, ref)
    w._first_step()
    for name in ("qpos", "qvel", "act", "qacc", "qacc_warmstart", "sensordata", "efc_force", "time"):
        assert np.array_equal(getattr(d, name), getattr(ref, name)), name


def test_index_span_is_a_slice_only_for_contiguous_indices():
    assert index_span([3, 4, 5]) == slice(3, 6)
    assert np.array_equal(index_span([3, 5, 6]), [3, 5, 6])
    a = np.arange(10.0)
    assert np.array_equal(a[index_span(np.arange(2, 7))], a[np.arange(2, 7)])


def test_a_deferred_measurement_is_the_measurement_of_the_state_it_was_taken_in():
    ep = _walking_episode(200)
    w = ep.world
    deferred = w.measure()
    assert isinstance(deferred, DeferredMeasurement)
    g, d = w.geo, w.data
    contact = [bool(w._last_force[leg] > CONTACT_FRACTION * w.weight) for leg in robot.LEGS]
    now = measure(w.soles_in_contact(), tuple(w._last_zmp), w._zmp_ref, d.subtree_com[w.trunk].tolist(),
                  d.subtree_linvel[w.trunk].tolist(), contact, g.sole_half_length, g.sole_half_width)
    for _ in range(5):  # the world moves on; the deferred measurement keeps the state it was taken in
        assert ep.tick()
    assert deferred.to_dict() == now.to_dict()
    assert deferred.margin == now.margin and deferred.region == now.region


def test_a_state_moved_after_the_last_mj_forward_gets_a_full_step(monkeypatch):
    ep = _walking_episode(50)
    w = ep.world
    skipped = []
    monkeypatch.setattr(w, "_first_step", lambda: skipped.append(True) or w._step_full())
    cmd = ep.controller.step(ep.state)
    w.advance(cmd)
    assert skipped == [True]
    w.data.qvel[0] += 0.01  # a caller pushes the trunk between ticks
    w.advance(cmd)
    assert skipped == [True]  # mj_step recomputed the position and velocity stages
