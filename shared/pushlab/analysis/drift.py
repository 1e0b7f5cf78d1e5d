"""Drift after a recovered push (issue 16): does the walk go on along its original path?

``python -m pushlab.analysis.drift --map docs/map.json [--factor 0.8] [--steps-after 10]
[--workers 2] [--out drift.json]`` pushes each cell of a push-recovery map (its direction and
phase) with ``factor`` times the cell's largest recovered impulse, in a walk planned to go on for
``steps-after`` steps after the step the push lands in, and compares where the walk ends with the
unpushed walk of the same plan and seed. The walk goes along +x, so the drift is the difference
of the summaries' ``lateral_offset_m`` (the COM's sideways offset from its start at the end of
the walk, standing on both feet); ``along_m`` is the difference along the walk.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from pushlab.config import GAITS, every_core
from pushlab.episode.runner import EpisodeConfig, run_episode
from pushlab.vocabulary import PushMode
from pushlab.world.pushes import PushSpec


@dataclass(frozen=True)
class DriftTrial:
    gait: str
    direction_deg: float
    phase_s: float
    impulse_ns: float
    steps: int  # planned: the push's step and ``steps_after`` more


def steps_through(gait: str, t: float, steps_after: int) -> int:
    """A plan long enough to walk ``steps_after`` whole steps after the one in progress at ``t``."""
    from pushlab.control.footsteps import FIRST_SHIFT_S, SETTLE_S

    return max(0, math.floor((t - SETTLE_S - FIRST_SHIFT_S) / GAITS[gait].step_period)) + 1 + steps_after


def _end(cfg: EpisodeConfig) -> dict:
    res = run_episode(cfg)
    s, com = res.summary(), res.log["com"]
    return {"fell": s["fell"], "steps_completed": s["steps_completed"], "lateral_m": s["lateral_offset_m"],
            "along_m": float(com[-1, 0] - com[0, 0]),
            "recovered": bool(s["pushes"][0]["recovered"]) if s["pushes"] else None}


def run_trial(t: DriftTrial) -> dict:
    push = PushSpec(PushMode.IMPULSE, t.phase_s, t.direction_deg, impulse_ns=t.impulse_ns)
    pushed = _end(EpisodeConfig(gait=t.gait, steps=t.steps, pushes=[push]))
    unpushed = _end(EpisodeConfig(gait=t.gait, steps=t.steps))
    return {**asdict(t), "recovered": pushed["recovered"], "steps_completed": pushed["steps_completed"],
            "drift_m": pushed["lateral_m"] - unpushed["lateral_m"], "along_m": pushed["along_m"] - unpushed["along_m"]}


def trials_of_map(map_json: dict, factor: float, steps_after: int) -> list[DriftTrial]:
    gait = map_json["gait"]
    return [DriftTrial(gait, c["direction_deg"], c["phase_s"], round(factor * c["max_impulse_ns"], 3),
                       steps_through(gait, c["phase_s"], steps_after))
            for c in map_json["cells"] if c.get("max_impulse_ns")]


def by_direction(rows: list[dict]) -> dict[str, dict]:
    """Per push direction, over its recovered pushes: the largest and the median |drift| (m)."""
    out = {}
    for d in sorted({r["direction_deg"] for r in rows}):
        drifts = sorted(abs(r["drift_m"]) for r in rows if r["direction_deg"] == d and r["recovered"])
        out[f"{d:g}"] = {"recovered": len(drifts), "of": sum(r["direction_deg"] == d for r in rows),
                         "max_abs_drift_m": drifts[-1] if drifts else None,
                         "median_abs_drift_m": statistics.median(drifts) if drifts else None}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pushlab.analysis.drift", description=__doc__.split("\n\n")[0])
    p.add_argument("--map", required=True, type=Path, help="a map.json of pushlab map")
    p.add_argument("--factor", type=float, default=0.8, help="of each cell's largest recovered impulse (default 0.8)")
    p.add_argument("--steps-after", type=int, default=10)
    p.add_argument("--workers", type=int, default=every_core())
    p.add_argument("--out", type=Path, help="write the trials and the per-direction figures here (JSON)")
    a = p.parse_args(argv)
    trials = trials_of_map(json.loads(a.map.read_text()), a.factor, a.steps_after)
    with ProcessPoolExecutor(max_workers=max(1, a.workers)) as pool:
        rows = list(pool.map(run_trial, trials))
    result = {"map": str(a.map), "factor": a.factor, "steps_after": a.steps_after, "trials": rows,
              "by_direction": by_direction(rows)}
    if a.out:
        a.out.write_text(json.dumps(result, indent=1))
    for d, f in result["by_direction"].items():
        print(f"{d:>6} deg: {f['recovered']}/{f['of']} recovered, |drift| median "
              f"{f['median_abs_drift_m']}, max {f['max_abs_drift_m']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
