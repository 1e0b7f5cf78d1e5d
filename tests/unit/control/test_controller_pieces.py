"""The controller's pieces on their own: footstep planner, pattern, posture, capture-step planning,
heading, and the controller's tick order on a real episode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab import robot
from pushlab.config import GAITS, GRAVITY
from pushlab.control.clearance import leg_clearance
from pushlab.control.footsteps import Phase, SwingPath, append_pause_and_walk, plan_walk, swing_sole
from pushlab.control.footsteps import other as other_leg
from pushlab.control.heading import HeadingControl
from pushlab.control.pattern import WalkPattern
from pushlab.control.posture import HIP_YAW, LEG_SLICE, LegIK, PostureModel, left_share, stand_pose
from pushlab.control.recovery.capturability import MAX_STEP_LENGTH_M
from pushlab.control.recovery.step import (
    blends,
    capture_step_target,
    capture_swing,
    clear_cross_over,
    replan,
    retime_swing,
    start_capture,
    touchdown_swing,
)
from pushlab.control.tuning import (
    CROSS_FORWARD_M,
    CROSS_MAX_M,
    LEG_CLEARANCE_M,
    MAX_RECOVERY_SWING_S,
    MIN_LATERAL_GAP_M,
    PATH_RETURN_STEP_M,
    PAUSE_AFTER_STEP_S,
    RECOVERY_DS_S,
    TRANSFER_S,
)
from pushlab.vocabulary import Support

GAIT = GAITS["normal"]
DT = 0.005
#: The trunk (COM now, capture point) a capture step is planned with: above the feet's midpoint.
TRUNK = (np.zeros(2), np.zeros(2))


def feet0() -> dict[str, np.ndarray]:
    w = GAIT.step_width / 2.0
    return {"left": np.array([0.0, w, 0.0]), "right": np.array([0.0, -w, 0.0])}


def test_the_planner_alternates_legs_advancing_one_step_length_and_ends_beside():
    plan = plan_walk(GAIT, 6, 0.25)
    singles = [p for p in plan.phases if p.kind == "single"]
    assert len(singles) == 6
    assert [p.stance for p in singles] == ["left", "right"] * 3
    assert all(p.t0 < p.t1 for p in plan.phases)
    assert all(a.t1 == pytest.approx(b.t0) for a, b in zip(plan.phases, plan.phases[1:], strict=False))
    lead = [p.swing_to[0] - p.zmp_from[0] for p in singles[:-1]]
    assert lead == pytest.approx([GAIT.step_length(0.25)] * 5)
    last = singles[-1]
    assert last.swing_to[0] == pytest.approx(last.zmp_from[0])  # the last step closes beside


def test_swing_sole_lifts_off_and_lands_on_its_target():
    plan = plan_walk(GAIT, 4, 0.25)
    ph = next(p for p in plan.phases if p.kind == "single")
    hor0, start = swing_sole(ph, ph.t0, GAIT.swing_height)
    hor_mid, mid = swing_sole(ph, 0.5 * (ph.t0 + ph.t1), GAIT.swing_height)
    hor1, end = swing_sole(ph, ph.t1, GAIT.swing_height)
    assert (hor0, hor_mid, hor1) == pytest.approx((0.0, 0.5, 1.0))
    assert np.allclose(start[:2], ph.swing_from) and np.allclose(end[:2], ph.swing_to)
    assert start[2] == end[2] == 0.0 and mid[2] == pytest.approx(GAIT.swing_height)


def test_stand_pose_puts_the_com_over_the_feet_midpoint():
    q, base, com = stand_pose(LegIK(robot.geometry()), PostureModel(), feet0(), GAIT.hip_height)
    assert np.allclose(com[:2], 0.0, atol=1e-4) and base[2] == GAIT.hip_height
    assert q.shape == (robot.NUM_JOINTS,) and np.all(np.isfinite(q))


def test_gravity_torques_hold_the_weight_through_the_loaded_leg():
    posture, ik = PostureModel(), LegIK(robot.geometry())
    q, base, _ = stand_pose(ik, posture, feet0(), GAIT.hip_height)
    posture.com(base, q)
    left = posture.gravity_torques(1.0)
    knee = robot.joint_index("left_knee")
    assert abs(left[knee]) > 10.0 and abs(left[robot.joint_index("right_knee")]) < abs(left[knee]) / 5


@pytest.mark.parametrize("share_left", [1.0, 0.73, 0.5, 0.1, 0.0])
def test_the_closed_form_gravity_torques_are_the_soles_6x6_solves(share_left):
    posture, ik = PostureModel(), LegIK(robot.geometry())
    feet = feet0()
    feet["left"] = feet["left"] + np.array([0.12, 0.01, 0.03])  # a step under way: legs apart, one sole raised
    base = np.array([0.05, 0.01, GAIT.hip_height])
    posture.com(base, ik.solve(base, feet["left"], feet["right"]))
    closed, solved = posture.gravity_torques(share_left), posture.reference_gravity_torques(share_left)
    assert np.max(np.abs(solved)) > 10.0
    assert np.allclose(closed, solved, rtol=0.0, atol=1e-9)


def test_left_share_follows_the_zmp_reference_between_the_soles():
    feet = feet0()
    assert left_share(Support.LEFT, feet, np.zeros(2)) == 1.0
    assert left_share(Support.RIGHT, feet, np.zeros(2)) == 0.0
    assert left_share(Support.DOUBLE, feet, np.zeros(2)) == pytest.approx(0.5)
    assert left_share(Support.DOUBLE, feet, feet["left"][:2]) == pytest.approx(1.0)
    assert left_share(Support.DOUBLE, feet, np.array([0.0, -1.0])) == 0.0  # clamped


def test_a_landing_off_target_translates_plan_feet_and_pattern_together():
    pat = WalkPattern(GAIT, 6, 0.25, DT, 0.667, np.zeros(3), feet0())
    i = next(k for k, p in enumerate(pat.plan.phases) if p.kind == "single")
    later = [p.zmp_to.copy() for p in pat.plan.phases[i + 1:]]
    com0, feet_before = pat.preview.state[:, 0].copy(), {k: v.copy() for k, v in pat.feet.items()}
    landed = pat.plan.phases[i].swing_to + np.array([0.03, -0.02])
    delta = pat.follow_landing(i, "right", landed)
    assert np.allclose(delta, [0.03, -0.02])
    assert all(np.allclose(p.zmp_to, z + delta) for p, z in zip(pat.plan.phases[i + 1:], later, strict=True))
    assert np.allclose(pat.preview.state[:, 0], com0 + delta)
    assert all(np.allclose(pat.feet[k][:2], feet_before[k][:2] + delta) for k in pat.feet)
    assert pat.follow_landing(i, "right", landed + 0.001) is None  # within the dead band


def test_a_capture_step_from_double_support_lifts_the_next_leg_toward_the_grown_error_within_reach():
    plan = plan_walk(GAIT, 6, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single") - 1  # the double support before
    nxt, feet, omega = plan.phases[i + 1], feet0(), math.sqrt(GRAVITY / 0.667)
    t = plan.phases[i].t0 + 0.1
    unloaded = {"left": 0.9, "right": 0.1}
    (small,), nominal = capture_swing(plan, i, t, feet, GAIT, np.array([0.01, 0.0]), omega, unloaded, TRUNK)
    (big,), _ = capture_swing(plan, i, t, feet, GAIT, np.array([0.5, 0.0]), omega, unloaded, TRUNK)
    assert small.recovery and small.stance == nxt.stance and small.t0 == t
    assert np.array_equal(nominal, nxt.swing_to)
    assert small.swing_to[0] - nxt.swing_to[0] == pytest.approx(0.01 * math.exp(omega * small.duration))
    assert big.swing_to[0] - feet[nxt.stance][0] == pytest.approx(MAX_STEP_LENGTH_M)
    assert small.duration == pytest.approx(MAX_RECOVERY_SWING_S)


def test_a_sideways_push_toward_the_loading_sole_steps_that_sole_out_after_a_weight_transfer():
    plan = plan_walk(GAIT, 6, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single") - 1
    nxt, feet = plan.phases[i + 1], feet0()
    toward = 1.0 if nxt.stance == "left" else -1.0
    t = plan.phases[i].t0 + 0.1
    loads = {"left": 0.5, "right": 0.5}
    (transfer, swing), _ = capture_swing(plan, i, t, feet, GAIT, np.array([0.0, 0.05 * toward]), 3.8, loads, TRUNK)
    assert swing.stance != nxt.stance  # the loading sole steps, outward
    assert toward * (swing.swing_to[1] - feet[nxt.stance][1]) > 0.0
    assert transfer.kind == "double" and transfer.duration == pytest.approx(TRANSFER_S)
    assert np.allclose(transfer.zmp_to, feet[swing.stance][:2]) and swing.t0 == pytest.approx(t + TRANSFER_S)


def test_a_retimed_swing_keeps_its_sole_where_it_is_and_lands_on_the_new_target_at_the_new_time():
    plan = plan_walk(GAIT, 6, 0.25)
    ph = next(p for p in plan.phases if p.kind == "single")
    t = ph.t0 + 0.25
    target = ph.swing_to + np.array([0.08, -0.03])
    new = retime_swing(ph, t, ph.t1 - 0.1, target, GAIT.swing_height)
    _, before = swing_sole(ph, t, GAIT.swing_height)
    _, after = swing_sole(new, t, GAIT.swing_height)
    assert np.allclose(before, after)  # no jump of the swing sole
    assert new.t1 == pytest.approx(ph.t1 - 0.1) and new.recovery and new.stance == ph.stance
    _, landing = swing_sole(new, new.t1, GAIT.swing_height)
    assert np.allclose(landing[:2], target) and landing[2] == pytest.approx(0.0)


def test_late_in_a_swing_a_forward_push_retimes_it_and_a_backward_one_redirects_it():
    plan = plan_walk(GAIT, 6, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single")
    ph, feet, omega, weight = plan.phases[i], feet0(), math.sqrt(GRAVITY / 0.667), 300.0
    t = ph.t0 + 0.7 * ph.duration
    forces = [300.0, 0.0] if ph.stance == "left" else [0.0, 300.0]
    _, fwd, adjusted = start_capture(plan, i, t, feet, GAIT, np.array([0.05, 0.0]), omega, forces, weight, TRUNK)
    assert adjusted is not None and adjusted.index == i and fwd.t1 == pytest.approx(ph.t1)  # solved every tick
    assert blends(plan, i, fwd, adjusted)
    _, back, none = start_capture(plan, i, t, feet, GAIT, np.array([-0.05, 0.0]), omega, forces, weight, TRUNK)
    assert none is None and back.t0 == pytest.approx(t) and back.swing_to[0] < ph.swing_to[0]  # redirected
    assert not blends(plan, i, back, none)


def test_only_an_outward_step_from_double_support_blends_the_trunk_target():
    plan = plan_walk(GAIT, 6, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single") - 1
    nxt, feet = plan.phases[i + 1], feet0()
    toward = 1.0 if nxt.stance == "left" else -1.0
    t, loads = plan.phases[i].t0 + 0.1, {"left": 0.5, "right": 0.5}
    (*_, out), _ = capture_swing(plan, i, t, feet, GAIT, np.array([0.0, 0.05 * toward]), 3.8, loads, TRUNK)
    (*_, ahead), _ = capture_swing(plan, i, t, feet, GAIT, np.array([0.05, 0.0]), 3.8, loads, TRUNK)
    assert out.stance != nxt.stance and blends(plan, i, out, None)
    assert ahead.stance == nxt.stance and not blends(plan, i, ahead, None)


def test_the_walk_is_replanned_after_a_capture_step_with_its_double_support_and_pause():
    plan = plan_walk(GAIT, 6, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single") - 1
    (swing,), _ = capture_swing(plan, i, plan.phases[i].t0 + 0.1, feet0(), GAIT, np.array([0.05, 0.0]), 3.8,
                                {"left": 0.9, "right": 0.1}, TRUNK)
    new = replan(plan, i, swing, GAIT, 0.25, steps_left=3)
    assert new.phases[:i] == plan.phases[:i] and new.phases[i] is swing
    ds = new.phases[i + 1]
    assert ds.kind == "double" and ds.duration == pytest.approx(RECOVERY_DS_S)
    assert sum(p.kind == "single" for p in new.phases[i + 1:]) >= 3
    assert new.end_time > swing.t1 + RECOVERY_DS_S + PAUSE_AFTER_STEP_S
    assert all(a.t1 == pytest.approx(b.t0) for a, b in zip(new.phases[i:], new.phases[i + 1:], strict=False))


def test_an_early_touchdown_cuts_the_swing_where_it_landed():
    plan = plan_walk(GAIT, 6, 0.25)
    ph = next(p for p in plan.phases if p.kind == "single")
    landed = np.array([0.1, -0.09])
    cut = touchdown_swing(ph, ph.t0 + 0.2, ph.zmp_from, landed)
    assert cut.t1 == ph.t0 + 0.2 and cut.recovery and np.array_equal(cut.swing_to, landed)


def test_heading_control_turns_the_stance_hip_against_the_trunk_yaw():
    ctl = HeadingControl(gain=1.0, dt=DT)
    yaw = 0.1
    quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    q = np.zeros(robot.NUM_JOINTS)
    for _ in range(200):
        q[:] = 0.0
        ctl.apply(quat, Support.LEFT, 0.5, q)
    assert q[LEG_SLICE["left"].start + HIP_YAW] == pytest.approx(yaw, rel=1e-3)
    assert q[LEG_SLICE["right"].start + HIP_YAW] < 0.0  # the swing sole lands along the path


def test_the_controller_walks_its_plan_and_reports_the_supervisors_strategy():
    from pushlab.episode.runner import Episode, EpisodeConfig

    # a push from behind that takes a capture step (realistic sensing: ankles and hip fall at 20 and
    # 21 N s at 3.0 s, one capture step takes 20-22 N s)
    ep = Episode(EpisodeConfig(gait="normal", steps=8, seed=0, sensors="realistic",
                               pushes=[{"level": "impulse", "time_s": 3.0, "impulse_ns": 21.0}]))
    modes, strategies = [], []
    while ep.tick():
        modes.append(ep.controller.supervisor.s.mode)
        strategies.append(ep.controller.supervisor.strategy)
    assert not ep.fell and ep.controller.done
    first = [m for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]]
    assert first == ["walking", "detected", "recovering", "walking"]
    assert "step" in strategies and strategies[-1] == "walk"
    assert ep.controller.recovery_steps >= 1


def test_a_foothold_wanted_well_inside_the_gap_is_a_step_in_front_of_the_stance_sole_crossing_within_limits():
    stance = np.array([0.4, 0.09])
    beside = capture_step_target(np.array([0.55, -0.03]), stance, "right")  # 1 cm inside the gap: kept at it
    assert stance[1] - beside[1] == pytest.approx(MIN_LATERAL_GAP_M) and beside[0] == pytest.approx(0.55)
    cross = capture_step_target(np.array([0.5, 0.12]), stance, "right", cross=True)  # wanted 3 cm past the stance sole
    assert cross[1] == pytest.approx(0.12) and cross[0] - stance[0] == pytest.approx(CROSS_FORWARD_M)
    far = capture_step_target(np.array([0.5, 0.5]), stance, "right", cross=True)
    assert far[1] - stance[1] == pytest.approx(CROSS_MAX_M)
    along = capture_step_target(np.array([0.5, 0.12]), stance, "right", cross=False)  # a push along the walk
    assert stance[1] - along[1] == pytest.approx(MIN_LATERAL_GAP_M)
    mirrored = capture_step_target(np.array([0.5, -0.12]), np.array([0.4, -0.09]), "left", cross=True)
    assert mirrored[1] == pytest.approx(-0.12) and mirrored[0] == pytest.approx(0.4 + CROSS_FORWARD_M)


def test_a_cross_over_swing_goes_forward_past_the_stance_sole_before_it_crosses_its_line():
    stance = np.array([0.4, 0.09])
    ph = Phase("single", 0.0, 0.3, stance, stance, stance="left", swing_from=np.array([0.2, -0.09]),
               swing_to=np.array([0.66, 0.12]), recovery=True, path=SwingPath.FORWARD_FIRST)
    half_sole = robot.geometry().sole_half_length
    for s in np.linspace(0.0, 1.0, 61):
        _, sole = swing_sole(ph, s * ph.duration, 0.04)
        if sole[1] > stance[1] - MIN_LATERAL_GAP_M + 1e-6:  # inside the stance sole's lateral band
            assert sole[0] - stance[0] >= 2 * half_sole - 0.02
    _, end = swing_sole(ph, ph.t1, 0.04)
    assert np.allclose(end[:2], ph.swing_to) and end[2] == pytest.approx(0.0)


def test_the_step_after_a_cross_over_uncrosses_the_legs_sideways_first():
    feet = {"left": np.array([0.4, 0.09]), "right": np.array([0.66, 0.12])}
    phases = [Phase("double", 0.0, 0.45, feet["left"], feet["right"])]
    append_pause_and_walk(phases, GAIT, 0.25, 0.45, feet, 3, PAUSE_AFTER_STEP_S)
    closing = next(p for p in phases if p.kind == "single")
    assert closing.stance == "right" and closing.path == SwingPath.ACROSS_FIRST
    assert closing.swing_to[1] - 0.12 == pytest.approx(GAIT.step_width)


def _midlines(phases: list[Phase], feet: dict) -> list[float]:
    """The feet's midline (y) after each single-support step of a plan, from ``feet`` before it."""
    feet = {k: v.copy() for k, v in feet.items()}
    out = []
    for p in phases:
        if p.kind == "single":
            feet[other_leg(p.stance)] = p.swing_to
            out.append(float(feet["left"][1] + feet["right"][1]) / 2.0)
    return out


def test_walking_on_after_a_capture_step_goes_back_to_the_original_line():
    """Pushed 0.2 m sideways, the walk returns to its line (y = 0) by at most the return step a
    step, without overshooting it; without a line it walks on where it landed."""
    start = {"left": np.array([0.4, 0.29]), "right": np.array([0.4, 0.11])}
    runs = {}
    for path_y in (None, 0.0):
        feet = {k: v.copy() for k, v in start.items()}
        phases = [Phase("double", 0.0, 0.45, feet["left"], feet["right"])]
        append_pause_and_walk(phases, GAIT, 0.25, 0.45, feet, 12, PAUSE_AFTER_STEP_S, path_y, PATH_RETURN_STEP_M)
        runs[path_y] = _midlines(phases, start)
    assert runs[None] == pytest.approx([0.2] * 12)
    back = runs[0.0]
    assert back[-1] == pytest.approx(0.0, abs=1e-9) and all(m >= -1e-9 for m in back)
    steps = np.diff([0.2, *back])
    assert np.all(steps <= 1e-9) and np.all(steps >= -PATH_RETURN_STEP_M - 1e-9)
    assert back[6] == pytest.approx(0.0, abs=1e-9)  # the closing step as it was, 0.02, then 0.04 a step


def test_a_capture_steps_replan_walks_back_to_the_line_the_walk_started_on():
    plan = plan_walk(GAIT, 12, 0.25)
    i = next(k for k, p in enumerate(plan.phases) if p.kind == "single" and p.stance == "left")
    ph = plan.phases[i]
    out = Phase("single", ph.t0, ph.t1, ph.zmp_from, ph.zmp_to, stance="left", swing_from=ph.swing_from,
                swing_to=ph.zmp_from + np.array([0.1, -0.25]), recovery=True)  # a capture step outward
    new = replan(plan, i, out, GAIT, 0.25, 8)
    last = [p for p in new.phases if p.kind == "single"][-2:]
    assert abs(float(last[0].swing_to[1] + last[1].swing_to[1]) / 2.0) < 0.01  # back on y = 0


def test_a_cross_over_that_would_bring_the_legs_together_is_moved_back_until_they_clear():
    stance = np.array([0.4, 0.09])
    deep = Phase("single", 0.0, 0.3, stance, stance, stance="left", swing_from=np.array([0.2, -0.09]),
                 swing_to=np.array([0.62, 0.2]), recovery=True, path=SwingPath.FORWARD_FIRST)
    trunk = (np.array([0.4, 0.05]), np.array([0.48, 0.14]))
    checker = leg_clearance()
    assert checker.swing(deep, 0.04, GAIT.hip_height, *trunk) < LEG_CLEARANCE_M  # thighs meet
    cleared = clear_cross_over(deep, GAIT, trunk)
    assert cleared.swing_to[1] < 0.2
    if cleared.path == SwingPath.FORWARD_FIRST:
        assert checker.swing(cleared, 0.04, GAIT.hip_height, *trunk) >= LEG_CLEARANCE_M
