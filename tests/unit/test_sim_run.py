"""The sim worker's episode bookkeeping without Zenoh or physics: misses, degraded hold, resume.

The hold, the settling test and the resumed segment's origin are the sim's own safety fallback:
they read the plant's ground truth (``EpisodeSim.truth``), not the sensor readings."""

from dataclasses import dataclass, field

import pytest

from pushlab.sim.run import ESTIMATE_FIELDS, HOLD_RAMP_S, EpisodeRun
from pushlab.state import JointCommand, SensorReadings
from pushlab.world.truth import GroundTruth

STAND = [0.0, 0.0, -0.3, 0.6, -0.3, 0.0] * 2


def _readings(t=0.0) -> SensorReadings:
    z3 = [0.0, 0.0, 0.0]
    return SensorReadings(seq=int(round(t * 200)), t=t, q=list(STAND), qd=[0.0] * 12, accel=[[0.0, 0.0, 9.81]] * 5,
                          gyro=[z3] * 5, ankle_force=[[0.0, 0.0, 150.0]] * 2, ankle_torque=[z3, z3])


def _truth(t=0.0, x=0.0) -> GroundTruth:
    z3 = [0.0, 0.0, 0.0]
    return GroundTruth(
        seq=int(round(t * 200)), t=t, q=list(STAND), qd=[0.0] * 12, base_pos=[x, 0, 0.6],
        base_quat=[1.0, 0, 0, 0], base_linvel=z3, base_angvel=z3, com=[x, 0, 0.55],
        com_vel=z3, foot_force=[1.0, 1.0], foot_pos=[[x + 0.1, 0.09, 0.0], [x - 0.1, -0.09, 0.0]],
        foot_yaw=[0.0, 0.0], zmp=None, foot_cop=[None, None],
    )


@dataclass
class FakePlant:
    state: SensorReadings = field(default_factory=_readings)
    truth: GroundTruth = field(default_factory=_truth)
    dt: float = 0.005
    stand_q: list = field(default_factory=lambda: list(STAND))

    def at(self, t: float, x: float = 0.0) -> GroundTruth:
        """Move to the tick at ``t`` with the robot's feet around ``x``; returns its ground truth."""
        self.state, self.truth = _readings(t), _truth(t, x)
        return self.truth


def _cmd(steps=0, q=0.5) -> JointCommand:
    return JointCommand(seq=0, q_des=[q] * 12, qd_des=[0.0] * 12, kp=[900.0] * 12, kd=[9.0] * 12,
                        tau_ff=[1.0] * 12, steps_completed=steps)


def _run() -> EpisodeRun:
    return EpisodeRun("r1", {"gait": "normal", "steps": 6, "pushes": []}, "lockstep", FakePlant())


def test_deadline_misses_hold_the_last_command():
    r = _run()
    first = r.miss()  # nothing commanded yet: the safe posture
    assert first.strategy == "hold" and first.q_des == pytest.approx(STAND)
    c = r.adopt(_cmd(steps=1))
    assert r.miss() is c and r.miss() is c
    assert r.deadline_misses == 3 and r.consecutive_misses == 2
    r.adopt(_cmd(steps=1))
    assert r.consecutive_misses == 0


def test_safe_posture_ramps_from_the_last_targets_to_standing():
    r = _run()
    r.adopt(_cmd(steps=2, q=0.5))
    r.degrade("controller lost", now=10.0)
    assert r.mode == "degraded" and r.status()["health"] == "degraded"
    c0 = r.safe_command()
    assert c0.q_des == pytest.approx([0.5] * 12) and c0.kp == [900.0] * 12 and c0.tau_ff == [0.0] * 12
    assert c0.strategy == "hold" and c0.steps_completed == 2 and not c0.done
    r.plant.at(HOLD_RAMP_S / 2)
    mid = r.safe_command().q_des
    assert all(min(a, 0.5) <= b <= max(a, 0.5) for a, b in zip(STAND, mid, strict=True))
    r.plant.at(2 * HOLD_RAMP_S)
    assert r.safe_command().q_des == pytest.approx(STAND)


def test_the_hold_is_placed_by_ground_truth_and_keeps_the_last_estimate():
    r = _run()
    before = r.safe_command()  # no controller yet: no estimate either (the command's defaults)
    assert before.est_com == [0.0, 0.0, 0.0] and before.est_zmp is None
    c = _cmd(steps=1)
    c.est_com, c.est_zmp, c.est_base_quat = [0.3, 0.01, 0.54], [0.29, 0.0], [0.0, 0.0, 0.0, 1.0]
    r.adopt(c)
    r.degrade("controller lost", now=1.0)
    r.plant.at(0.5, x=0.7)
    hold = r.safe_command()
    assert hold.seq == r.state.seq == 100
    assert hold.zmp_ref == pytest.approx([0.7, 0.0]) and hold.com_ref == pytest.approx([0.7, 0.0, 0.55])
    assert {k: getattr(hold, k) for k in ESTIMATE_FIELDS} == {k: getattr(c, k) for k in ESTIMATE_FIELDS}


def test_resume_starts_a_segment_where_the_robot_stands():
    r = _run()
    r.adopt(_cmd(steps=4))
    r.degrade("timeout", now=5.0)
    r.plant.at(3.0, x=1.2)
    r.resume(now=7.5)
    assert r.mode == "running" and r.segment == 1 and r.handovers == 1
    assert r.origin == pytest.approx([1.2, 0.0, 0.0])
    assert r.segment_config["steps"] == 2 and r.config["steps"] == 6
    assert r.degraded_s == pytest.approx(2.5)
    # the new controller counts from 0; the episode counts on
    assert r.adopt(_cmd(steps=1)).steps_completed == 5
    s = r.transport_summary()
    assert s["handovers"] == 1 and s["segments"] == 2 and s["degraded_events"] == 1


def test_control_is_handed_back_only_once_the_robot_stands_still():
    r = _run()
    r.adopt(_cmd(steps=3))
    r.degrade("controller lost", now=0.0)
    r.plant.at(0.1)
    assert not r.settled()  # still ramping to the stand posture
    r.plant.at(1.0).com_vel = [0.3, 0.0, 0.0]
    assert not r.settled()
    r.plant.at(1.0)
    assert r.settled()
    r.plant.at(1.0).foot_force = [100.0, 1.0]
    assert not r.settled()
    r.plant.at(10.0).foot_force = [100.0, 1.0]
    assert r.settled()  # held long enough: hand back whatever the state
