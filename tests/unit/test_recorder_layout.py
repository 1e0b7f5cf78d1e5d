"""The recorder's entity layout and the robot shapes it draws from the MJCF."""

from __future__ import annotations

import math

import pytest

from pushlab.recorder import layout as L
from pushlab.recorder.model import _rotate, from_reply, parse_mjcf, quat_z_to, shipped
from pushlab.robot import BALL_BODY, CLASSIFIED_JOINTS, JOINT_NAMES, model_xml_path


def test_joint_paths_are_named_after_the_joints():
    assert [L.joint(j) for j in JOINT_NAMES] == [f"joints/{j}" for j in JOINT_NAMES]
    with pytest.raises(ValueError):
        L.joint("left_elbow")
    grouped = [j for js in L.JOINT_GROUPS.values() for j in js]
    assert sorted(grouped) == sorted(CLASSIFIED_JOINTS)


def test_paths_are_distinct_and_the_top_down_view_shows_the_ground():
    r = "walker"
    paths = [L.body(r, "trunk"), L.ball(r), L.push_arrow(r), L.com(r), L.com_path(r, 3), L.zmp(r, L.MEASURED),
             L.zmp(r, L.REFERENCE), L.capture_point(r), L.support_polygon(r), L.STRATEGY_LOG, L.PUSH_LOG,
             L.CLASSIFIER_LOG, L.STATUS_LOG, L.SUMMARY, L.zmp_plot("x", L.MEASURED), L.capture_point_plot("y")]
    assert len(set(paths)) == len(paths)
    assert L.ball(r) == L.body(r, BALL_BODY)
    top = L.top_down(r)
    for p in (L.zmp(r, L.MEASURED), L.capture_point(r), L.support_polygon(r)):
        assert p.startswith(top[0].removesuffix("**"))
    assert L.com(r) in top and L.push_arrow(r) in top and f"{L.body(r, 'left_foot')}/**" in top


def test_blueprint_builds():
    pytest.importorskip("rerun")
    from pushlab.recorder.blueprint import blueprint

    assert blueprint("walker") is not None


def test_shipped_model_shapes():
    m = shipped()
    assert set(m.joint_names) == set(JOINT_NAMES)
    kinds = {b: sorted(s.kind for s in ss) for b, ss in m.bodies.items()}
    assert kinds["trunk"] == ["box", "box", "sphere"]
    assert kinds["left_thigh"] == kinds["right_shank"] == ["capsule"]
    assert kinds["left_foot"] == ["box"] and kinds[BALL_BODY] == ["sphere"]
    thigh = m.bodies["left_thigh"][0]
    assert thigh.size == pytest.approx((0.045, 0.30))
    # fromto 0 0 0 -> 0 0 -0.30: the capsule's +z is turned onto -z
    assert _rotate(thigh.quat, (0.0, 0.0, 1.0)) == pytest.approx((0.0, 0.0, -1.0))


@pytest.mark.parametrize("d", [(1.0, 0.0, 0.0), (0.0, 1.0, 1.0), (0.3, -0.2, -0.9), (0.0, 0.0, 2.0)])
def test_quat_z_to_points_z_along_d(d):
    n = math.sqrt(sum(c * c for c in d))
    assert _rotate(quat_z_to(d), (0.0, 0.0, 1.0)) == pytest.approx(tuple(c / n for c in d), abs=1e-12)


def test_capsule_by_size_and_reply_errors():
    xml = """<mujoco><worldbody><body name="b"><geom type="capsule" size="0.05 0.1" pos="0 0 1"/>
             <geom type="plane" size="1 1 1"/></body></worldbody></mujoco>"""
    m = parse_mjcf(xml)
    [cap] = m.bodies["b"]
    assert cap.pos == pytest.approx((0.0, 0.0, 0.9)) and cap.size == pytest.approx((0.05, 0.2))
    with open(model_xml_path()) as f:
        assert set(from_reply({"format": "mjcf", "xml": f.read()}).bodies) == set(shipped().bodies)
    with pytest.raises(ValueError):
        from_reply({"format": "urdf", "xml": "<robot/>"})
