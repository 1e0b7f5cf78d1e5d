"""`pushlab map` without episodes: the direction labels, the phases of a walk log, the bracketed
bisection (against a scripted outcome), and the map's files from a synthetic map (JSON and
Parquet hold the same cells; the PNG is a real, non-blank image)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from pushlab.analysis import boundary
from pushlab.analysis.push_map import (
    CellTask,
    MapPlan,
    MapSettings,
    Phase,
    assemble,
    directions,
    froude,
    phases_of,
    relative_direction,
)
from pushlab.analysis.push_map_io import MAP_PNG, cell_rows, edge_column, load_map, write_map
from pushlab.analysis.push_map_run import Progress
from pushlab.vocabulary import StrategySet, Support


def test_eight_directions_every_45_degrees_from_forward():
    assert directions(8) == [0.0, 45.0, 90.0, 135.0, 180.0, -135.0, -90.0, -45.0]
    assert directions(2) == [0.0, 180.0]


@pytest.mark.parametrize(("angle", "left", "right"), [
    (0.0, "forward", "forward"),
    (180.0, "backward", "backward"),
    (90.0, "outward", "inward"),  # a push to the left: past the left sole's outer edge
    (-90.0, "inward", "outward"),
    (45.0, "forward-outward", "forward-inward"),
    (-135.0, "backward-inward", "backward-outward"),
])
def test_direction_words_relative_to_the_stance_leg(angle, left, right):
    assert relative_direction(angle, Support.LEFT) == left
    assert relative_direction(angle, Support.RIGHT) == right


def _walk_log() -> dict[str, np.ndarray]:
    """A walk sampled at 10 Hz: double 0-1 s, left stance 1-2 s, double 2-2.5 s, right stance 2.5-3.5 s."""
    t = np.round(np.arange(0.0, 3.5, 0.1), 3)
    support = np.where(t < 1.0, Support.DOUBLE, np.where(t < 2.0, Support.LEFT, np.where(t < 2.5, Support.DOUBLE,
                                                                                           Support.RIGHT)))
    cp = np.column_stack([t * 0.3 + 0.05, np.zeros_like(t)])
    zmp = np.column_stack([t * 0.3, np.zeros_like(t)])
    return {"t": t, "support": support.astype(str), "capture_point": cp, "zmp_ref": zmp}


def test_phases_name_support_stance_and_fraction():
    single, double = phases_of(_walk_log(), [1.5, 2.2])
    assert (single.support, single.stance) == (Support.LEFT, Support.LEFT)
    assert single.fraction == pytest.approx(0.5)
    # in double support the stance leg is the one that takes the weight next
    assert (double.support, double.stance) == (Support.DOUBLE, Support.RIGHT)
    assert double.fraction == pytest.approx(0.4)
    assert single.cp_offset == pytest.approx((0.05, 0.0))


def _scripted(monkeypatch, edge_ns: float) -> list[float]:
    """``boundary.trial`` replaced by a sharp edge at ``edge_ns``; returns the impulses tried."""
    tried: list[float] = []

    def fake(probe, impulse):
        tried.append(impulse)
        return impulse <= edge_ns, impulse / 32.0

    monkeypatch.setattr(boundary, "trial", fake)
    return tried


@pytest.mark.parametrize(("edge", "bracket"), [(13.0, (5.0, 20.0)), (26.0, (5.0, 20.0)), (2.0, (5.0, 20.0)),
                                               (13.0, None)])
def test_the_bisection_finds_the_edge_inside_and_outside_its_first_bracket(monkeypatch, edge, bracket):
    tried = _scripted(monkeypatch, edge)
    probe = boundary.Probe("normal", StrategySet.ANKLE_HIP_STEP, 2.0, 0.0)
    impulse, dv = boundary.largest_recoverable_impulse(probe, bracket, tolerance_dv=0.01)
    assert impulse <= edge  # a recovered push
    assert (edge - impulse) / 32.0 <= 0.01  # within the tolerance of the edge
    assert dv == pytest.approx(impulse / 32.0)
    assert any(t > edge for t in tried)  # a fall above it was seen


def test_a_bracket_inside_the_edge_costs_fewer_trials_than_the_full_range(monkeypatch):
    tried = _scripted(monkeypatch, 13.0)
    probe = boundary.Probe("normal", StrategySet.ANKLE_HIP_STEP, 2.0, 0.0)
    boundary.largest_recoverable_impulse(probe, (6.0, 18.0), 0.01)
    bracketed = len(tried)
    tried.clear()
    boundary.largest_recoverable_impulse(probe, None, 0.01)
    assert bracketed < len(tried)


def synthetic_map(scale: float = 1.0) -> dict:
    """A 2 x 2 map from hand-made cells (no episode): 0 and 180 deg at a right-stance and a double phase."""
    settings = MapSettings(directions=2, phases=2, edge_factors=(0.9, 1.0, 1.2))
    phases = [Phase(2.0, Support.RIGHT, Support.RIGHT, 0.6, (0.07, 0.0)),
              Phase(2.8, Support.DOUBLE, Support.LEFT, 0.3, (0.1, 0.0))]
    plan = MapPlan(settings, 0.667, phases)
    measured = []
    for angle, base in ((0.0, 0.40), (180.0, 0.30)):
        for ph, extra in zip(phases, (0.0, 0.1), strict=True):
            dv = scale * (base + extra)
            plan.labels[(angle, ph.time_s)] = {
                "relative_direction": relative_direction(angle, ph.stance), "support": ph.support,
                "stance_leg": ph.stance, "phase_fraction": ph.fraction, "capture_point_offset_m": 0.05,
                "analytic": {"step1": 0.45, "step_inf": 0.62}}
            edge = [{"factor": f, "impulse_ns": 32 * dv * f, "dv_mps": dv * f, "recovered": f <= 1.0 or angle > 0}
                    for f in settings.edge_factors]
            measured.append({"direction_deg": angle, "phase_s": ph.time_s, "max_impulse_ns": 32 * dv,
                             "max_dv_mps": dv, "success": edge,
                             "success_rate": sum(e["recovered"] for e in edge) / len(edge)})
    plan.tasks = [CellTask(boundary.Probe("normal", settings.strategies, 2.0, 0.0), (1.0, 2.0))]
    result = assemble(plan, measured[::-1])  # any order in
    result["wall_time_s"] = 1.0
    return result


def test_assemble_sorts_cells_and_takes_the_weakest_phase_per_direction():
    result = synthetic_map()
    assert [(c["direction_deg"], c["phase_s"]) for c in result["cells"]] == [
        (0.0, 2.0), (0.0, 2.8), (180.0, 2.0), (180.0, 2.8)]
    assert result["min_by_direction"] == pytest.approx({"0": 0.40, "180": 0.30})
    assert result["max_by_direction"] == pytest.approx({"0": 0.50, "180": 0.40})
    assert result["min_by_relative_direction"] == pytest.approx({"forward": 0.40, "backward": 0.30})
    assert result["cells"][0]["froude"] == pytest.approx(0.40 / math.sqrt(9.81 * 0.667))
    assert froude(0.48, 1.0) == pytest.approx(0.153, abs=1e-3)


def test_the_files_hold_the_same_cells_and_a_real_picture(tmp_path):
    result = synthetic_map()
    paths = write_map(result, tmp_path / "m", compare=synthetic_map(0.8))
    saved = json.loads(paths["json"].read_text())
    assert saved == load_map(tmp_path / "m")
    table = pd.read_parquet(paths["parquet"])
    assert len(table) == len(saved["cells"]) == 4
    for row, cell in zip(table.to_dict("records"), saved["cells"], strict=True):
        for k in ("direction_deg", "phase_s", "relative_direction", "support", "max_dv_mps", "max_impulse_ns",
                  "froude", "success_rate"):
            assert row[k] == cell[k]
        for e in cell["success"]:
            assert row[edge_column("dv", e["factor"])] == e["dv_mps"]
            assert bool(row[edge_column("recovered", e["factor"])]) == e["recovered"]
    assert cell_rows(saved) == cell_rows(result)
    with Image.open(tmp_path / "m" / MAP_PNG) as im:
        assert im.format == "PNG" and im.width > 800 and im.height > 400
        pixels = np.asarray(im.convert("L"), dtype=float)
    assert pixels.std() > 20.0  # not blank
    assert not list((tmp_path / "m").glob(".*.tmp"))  # no temporary file left


def test_load_map_refuses_what_is_not_a_map(tmp_path):
    (tmp_path / "map.json").write_text(json.dumps({"gait": "normal"}))
    with pytest.raises(ValueError, match="cells"):
        load_map(tmp_path)


def test_progress_is_silent_off_a_terminal(capsys):
    bar = Progress(3, enabled=False)
    for _ in range(3):
        bar.update()
    bar.close()
    assert bar.done == 3
    assert capsys.readouterr().err == ""


def test_settings_refuse_an_empty_grid():
    with pytest.raises(ValueError):
        MapSettings(directions=0)


def test_compare_cells_pairs_edge_pushes_by_factor_and_says_when_they_were_the_same():
    from pushlab.analysis.push_map import compare_cells

    def cell(d, t, dv, edges):
        return {"direction_deg": d, "phase_s": t, "max_dv_mps": dv, "success_rate": None,
                "success": [{"factor": f, "impulse_ns": i, "recovered": ok} for f, i, ok in edges]}

    other = {"gait": "normal", "sensors": "realistic",
             "cells": [cell(0.0, 2.0, 0.5, [(0.9, 9.0, True), (1.0, 10.0, True), (1.1, 11.0, False)])]}
    same = {"gait": "normal", "sensors": "realistic",
            "cells": [cell(0.0, 2.0, 0.4, [(1.1, 11.0, True), (0.9, 9.0, True), (1.0, 10.0, False)]),
                      cell(90.0, 2.0, 0.2, [])]}
    cmp = compare_cells(same, other)
    assert cmp["n"] == 1 and cmp["unmatched"] == 1 and cmp["worse"] == 1
    assert cmp["same_edge_pushes"] and cmp["recovered_without_others_maxima"] == [2, 1, 2]  # 0.9 and 1.1 only
    own = {"gait": "normal", "sensors": "realistic",
           "cells": [cell(0.0, 2.0, 0.4, [(0.9, 7.2, True), (1.0, 8.0, True), (1.1, 8.8, False)])]}
    assert not compare_cells(own, other)["same_edge_pushes"]  # its own edge: not the same pushes
    assert compare_cells(own, other)["recovered_without_others_maxima"] is None
    with pytest.raises(ValueError, match="gait"):
        compare_cells(dict(own, gait="crouch2"), other)
