"""`pushlab boundary --plot`: a synthetic boundary result (the shape ``boundary()`` returns, the
README's normal-gait table as its numbers) drawn to PNG, alone and beside or over a second one,
and re-drawn from saved JSON through the CLI without running an episode."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from pushlab import cli
from pushlab.analysis.boundary import BANDS, MAX_IMPULSE_NS
from pushlab.analysis.boundary_plot import SET_COLOR, check_result, load_result, plot_boundary, series
from pushlab.analysis.plotting import DPI
from pushlab.vocabulary import SensorProfile, StrategySet

MASS_KG = 20.0
#: push time, capture point ahead of the sole, measured dv per strategy set, analytic dv per bound (README table).
TABLE = (
    (2.0, 0.077, (0.27, 0.49, 0.54, 0.50), (0.12, 0.18, 0.49, 0.66)),
    (2.2, 0.112, (0.49, 0.58, 0.54, 0.72), (0.00, 0.05, 0.36, 0.52)),
    (2.4, 0.059, (0.31, 0.41, 0.42, 0.46), (0.20, 0.26, 0.56, 0.73)),
    (2.6, 0.036, (0.24, 0.39, 0.45, 0.54), (0.28, 0.34, 0.65, 0.82)),
)


def synthetic_result(sensors: str = SensorProfile.REALISTIC, scale: float = 1.0,
                     ceiling_at: float | None = None) -> dict:
    """A boundary result as ``boundary()`` returns it (``levels`` with the keys the CLI prints)."""
    per_phase = {}
    for t, offset, measured, analytic in TABLE:
        dv = {str(s): scale * v for s, v in zip(StrategySet, measured, strict=True)}
        impulse = {s: v * MASS_KG for s, v in dv.items()}
        if t == ceiling_at:
            impulse[StrategySet.ANKLE_HIP_STEP] = MAX_IMPULSE_NS
        per_phase[f"{t:.3f}"] = {"measured": dv, "impulse_ns": impulse,
                                 "analytic": dict(zip(BANDS, analytic, strict=True)), "capture_point_offset_m": offset}
    entries = per_phase.values()
    return {
        "gait": "normal", "direction_deg": 0.0, "phases": len(TABLE), "sensors": str(sensors), "mass_kg": MASS_KG,
        "analytic": {b: min(e["analytic"][b] for e in entries) for b in BANDS},
        "measured": {str(s): min(e["measured"][s] for e in entries) for s in StrategySet},
        "per_phase": per_phase,
        "levels": {"low": {"impulse_ns": 3.0, "dv_mps": 0.15, "phases_per_band": {BANDS[1]: 4}}},
    }


def _png(path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB"))


def _has_color(img: np.ndarray, hex_color: str) -> bool:
    rgb = np.array([int(hex_color[i : i + 2], 16) for i in (1, 3, 5)])
    return bool(np.any(np.all(np.abs(img.astype(int) - rgb) <= 3, axis=2)))


def test_one_result_is_a_png_of_the_figure_size_with_every_strategy_set_drawn(tmp_path):
    path = plot_boundary(synthetic_result(), tmp_path / "sub" / "boundary.png")
    img = _png(path)
    assert img.shape == (round(4.8 * DPI), round(7.5 * DPI), 3)
    for s in StrategySet:
        assert _has_color(img, SET_COLOR[s]), s
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # lines, text and antialiasing, not a blank page


@pytest.mark.parametrize(("layout", "size_in"), [("side-by-side", (12.0, 4.8)), ("overlay", (8.5, 5.2))])
def test_a_compare_is_drawn_beside_or_over(tmp_path, layout, size_in):
    ideal = synthetic_result(SensorProfile.IDEAL, scale=1.1)
    path = plot_boundary(synthetic_result(ceiling_at=2.2), tmp_path / f"{layout}.png", ideal, layout)
    assert _png(path).shape == (round(size_in[1] * DPI), round(size_in[0] * DPI), 3)
    with pytest.raises(ValueError, match="layout must be one of"):
        plot_boundary(synthetic_result(), tmp_path / "x.png", ideal, "stacked")


def test_series_marks_the_search_ceiling_and_sorts_push_times():
    r = synthetic_result(ceiling_at=2.2)
    r["per_phase"] = dict(reversed(r["per_phase"].items()))
    s = series(r)
    assert s.t.tolist() == [2.0, 2.2, 2.4, 2.6]
    assert s.at_limit[StrategySet.ANKLE_HIP_STEP].tolist() == [False, True, False, False]
    assert not s.at_limit[StrategySet.NONE].any()
    assert s.analytic[BANDS[2]].tolist() == [0.49, 0.36, 0.56, 0.65]


@pytest.mark.parametrize(
    ("mutate", "reason"),
    [
        (lambda r: r.pop("per_phase"), "needs per_phase"),
        (lambda r: r.update(per_phase={}), "non-empty"),
        (lambda r: r["per_phase"]["2.000"].pop("analytic"), "needs analytic"),
        (lambda r: r["per_phase"]["2.000"]["analytic"].pop(BANDS[3]), "analytic needs"),
    ],
)
def test_a_result_of_another_shape_is_refused_with_what_is_missing(mutate, reason):
    r = synthetic_result()
    mutate(r)
    with pytest.raises(ValueError, match=reason):
        check_result(r)


def test_the_cli_replots_saved_json_without_running_episodes(tmp_path, capsys):
    saved, other = tmp_path / "realistic.json", tmp_path / "ideal.json"
    saved.write_text(json.dumps(synthetic_result()))
    other.write_text(json.dumps(synthetic_result(SensorProfile.IDEAL, scale=1.1)))
    out = tmp_path / "boundary.png"
    argv = ["boundary", "--from-json", str(saved), "--compare", str(other), "--compare-layout", "overlay"]
    assert cli.main([*argv, "--plot", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == load_result(saved)  # stdout stays one JSON object
    assert _png(out).shape == (round(5.2 * DPI), round(8.5 * DPI), 3)
    assert cli.main(["boundary", "--from-json", str(saved), "--plot", str(tmp_path / "one.png")]) == 0
    assert "analytic (walking, min over phases)" in capsys.readouterr().out and (tmp_path / "one.png").is_file()


@pytest.mark.parametrize(
    ("extra", "reason"),
    [
        (["--compare", "x.json"], "give --plot"),
        (["--plot", "p.png", "--compare-layout", "stacked"], "--compare-layout must be one of"),
        (["--plot", "p.png", "--compare", "missing.json"], "No such file"),
        (["--plot", "p.png", "--compare", "bad.json"], "not JSON"),
    ],
)
def test_cli_refusals_come_before_any_episode_runs(tmp_path, capsys, monkeypatch, extra, reason):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.json").write_text("{")
    assert cli.main(["boundary", "--phases", "64", "--workers", "1", *extra]) == 2  # would take hours if it ran
    assert reason in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists()
