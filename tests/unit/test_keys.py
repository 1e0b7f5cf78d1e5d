"""Key expressions: one module, robot ids as single chunks, parsers invert builders."""

import pytest

from pushlab.transport import keys


def test_every_stream_key_is_under_the_robot():
    for stream in keys.STREAMS:
        assert keys.robot_key("r1", stream) == f"pushlab/r1/{stream}"
    assert keys.state_key("r1") == "pushlab/r1/state"
    assert keys.command_key("r1") == "pushlab/r1/command"
    assert keys.model_key("r1") == "pushlab/r1/model"
    assert keys.robot_all_key("r1") == "pushlab/r1/**"


def test_control_verbs():
    assert keys.CONTROL_VERBS == ("start", "push", "stop", "reset")
    assert [keys.control_key("a", v) for v in keys.CONTROL_VERBS] == [
        f"pushlab/a/control/{v}" for v in keys.CONTROL_VERBS
    ]
    assert keys.control_key("a", "*") == "pushlab/a/control/*"
    with pytest.raises(ValueError):
        keys.control_key("a", "explode")


@pytest.mark.parametrize("bad", ["", "a/b", "*", "**", "_all", "a b", "x$", "@live", "a" * 65, 3])
def test_bad_robot_ids_are_rejected(bad):
    with pytest.raises(ValueError):
        keys.check_robot_id(bad)


def test_wildcard_robot_for_subscriptions():
    assert keys.state_key("*") == "pushlab/*/state"
    with pytest.raises(ValueError):
        keys.robot_key("r1", "nope")


def test_parse_robot_key_inverts_builder():
    assert keys.parse_robot_key("pushlab/r-2/state") == ("r-2", "state")
    assert keys.parse_robot_key("pushlab/r/control/start") == ("r", "control/start")
    for bad in ("other/r/state", "pushlab/r", "pushlab/_all/state"):
        with pytest.raises(ValueError):
            keys.parse_robot_key(bad)


def test_liveliness_keys_are_verbatim_and_parse_back():
    k = keys.controller_live_key("abc", "r1")
    assert k == "pushlab/@live/controller/abc/r1"
    assert keys.parse_controller_live_key(k) == ("abc", "r1")
    assert keys.parse_controller_live_key(keys.controller_live_key("abc", None)) == ("abc", None)
    assert keys.sim_live_key("r1") == "pushlab/@live/sim/r1"
    assert keys.controller_live_selector() == "pushlab/@live/controller/**"
    with pytest.raises(ValueError):
        keys.live_key("sim", "a/b")


def test_classifier_key_and_rates():
    assert keys.classifier_key("push_level") == "pushlab/classifier/push_level"
    assert keys.STATUS_HZ > 0 and keys.BODIES_HZ > 0


def test_lease_key_and_sim_tokens():
    assert keys.lease_key("r1") == "pushlab/r1/lease" and keys.LEASE not in keys.STREAMS
    assert keys.sim_live_selector() == "pushlab/@live/sim/*"
    assert keys.parse_sim_live_key(keys.sim_live_key("r1")) == "r1"
    for bad in ("pushlab/@live/controller/abc/r1", "pushlab/@live/sim/r1/x", "pushlab/@live/sim/_all"):
        with pytest.raises(ValueError):
            keys.parse_sim_live_key(bad)
    with pytest.raises(ValueError):
        keys.lease_key("*/x")
