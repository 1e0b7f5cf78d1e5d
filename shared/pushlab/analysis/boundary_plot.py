"""The picture of ``pushlab boundary``: per gait phase, the largest recovered push of each strategy
set (the COM velocity change measured on the plant) over the analytic LIPM bounds.

A pure function of :func:`pushlab.analysis.boundary.boundary`'s result (or the same object read
back from ``pushlab boundary --json``), so a saved measurement is re-drawn without running an
episode. A second result is drawn beside it or over it (realistic against ideal sensing, one
controller version against another).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from pushlab.analysis.boundary import BANDS, FIRST_PUSH_S, MAX_IMPULSE_NS
from pushlab.analysis.plotting import STEP_COLORS, new_figure, save_png
from pushlab.config import GAITS
from pushlab.vocabulary import Strategy, StrategySet

LAYOUTS: tuple[str, ...] = ("side-by-side", "overlay")
#: Each analytic bound in the colour of the strategy set that should reach it.
BAND_STYLE: dict[str, tuple[str, str, str]] = {  # name -> (colour, line style, legend text)
    BANDS[0]: (STEP_COLORS[1], "--", f"{Strategy.ANKLE} (CoP in the sole)"),
    BANDS[1]: (STEP_COLORS[2], "--", f"{Strategy.HIP} (ankle + flywheel)"),
    BANDS[2]: (STEP_COLORS[3], "--", "one step"),
    BANDS[3]: (STEP_COLORS[3], ":", "N steps (N \u2192 \u221e)"),
}
SET_COLOR: dict[str, str] = {str(s): STEP_COLORS[i] for i, s in enumerate(StrategySet)}
SET_TEXT: dict[str, str] = {StrategySet.NONE: f"{StrategySet.NONE} (the gait's feedback only)"}
_DIRECTION_WORDS = {0: "forward, from behind", 90: "to the left", 180: "backward, from the front",
                    -180: "backward, from the front", -90: "to the right"}
_ENTRY_KEYS = ("measured", "impulse_ns", "analytic")


@dataclass(frozen=True)
class Series:
    """One boundary result as arrays over its push times (seconds)."""

    t: np.ndarray
    measured: dict[str, np.ndarray]  # strategy set -> COM dv, m/s
    at_limit: dict[str, np.ndarray]  # strategy set -> recovered the largest impulse tried (a lower bound)
    analytic: dict[str, np.ndarray]  # bound -> COM dv, m/s


def check_result(result: object) -> dict:
    """``result`` if it has the shape ``boundary()`` returns; else ValueError with what is missing."""
    if not isinstance(result, dict):
        raise ValueError("a boundary result is a JSON object")
    missing = [k for k in ("gait", "direction_deg", "phases", "sensors", "measured", "analytic", "per_phase")
               if k not in result]
    if missing:
        raise ValueError(f"a boundary result needs {', '.join(missing)}")
    if not isinstance(result["per_phase"], dict) or not result["per_phase"]:
        raise ValueError("per_phase must be a non-empty object of push times")
    for t, entry in result["per_phase"].items():
        lost = [k for k in _ENTRY_KEYS if not isinstance(entry, dict) or not isinstance(entry.get(k), dict)]
        if lost:
            raise ValueError(f"per_phase[{t!r}] needs {', '.join(lost)}")
        if any(b not in entry["analytic"] for b in BANDS):
            raise ValueError(f"per_phase[{t!r}].analytic needs {', '.join(BANDS)}")
    return result


def load_result(path: str | Path) -> dict:
    """A result saved by ``pushlab boundary --json`` (ValueError if it is not one, OSError if unreadable)."""
    try:
        return check_result(json.loads(Path(path).read_text()))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None


def series(result: dict) -> Series:
    keys = sorted(result["per_phase"], key=float)
    entries = [result["per_phase"][k] for k in keys]
    sets = [str(s) for s in StrategySet if all(str(s) in e["measured"] for e in entries)]
    col = lambda field, name: np.array([float(e[field][name]) for e in entries])  # noqa: E731
    return Series(
        t=np.array([float(k) for k in keys]),
        measured={s: col("measured", s) for s in sets},
        at_limit={s: col("impulse_ns", s) >= MAX_IMPULSE_NS for s in sets},
        analytic={b: col("analytic", b) for b in BANDS},
    )


def labels(result: dict) -> dict[str, str]:
    """The words that say what was measured: gait, push direction, sensor profile."""
    deg = float(result["direction_deg"])
    word = _DIRECTION_WORDS.get(int(deg)) if deg.is_integer() else None
    return {
        "gait": f"{result['gait']} gait",
        "direction": f"push toward {deg:g}\u00b0" + (f" ({word})" if word else ""),
        "sensors": f"{result['sensors']} sensors",
    }


def describe(result: dict) -> str:
    return ", ".join(labels(result).values())


def _draw_analytic(ax: Axes, s: Series) -> list[Line2D]:
    out = []
    for name, (color, style, text) in BAND_STYLE.items():
        (line,) = ax.plot(s.t, s.analytic[name], color=color, linestyle=style, linewidth=1.3, alpha=0.9,
                          label=text)
        out.append(line)
    return out


def _draw_measured(ax: Axes, s: Series, hollow: bool = False) -> list[Line2D]:
    out = []
    for name, dv in s.measured.items():
        color = SET_COLOR[name]
        face = "white" if hollow else color
        (line,) = ax.plot(s.t, dv, color=color, marker="o", markersize=5, markerfacecolor=face,
                          linewidth=1.2 if hollow else 2.0, alpha=0.75 if hollow else 1.0,
                          label=SET_TEXT.get(name, name))
        limit = s.at_limit[name]
        if limit.any():  # the search's ceiling was recovered: the boundary lies above the point
            ax.plot(s.t[limit], dv[limit], linestyle="none", marker="^", markersize=9, markerfacecolor=face,
                    markeredgecolor=color)
        out.append(line)
    return out


def _draw_levels(ax: Axes, result: dict) -> None:
    """The ball levels' COM dv (impulse / mass) as faint lines, where they fall inside the plot."""
    top = ax.get_ylim()[1]
    for level, cal in (result.get("levels") or {}).items():
        dv = float(cal.get("dv_mps", np.nan))
        if 0.0 < dv < top:
            ax.axhline(dv, color="0.6", linewidth=0.7, linestyle="-.", zorder=0)
            ax.annotate(f"ball {level}", (1.0, dv), xycoords=("axes fraction", "data"), xytext=(-3, 2),
                        textcoords="offset points", ha="right", va="bottom", fontsize=7, color="0.4")


def _frame(ax: Axes, result: dict, s: Series, title: str) -> None:
    ax.set_xlabel("push time (s)")
    ax.set_ylabel("COM velocity change \u0394v (m/s)")
    ax.set_title(title, fontsize=9)
    ax.set_xticks(s.t)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, color="0.9", linewidth=0.6)
    gait = GAITS.get(str(result["gait"]))
    if gait is not None:
        cycle = 2.0 * gait.step_period
        top = ax.secondary_xaxis("top", functions=(lambda t: (t - FIRST_PUSH_S) / cycle,
                                                   lambda f: FIRST_PUSH_S + f * cycle))
        top.set_xlabel("fraction of the gait cycle (two steps)", fontsize=8)
        top.tick_params(labelsize=7)


def _limit_handle() -> Line2D:
    return Line2D([], [], color="black", linestyle="none", marker="^", markersize=8, markerfacecolor="white",
                  label=f"recovered the largest push tried\n({MAX_IMPULSE_NS:g} N s): the boundary lies above")


def _heading(text: str) -> Line2D:
    return Line2D([], [], linestyle="none", label=text)


def _legend(fig, groups: dict[str, list[Line2D]], limits: bool) -> None:
    """One legend right of the plots: each group of handles under its heading, then the search's ceiling."""
    handles, headings = [], []
    for title, group in groups.items():
        headings.append(len(handles))
        handles += [_heading(title), *group]
    if limits:
        handles.append(_limit_handle())
    leg = fig.legend(handles=handles, loc="outside right upper", ncols=1, fontsize=7.5, frameon=False,
                     handlelength=2.6)
    for i in headings:
        leg.get_texts()[i].set_fontweight("bold")


def plot_boundary(result: dict, path: str | Path, compare: dict | None = None, layout: str = LAYOUTS[0]) -> Path:
    """Draw ``result`` (and ``compare`` beside it or over it, ``layout`` in :data:`LAYOUTS`) to a PNG at ``path``."""
    check_result(result)
    if compare is None:
        return _plot_one(result, path)
    check_result(compare)
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}: {layout!r}")
    return (_plot_side_by_side if layout == LAYOUTS[0] else _plot_overlay)(result, compare, path)


TITLE = "Largest recovered push per gait phase"
MEASURED = "measured on the plant"
ANALYTIC = "analytic LIPM bounds"


def _plot_one(result: dict, path: str | Path) -> Path:
    s = series(result)
    fig = new_figure(7.5, 4.8)
    ax = fig.add_subplot()
    analytic, measured = _draw_analytic(ax, s), _draw_measured(ax, s)
    _frame(ax, result, s, describe(result))
    _draw_levels(ax, result)
    fig.suptitle(TITLE, fontsize=11)
    _legend(fig, {MEASURED: measured, ANALYTIC: analytic}, any(a.any() for a in s.at_limit.values()))
    return save_png(fig, path)


def _plot_side_by_side(result: dict, compare: dict, path: str | Path) -> Path:
    fig = new_figure(12.0, 4.8)
    axes = fig.subplots(1, 2, sharey=True)
    limits = False
    for ax, r in zip(axes, (result, compare), strict=True):
        s = series(r)
        analytic, measured = _draw_analytic(ax, s), _draw_measured(ax, s)
        _frame(ax, r, s, describe(r))
        limits = limits or any(a.any() for a in s.at_limit.values())
    axes[1].set_ylabel("")
    for ax, r in zip(axes, (result, compare), strict=True):
        _draw_levels(ax, r)  # after sharey has settled the common range
    fig.suptitle(TITLE, fontsize=11)
    _legend(fig, {MEASURED: measured, ANALYTIC: analytic}, limits)
    return save_png(fig, path)


def _plot_overlay(result: dict, compare: dict, path: str | Path) -> Path:
    a, b = labels(result), labels(compare)
    common = [v for k, v in a.items() if b[k] == v]
    own = [" ".join(v for k, v in x.items() if a[k] != b[k]) or "same conditions" for x in (a, b)]
    s, c = series(result), series(compare)
    fig = new_figure(8.5, 5.2)
    ax = fig.add_subplot()
    analytic = _draw_analytic(ax, s)
    filled, hollow = _draw_measured(ax, s), _draw_measured(ax, c, hollow=True)
    _frame(ax, result, s, ", ".join(common) + f"\nfilled: {own[0]}, hollow: {own[1]}")
    _draw_levels(ax, result)
    fig.suptitle(TITLE, fontsize=11)
    limits = any(x.any() for x in (*s.at_limit.values(), *c.at_limit.values()))
    groups = {f"measured, {own[0]} (filled)": filled, f"measured, {own[1]} (hollow)": hollow,
              f"{ANALYTIC}, {own[0]}": analytic}
    _legend(fig, groups, limits)
    return save_png(fig, path)
