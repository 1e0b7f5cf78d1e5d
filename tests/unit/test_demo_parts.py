"""The demo's pieces without processes: the row rebuilt from the streams equals the in-process log,
the scenario, the table."""

from __future__ import annotations

import numpy as np
import pytest

from pushlab.demo.collect import EpisodeCollector
from pushlab.demo.scenario import CROUCH_GAIT, scenario
from pushlab.demo.table import render
from pushlab.transport.messages import encode, encode_command, encode_state, truth_body, zmp_body


@pytest.fixture(scope="module")
def streamed():
    """An in-process episode, and the state / truth / zmp / command messages a client would have seen."""
    from pushlab.episode.runner import Episode, EpisodeConfig, PushSpec

    cfg = EpisodeConfig(gait="normal", steps=2, pushes=[PushSpec("low", 1.6)])
    ep = Episode(cfg)
    plant = ep.plant
    col = EpisodeCollector("e1")
    while True:
        st = plant.state
        col.add_zmp(encode("zmp", {"episode": "e1", **zmp_body(st.seq, st.t, plant.measurement().to_dict())}, "w"))
        col.add_truth(encode("truth", {"episode": "e1", **truth_body(plant.truth)}, "w"))
        col.add_truth(encode("truth", {"episode": "other", **truth_body(plant.truth)}, "w"))
        if plant.finished():
            break
        col.add_state(encode_state("w", "e1", cfg.to_dict(), st))
        col.add_state(encode_state("w", "e1", cfg.to_dict(), st))  # a lockstep resend
        cmd = ep.controller.step(st)
        col.add_command(encode_command("w", "e1", cmd))
        col.add_command(encode_command("w", "other", cmd))  # another episode's traffic
        plant.step(cmd)
    return cfg, ep.logger.log(), col


def test_collected_log_equals_the_in_process_log(streamed):
    _, log, col = streamed
    got = col.log()
    n = len(got["t"])
    assert n == len(log["t"]) - 1  # the final state is not sent to a controller
    assert list(got) == list(log)
    for k, v in got.items():  # every column: ground truth, readings, estimate, measurement (NaN where NaN)
        np.testing.assert_array_equal(v, log[k][:n], err_msg=k)
    assert col.ignored >= 1
    assert len(col.states[0].accel) > 1 and np.array_equal(got["accel"][0], col.states[0].accel[-1])


def test_a_tick_without_its_ground_truth_is_left_out(streamed):
    cfg, _, col = streamed
    partial = EpisodeCollector("e1")
    partial.states, partial.zmps, partial.commands = col.states, col.zmps, col.commands
    partial.truths = {k: v for k, v in col.truths.items() if k != 3}
    assert 3 not in partial.ticks() and len(partial.ticks()) == len(col.ticks()) - 1


def test_row_is_a_classifier_episode(streamed):
    from pushlab.analysis import features as F
    from pushlab.analysis.dataset.schema import tick_columns_from_log

    cfg, log, col = streamed
    row = col.row(cfg.gait, cfg.resolved_speed)
    local = tick_columns_from_log(log)  # the dataset row of the in-process episode
    for k, v in tick_columns_from_log(col.log()).items():
        np.testing.assert_array_equal(v, local[k], err_msg=k)
    assert row["gait"] == "normal" and row["speed"] == cfg.resolved_speed
    assert np.isfinite(F.episode_features("push", row)).all()
    assert row["zmp_ref_x"][0] is None  # no command before the first tick: JSON null


def test_scenario_normal_levels_then_one_crouch():
    eps = scenario()
    assert [e.level for e in eps[:4]] == ["low", "medium", "medium-high", "high"]
    assert all(e.gait == "normal" and e.angle_deg == 0.0 for e in eps[:4])
    assert eps[4].gait == CROUCH_GAIT and len(eps) == 5
    req = eps[0].start_request()
    assert req["clock"] == "lockstep" and req["pushes"][0]["level"] == "low"
    with pytest.raises(ValueError):
        scenario(("huge",))


def test_table_has_every_column_and_placeholders():
    rows = [{"name": "normal-low", "level": "low", "impulse_ns": 3.97, "delta_v_mps": 0.102, "strategy": "ankle",
             "recovered": True, "predicted": "low", "region": "single_support_safe"},
            {"name": "normal-high", "level": "high", "impulse_ns": 14.8, "delta_v_mps": 0.49, "strategy": "step",
             "recovered": False, "predicted": None, "region": "outside"}]
    lines = render(rows).splitlines()
    for head in ("push level", "impulse N s", "COM dv m/s", "strategy", "recovered", "predicted level",
                 "ZMP region"):
        assert head in lines[0]
    assert "+0.102" in lines[2] and "yes" in lines[2]
    assert "no (fell)" in lines[3] and " - " in lines[3]
