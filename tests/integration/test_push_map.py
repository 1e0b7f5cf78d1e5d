"""`pushlab map` and the faster sweeps on real episodes: an early-stopped trial gives the full
episode's outcome, a copied walk gives a fresh episode's trajectory, and a tiny map (2 directions x
2 phases, short walks, coarse tolerance) run through the CLI, in a process pool and on a Dask
cluster on loopback."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from pushlab import cli
from pushlab.analysis.boundary import Probe, WalkFork, probe_config, trial
from pushlab.analysis.push_map import MapSettings
from pushlab.analysis.push_map_io import CELLS_PARQUET, MAP_JSON, MAP_PNG
from pushlab.episode.runner import EarlyStop, run_episode
from pushlab.vocabulary import StrategySet, Support

STRATEGIES = StrategySet.ANKLE_HIP_STEP
#: (push time s, direction deg, impulse N s, strategies) near the edge of the normal gait: two recovered,
#: a fall (outward at the end of double support: past the cross-over's 8.5 N s there), and a late fall
#: (the bare gait walks on for 3 steps after the push, then falls).
PUSHES = ((2.0, 45.0, 12.0, STRATEGIES), (2.2, 180.0, 8.0, STRATEGIES), (2.4, 90.0, 9.5, STRATEGIES),
          (2.0, 0.0, 15.8, StrategySet.NONE))
#: The tiny map: its cells walk 6 footsteps and pass after 2 more; a 0.1 m/s search; the max and 1.3 x it.
TINY = ["--gait", "normal", "--steps", "6", "--steps-after", "2", "--tolerance", "0.1", "--edge-factors", "1,1.3"]


def test_an_early_stopped_trial_gives_the_full_episodes_outcome_and_a_copied_walk_its_trajectory():
    outcomes = []
    for i, (t, angle, impulse, strategies) in enumerate(PUSHES):
        probe = Probe("normal", strategies, t, angle, steps=8, stop_steps=4)
        cfg = probe_config(probe, impulse)
        full = run_episode(cfg).summary()
        forked = WalkFork(probe).run(impulse).summary()  # the search's trial: copied walk, early stop
        p_full, p_forked = full["pushes"][0], forked["pushes"][0]
        assert p_forked["recovered"] == p_full["recovered"]
        assert p_forked["delta_v_mps"] == p_full["delta_v_mps"]
        assert forked.get("stopped_early", False) == p_full["recovered"]
        if p_full["recovered"]:
            assert forked["sim_time_s"] < full["sim_time_s"] - 2.0  # the walk's end was not simulated
        else:
            assert forked["trajectory_sha256"] == full["trajectory_sha256"]  # a fall ends both alike
        if i == 0:  # the copied walk's trajectory is a fresh early-stopped episode's, bit for bit
            fresh = run_episode(cfg, stop=EarlyStop(4)).summary()
            for k in ("trajectory_sha256", "pushes", "fell", "steps_completed", "sim_time_s", "stopped_early"):
                assert forked[k] == fresh[k]
        outcomes.append(p_full["recovered"])
    assert outcomes == [True, True, False, False]


@pytest.fixture(scope="module")
def tiny_map(tmp_path_factory):
    """The tiny map's folder and what ``pushlab map --json`` printed."""
    out = tmp_path_factory.mktemp("map")
    args = ["map", *TINY, "--directions", "2", "--phases", "2", "--workers", "2", "--out", str(out), "--json"]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert cli.main(args) == 0
    return out, json.loads(printed.getvalue())


def test_a_tiny_map_through_the_cli(tiny_map):
    out, printed = tiny_map
    saved = json.loads((out / MAP_JSON).read_text())
    assert printed == saved
    cells = saved["cells"]
    assert [(c["direction_deg"], c["phase_s"]) for c in cells] == [(0.0, 2.0), (0.0, 2.8), (180.0, 2.0), (180.0, 2.8)]
    # the unpushed walk: right stance over 1.7-2.2 s, left over 2.5-3.0 s
    assert [(c["support"], c["relative_direction"]) for c in cells] == [
        (Support.RIGHT, "forward"), (Support.LEFT, "forward"), (Support.RIGHT, "backward"), (Support.LEFT, "backward")]
    for c in cells:
        assert c["max_dv_mps"] > 0.1 and c["max_impulse_ns"] > 3.0
        assert c["froude"] == pytest.approx(c["max_dv_mps"] / np.sqrt(9.81 * saved["z_com_m"]))
        at = {e["factor"]: e for e in c["success"]}
        assert at[1.0]["recovered"] and at[1.0]["dv_mps"] == c["max_dv_mps"]
        assert at[1.3]["dv_mps"] > c["max_dv_mps"]
    assert sum(not c["success"][1]["recovered"] for c in cells) >= 3  # 30 % more falls (but for a ragged edge)
    assert set(saved["min_by_direction"]) == {"0", "180"}
    assert saved["min_by_direction"]["0"] == min(c["max_dv_mps"] for c in cells[:2])
    table = pd.read_parquet(out / CELLS_PARQUET)
    assert table[["direction_deg", "phase_s"]].values.tolist() == [[c["direction_deg"], c["phase_s"]] for c in cells]
    assert table["max_dv_mps"].tolist() == [c["max_dv_mps"] for c in cells]
    assert table["edge_recovered_x1.3"].tolist() == [c["success"][1]["recovered"] for c in cells]
    with Image.open(out / MAP_PNG) as im:
        assert im.format == "PNG"
        assert np.asarray(im.convert("L"), dtype=float).std() > 20.0


def test_a_cells_largest_push_is_recovered_when_tried_again(tiny_map):
    out, _ = tiny_map
    cell = json.loads((out / MAP_JSON).read_text())["cells"][0]
    probe = Probe("normal", STRATEGIES, cell["phase_s"], cell["direction_deg"], steps=6, stop_steps=2)
    assert trial(probe, cell["max_impulse_ns"]) == (True, cell["max_dv_mps"])


def test_the_same_cell_on_a_dask_cluster_on_loopback(tiny_map):
    from dask.distributed import LocalCluster

    from pushlab.analysis.push_map_run import push_map

    out, _ = tiny_map
    local = json.loads((out / MAP_JSON).read_text())["cells"][0]  # 0 deg at 2.0 s
    settings = MapSettings(directions=1, phases=1, steps=6, steps_after=2, tolerance_dv=0.1, edge_factors=(1.0, 1.3))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        result = push_map(settings, scheduler=cluster.scheduler_address, progress=False)
    (cell,) = result["cells"]
    assert result["ran_on"] == f"dask {cluster.scheduler_address}"
    for k in ("direction_deg", "phase_s", "max_impulse_ns", "max_dv_mps", "success", "support"):
        assert cell[k] == local[k]


def test_a_strategy_model_in_the_loop_on_the_same_cells_and_pushes(tiny_map, tmp_path):
    """A strategy-need model that always answers ``ankle`` chooses the strategy in every trial: the
    cell (0 deg at 2.0 s, one of the tiny map's) recovers less than with the analytic choice,
    which steps, and fewer of the same edge pushes."""
    from pushlab.analysis.model import Model
    from pushlab.analysis.model_store import ModelStore

    models = tmp_path / "models"
    ModelStore(models).save(Model(
        id="strategy-v001-test0000", task="strategy", created="2026-12-18T00:00:00+00:00", dataset_hash="test",
        all_features=["impact_dv"], features=["impact_dv"], feature_index=[0], mean=[0.0], scale=[1.0],
        centroids=[[0.0]], cluster_labels=["ankle"], labels=["ankle"]))
    analytic_dir, analytic = tiny_map
    out = tmp_path / "map"
    args = ["map", *TINY, "--directions", "1", "--phases", "1", "--workers", "1", "--out", str(out), "--json",
            "--strategy-from-classifier", str(models), "--policy-task", "strategy",
            "--edge-from", str(analytic_dir), "--compare", str(analytic_dir)]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert cli.main(args) == 0
    result = json.loads(printed.getvalue())
    assert result["strategy_policy"] == f"strategy model strategy-v001-test0000 in {models.resolve()}"
    assert result["settings"]["policy_model_id"] == "strategy-v001-test0000"  # pinned for every worker
    theirs = {(c["direction_deg"], c["phase_s"]): c for c in analytic["cells"]}
    for c in result["cells"]:
        other = theirs[(c["direction_deg"], c["phase_s"])]
        assert [e["impulse_ns"] for e in c["success"]] == pytest.approx(
            [e["impulse_ns"] for e in other["success"]])  # the analytic map's edge pushes
    (cell,) = result["cells"]
    assert (cell["direction_deg"], cell["phase_s"]) == (0.0, 2.0)
    cmp = result["compare"]
    assert cmp["n"] == 1 and cmp["same_edge_pushes"] and cmp["better"] == 0
    assert cmp["mean_success_rate"] < cmp["other_mean_success_rate"]
    assert cmp["recovered_without_others_maxima"][2] == 1  # the 1.3 x push; the 1.0 x is the analytic's own
    assert cell["max_dv_mps"] < theirs[(0.0, 2.0)]["max_dv_mps"]


def test_a_map_refuses_a_policy_model_the_loop_cannot_feed(tmp_path, capsys):
    args = ["map", *TINY, "--directions", "1", "--phases", "1", "--out", str(tmp_path / "m"),
            "--strategy-from-classifier", str(tmp_path / "no-models"), "--policy-task", "strategy"]
    assert cli.main(args) == 2
    assert "no strategy model" in capsys.readouterr().err
