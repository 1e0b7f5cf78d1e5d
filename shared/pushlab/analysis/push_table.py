"""The ball-push tables of the README: recovered pushes per level, gait and direction.

``python -m pushlab.analysis.push_table [--sensors realistic] [--workers 2] [--json]`` runs each
level (low, medium, medium-high by default) at 8 phases of a gait cycle (2.0-3.4 s) of 12-step
walks, for each gait and push direction, with the full strategy set, and counts the pushes after
which the robot did not fall and finished its walk. The delivered angle of every push is kept,
so the table says where the pushes really acted.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from pushlab.analysis.boundary import STEPS, push_times
from pushlab.config import GAIT_NAMES, every_core
from pushlab.episode.runner import EpisodeConfig, run_episode
from pushlab.vocabulary import PushLevel, SensorProfile, StrategySet
from pushlab.world.pushes import PushSpec

LEVELS: tuple[str, ...] = (PushLevel.LOW, PushLevel.MEDIUM, PushLevel.MEDIUM_HIGH)
ANGLES_DEG: tuple[float, ...] = (0.0, 30.0, -30.0)


@dataclass(frozen=True)
class Cell:
    gait: str
    angle_deg: float
    level: str
    time_s: float
    sensors: str
    strategies: str = StrategySet.ANKLE_HIP_STEP


def run_cell(c: Cell) -> dict:
    cfg = EpisodeConfig(gait=c.gait, steps=STEPS, strategies=c.strategies, sensors=c.sensors,
                        pushes=[PushSpec(c.level, c.time_s, c.angle_deg)])
    push = run_episode(cfg).summary()["pushes"][0]
    return {"gait": c.gait, "angle_deg": c.angle_deg, "level": c.level, "time_s": c.time_s,
            "recovered": push["recovered"], "delivered_angle_deg": push["delivered_angle_deg"],
            "impulse_ns": push["impulse_ns"], "delta_v_mps": push["delta_v_mps"]}


def table(sensors: str, gaits=GAIT_NAMES, angles=ANGLES_DEG, levels=LEVELS, strategies=StrategySet.ANKLE_HIP_STEP,
          workers: int = 2) -> list[dict]:
    cells = [Cell(g, a, lv, t, sensors, strategies) for g in gaits for a in angles for lv in levels
             for t in push_times(g, 8)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(run_cell, cells, chunksize=4))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pushlab.analysis.push_table", description=__doc__.split("\n\n")[0])
    p.add_argument("--sensors", choices=[str(s) for s in SensorProfile], default=SensorProfile.REALISTIC)
    p.add_argument("--strategies", choices=[str(s) for s in StrategySet], default=StrategySet.ANKLE_HIP_STEP)
    p.add_argument("--gaits", nargs="+", default=list(GAIT_NAMES), choices=list(GAIT_NAMES))
    p.add_argument("--angles", nargs="+", type=float, default=list(ANGLES_DEG))
    p.add_argument("--levels", nargs="+", default=list(LEVELS), choices=[str(lv) for lv in PushLevel])
    p.add_argument("--workers", type=int, default=every_core(),
                   help=f"local processes (default: every core, {every_core()} here)")
    p.add_argument("--json", action="store_true", help="print every cell as JSON")
    a = p.parse_args(argv)
    rows = table(a.sensors, a.gaits, a.angles, a.levels, a.strategies, a.workers)
    if a.json:
        print(json.dumps(rows))
        return 0
    print(f"recovered of {len(a.levels) * 8} ({'+'.join(a.levels)} at 8 phases), sensors {a.sensors}")
    print("angle  " + "  ".join(f"{g:>8s}" for g in a.gaits) + "  delivered angle (min..max)")
    for ang in a.angles:
        cells = [r for r in rows if r["angle_deg"] == ang]
        counts = [sum(r["recovered"] for r in cells if r["gait"] == g) for g in a.gaits]
        da = [r["delivered_angle_deg"] for r in cells]
        print(f"{ang:+5.0f}  " + "  ".join(f"{n:8d}" for n in counts) + f"  {min(da):+.1f}..{max(da):+.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
