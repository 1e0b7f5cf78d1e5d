"""The picture of a push map: a polar plot of the weakest and strongest phase per direction over
the analytic one-step and capture (N-step) bounds, and a direction x phase heatmap.

A pure function of the map's object (``map.json``), so a saved map is re-drawn without running an
episode; a second map (``compare``) is drawn over the polar plot in grey.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.axes import Axes

from pushlab.analysis.plotting import DPI, STEP_COLORS, new_figure
from pushlab.analysis.push_map import ANALYTIC_KEYS
from pushlab.vocabulary import Support

_SUPPORT_TEXT = {Support.LEFT: "L", Support.RIGHT: "R", Support.DOUBLE: "DS"}
_WORLD_WORDS = {0: "forward", 45: "fwd-left", 90: "left", 135: "back-left", 180: "backward",
                -135: "back-right", -90: "right", -45: "fwd-right"}
_BOUND_STYLE = {ANALYTIC_KEYS[0]: ("--", "one-step bound"), ANALYTIC_KEYS[1]: (":", "capture bound (N steps)")}


def _per_direction(result: dict, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(directions in radians, closed, and the values of ``result[key]``) for a polar line."""
    dirs = [float(d) for d in result[key]]
    order = np.argsort(dirs)
    theta = np.radians(np.array(dirs)[order])
    values = np.array([v for v in result[key].values()], dtype=float)[order]
    return np.append(theta, theta[0]), np.append(values, values[0])


def _describe(result: dict) -> str:
    policy = result.get("strategy_policy", "analytic bounds")
    chosen = "" if policy == "analytic bounds" else f", chosen by a {policy.split(' model in ')[0]} model"
    return f"{result['gait']} gait, {result['sensors']} sensors, strategies {result['strategies']}{chosen}"


def _polar(ax: Axes, result: dict, compare: dict | None) -> None:
    ax.set_theta_zero_location("N")  # forward up, the robot's left to the left
    ax.set_theta_direction(1)
    for key, color, text in (("min_by_direction", STEP_COLORS[1], "weakest phase"),
                             ("max_by_direction", STEP_COLORS[2], "strongest phase")):
        theta, r = _per_direction(result, key)
        ax.plot(theta, r, color=color, marker="o", markersize=3.5, linewidth=1.6, label=text)
    analytic = result["analytic_by_direction"]
    for name, (style, text) in _BOUND_STYLE.items():
        theta, r = _per_direction({"a": {d: v[name] for d, v in analytic.items()}}, "a")
        ax.plot(theta, r, color=STEP_COLORS[3], linestyle=style, linewidth=1.2, label=f"{text}, weakest phase")
    if compare is not None:
        for key, style, text in (("min_by_direction", "-", "weakest"), ("max_by_direction", "--", "strongest")):
            theta, r = _per_direction(compare, key)
            ax.plot(theta, r, color="0.45", linestyle=style, linewidth=1.1, marker=".",
                    label=f"compare: {text} ({compare['strategies']}, "
                          f"{compare.get('strategy_policy', 'analytic bounds').split(' in ')[0]})")
    ax.set_thetagrids(range(0, 360, 45), [_WORLD_WORDS.get(d if d <= 180 else d - 360, "") for d in range(0, 360, 45)],
                      fontsize=6.5)
    ax.set_rlabel_position(157.5)
    ax.tick_params(axis="y", labelsize=5.5)
    ax.set_title("largest recovered COM \u0394v (m/s) per direction", fontsize=7.5)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=5.8, ncol=1, frameon=False)


def _ragged(cell: dict) -> bool:
    """A smaller push fell or a larger one was recovered: the edge is not one line."""
    return any((e["factor"] < 1.0 and not e["recovered"]) or (e["factor"] > 1.0 and e["recovered"])
               for e in cell["success"])


def _heatmap(fig, ax: Axes, result: dict) -> None:
    dirs = [float(d) for d in result["directions_deg"]]
    times = [float(t) for t in result["phases_s"]]
    grid = np.full((len(dirs), len(times)), np.nan)
    cells = {(float(c["direction_deg"]), float(c["phase_s"])): c for c in result["cells"]}
    for (d, t), c in cells.items():
        grid[dirs.index(d), times.index(t)] = c["max_dv_mps"]
    im = ax.imshow(grid, cmap="viridis", aspect="auto", origin="upper")
    for (d, t), c in cells.items():
        i, j = dirs.index(d), times.index(t)
        text = f"{c['max_dv_mps']:.2f}" + ("*" if _ragged(c) else "")
        light = c["max_dv_mps"] < np.nanmean(grid)
        ax.text(j, i, text, ha="center", va="center", fontsize=5.8, color="white" if light else "black")
    first = {float(c["phase_s"]): c for c in result["cells"]}
    ax.set_xticks(range(len(times)), [f"{t:.2f}s\n{_SUPPORT_TEXT.get(first[t]['support'], '?')} "
                                      f"{first[t]['phase_fraction']:.2f}" for t in times], fontsize=5.8)
    ax.set_yticks(range(len(dirs)), [f"{d:g}\u00b0 {_WORLD_WORDS.get(int(d), '')}" for d in dirs], fontsize=6.5)
    ax.set_xlabel("push time: support (L/R stance, DS double) and fraction of it", fontsize=7)
    ax.set_title("largest recovered COM \u0394v (m/s), direction x phase\n"
                 "* ragged edge: a smaller push fell or a larger one was recovered", fontsize=7)
    bar = fig.colorbar(im, ax=ax, shrink=0.9)
    bar.set_label("COM \u0394v (m/s)", fontsize=7)
    bar.ax.tick_params(labelsize=6)


def draw_map(result: dict, compare: dict | None = None) -> bytes:
    """The map's figure as PNG bytes."""
    fig = new_figure(7.5, 4.4)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.45))
    _polar(fig.add_subplot(grid[0, 0], projection="polar"), result, compare)
    _heatmap(fig, fig.add_subplot(grid[0, 1]), result)
    fig.suptitle(f"Push-recovery map: {_describe(result)}\nexact impulses (50 ms on the trunk); a push is "
                 f"recovered without a fall and with {result['settings']['steps_after']} more steps", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


__all__ = ["draw_map"]
