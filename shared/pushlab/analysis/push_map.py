"""The push-recovery map: the largest recovered exact-impulse push per direction and gait phase.

N push directions around the robot (every 360/N degrees; 0 = forward, from behind; 90 = to the
left) times K phases over one gait cycle (``boundary.push_times``). Each cell is a bisection of
``boundary.largest_recoverable_impulse`` (bracketed from the one-step bound at the cell, each
trial stopped as soon as its outcome is known) for the largest push after which the robot does
not fall and walks ``steps_after`` more footsteps; it is reported as the COM velocity change that
push caused (measured on the plant), its impulse, its Froude number dv / sqrt(g z_com) and the
outcomes of pushes around it (``edge_factors`` times its impulse): the edge is ragged.

Each cell is labelled by its phase (its support, left / right / double, and the fraction of that
support phase gone by) and by the push's direction relative to the stance leg: ``outward`` toward
the stance leg's side (away from the swing leg), ``inward`` toward the swing leg's side,
``forward`` / ``backward`` along the walk (a diagonal joins two). In double support the stance
leg is the one that takes the weight next (the foot that just landed).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from pushlab import robot
from pushlab.analysis.boundary import (
    BANDS,
    STEPS,
    TOLERANCE_DV_MPS,
    Probe,
    Trial,
    first_bracket,
    largest_recoverable_impulse,
    nominal_walk,
    push_times,
    trial,
)
from pushlab.analysis.level_policy import DEFAULT_POLICY_TASK, pinned
from pushlab.analysis.options import EDGE_FACTORS, STEPS_AFTER
from pushlab.config import DEFAULT_GAIT, GAITS, GRAVITY
from pushlab.control.recovery.capturability import bounds
from pushlab.vocabulary import SensorProfile, StrategySet, Support

#: A direction has a component along an axis when the angle to it is within 90 - 22.5 degrees.
_AXIS_COMPONENT = math.sin(math.radians(22.5))
#: The analytic bounds each cell carries (keys of ``Bounds.as_dv``): one step and N steps.
ANALYTIC_KEYS: tuple[str, ...] = BANDS[2:]


@dataclass(frozen=True)
class MapSettings:
    """What a map measures: the walk, the grid, the pass criterion and the search's resolution."""

    gait: str = DEFAULT_GAIT
    directions: int = 8
    phases: int = 8
    strategies: str = StrategySet.ANKLE_HIP_STEP
    sensors: str = SensorProfile.REALISTIC
    steps_after: int = STEPS_AFTER
    tolerance_dv: float = TOLERANCE_DV_MPS
    edge_factors: tuple[float, ...] = EDGE_FACTORS
    steps: int = STEPS  # the plan's footsteps (the walk continues after the pass criterion)
    #: A models folder whose ``policy_task`` model chooses the strategy in the loop (None: the
    #: analytic bounds), see ``level_policy``; the model is pinned when the settings are made.
    policy_models: str | None = None
    policy_task: str = DEFAULT_POLICY_TASK
    policy_model_id: str | None = None

    def __post_init__(self) -> None:
        if self.gait not in GAITS:
            raise ValueError(f"unknown gait {self.gait!r}; one of {sorted(GAITS)}")
        if self.directions < 1 or self.phases < 1:
            raise ValueError("a map needs at least one direction and one phase")
        if self.steps_after < 1 or not self.tolerance_dv > 0.0:
            raise ValueError("steps_after must be >= 1 and tolerance_dv > 0")
        if any(not f > 0.0 for f in self.edge_factors):
            raise ValueError("edge factors must be positive")
        if self.strategies not in StrategySet.__members__.values():
            raise ValueError(f"unknown strategy set {self.strategies!r}")
        if self.sensors not in SensorProfile.__members__.values():
            raise ValueError(f"unknown sensor profile {self.sensors!r}")
        if self.policy_models is not None and self.policy_model_id is None:
            # one model for every worker: an absolute folder and the id resolved now (or ValueError now)
            folder, _, model_id = pinned(self.policy_models, self.policy_task)
            object.__setattr__(self, "policy_models", folder)
            object.__setattr__(self, "policy_model_id", model_id)

    @property
    def policy(self) -> tuple[str, str, str] | None:
        if self.policy_models is None:
            return None
        return self.policy_models, self.policy_task, str(self.policy_model_id)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["edge_factors"] = list(self.edge_factors)
        return d


def directions(n: int) -> list[float]:
    """``n`` push directions every 360/n degrees from 0 (forward), in (-180, 180]."""
    out = []
    for i in range(n):
        a = round(i * 360.0 / n, 6)
        out.append(a - 360.0 if a > 180.0 else a)
    return out


def relative_direction(angle_deg: float, stance: str) -> str:
    """The push's direction in the stance leg's words: forward / backward, inward / outward, or a
    diagonal of two (``forward-outward``)."""
    a = math.radians(angle_deg)
    side = 1.0 if stance == Support.LEFT else -1.0  # the stance leg's side (+y is the left)
    words = []
    if math.cos(a) > _AXIS_COMPONENT:
        words.append("forward")
    elif math.cos(a) < -_AXIS_COMPONENT:
        words.append("backward")
    if side * math.sin(a) > _AXIS_COMPONENT:
        words.append("outward")
    elif side * math.sin(a) < -_AXIS_COMPONENT:
        words.append("inward")
    return "-".join(words)


@dataclass(frozen=True)
class Phase:
    """A push instant of the unpushed walk: its support, stance leg and the fraction gone by."""

    time_s: float
    support: str
    stance: str  # the stance leg; in double support the one taking the weight next
    fraction: float  # of the current support phase, 0 at its start
    cp_offset: tuple[float, float]  # capture point minus the ZMP reference (m, world x y)


def phases_of(log: dict[str, np.ndarray], times: list[float]) -> list[Phase]:
    """The support phase of each push time in ``log`` (an unpushed walk)."""
    t, support = log["t"], log["support"]
    change = np.flatnonzero(support[1:] != support[:-1]) + 1  # first row of each new support
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(t) - 1]])
    out = []
    for time_s in times:
        i = min(int(np.searchsorted(t, time_s)), len(t) - 1)
        k = int(np.searchsorted(starts, i, side="right")) - 1
        s0, s1 = starts[k], ends[k]
        stance = str(support[i])
        if stance == Support.DOUBLE:
            stance = next((str(support[j]) for j in starts[k + 1:] if support[j] != Support.DOUBLE), Support.LEFT)
        fraction = float((t[i] - t[s0]) / (t[s1] - t[s0])) if t[s1] > t[s0] else 0.0
        offset = log["capture_point"][i] - log["zmp_ref"][i]
        out.append(Phase(float(time_s), str(support[i]), stance, fraction, (float(offset[0]), float(offset[1]))))
    return out


@dataclass(frozen=True)
class CellTask:
    """One cell, as a worker gets it: the probe and the guessed bracket of its search (N s)."""

    probe: Probe
    bracket: tuple[float, float]
    tolerance_dv: float = TOLERANCE_DV_MPS
    edge_factors: tuple[float, ...] = EDGE_FACTORS
    #: The edge pushes are these factors of this impulse (N s; another map's cell, so that two
    #: maps' success rates are over the same pushes); None: of the cell's own largest recovered.
    edge_base_ns: float | None = None


def measure_cell(task: CellTask, run_trial: Trial | None = None) -> dict:
    """The cell's largest recovered push and the outcomes of the pushes around it, each push tried
    by ``run_trial`` (default ``boundary.trial``: in-process, the built-in controller)."""
    probe = task.probe
    impulse, dv = largest_recoverable_impulse(probe, task.bracket, task.tolerance_dv, run_trial=run_trial)
    try_push = trial if run_trial is None else run_trial
    own = task.edge_base_ns is None
    base = impulse if own else task.edge_base_ns
    edge = []
    for factor in task.edge_factors if base > 0.0 else ():
        ok, got = (True, dv) if own and factor == 1.0 else try_push(probe, factor * base)
        edge.append({"factor": factor, "impulse_ns": factor * base, "dv_mps": got, "recovered": ok})
    return {
        "direction_deg": probe.angle_deg,
        "phase_s": probe.time_s,
        "max_impulse_ns": impulse,
        "max_dv_mps": dv,
        "success": edge,
        "success_rate": (sum(e["recovered"] for e in edge) / len(edge)) if edge else None,
    }


@dataclass
class MapPlan:
    """The cells of a map and what labels them (the unpushed walk's phases, the analytic bounds)."""

    settings: MapSettings
    z_com_m: float
    phases: list[Phase]
    tasks: list[CellTask] = field(default_factory=list)
    labels: dict[tuple[float, float], dict] = field(default_factory=dict)  # (direction, time) -> fields


def plan_map(settings: MapSettings, edge_of: dict | None = None) -> MapPlan:
    """Every cell's task and labels (runs the unpushed walk once). ``edge_of``: another map (of
    the same grid) whose cells' largest recovered impulses the edge pushes are factors of."""
    from pushlab.control.controller import WalkingController  # z_c of the gait, as the controller uses it

    z_c = WalkingController(settings.gait, steps=0).z_c
    mass = robot.geometry().mass
    step_width = GAITS[settings.gait].step_width
    times = push_times(settings.gait, settings.phases)
    phases = phases_of(nominal_walk(settings.gait, settings.sensors, settings.steps), times)
    plan = MapPlan(settings, z_c, phases)
    base = edge_bases(edge_of, settings) if edge_of is not None else {}
    for angle in directions(settings.directions):
        u = (math.cos(math.radians(angle)), math.sin(math.radians(angle)))
        standing = bounds(z_c, angle, double_support=True, step_width=step_width).as_dv()
        for ph in phases:
            offset = ph.cp_offset[0] * u[0] + ph.cp_offset[1] * u[1]
            analytic = bounds(z_c, angle, ph.support == Support.DOUBLE, step_width).as_dv(offset)
            probe = Probe(settings.gait, settings.strategies, ph.time_s, angle, settings.sensors, settings.steps,
                          settings.steps_after, policy=settings.policy)
            bracket = first_bracket(analytic[ANALYTIC_KEYS[0]], mass, 0.5 * standing[ANALYTIC_KEYS[0]])
            plan.tasks.append(CellTask(probe, bracket, settings.tolerance_dv, settings.edge_factors,
                                       base.get((angle, ph.time_s))))
            plan.labels[(angle, ph.time_s)] = {
                "relative_direction": relative_direction(angle, ph.stance),
                "support": ph.support,
                "stance_leg": ph.stance,
                "phase_fraction": ph.fraction,
                "capture_point_offset_m": offset,
                "analytic": {k: analytic[k] for k in ANALYTIC_KEYS},
            }
    return plan


def edge_bases(other: dict, settings: MapSettings) -> dict[tuple[float, float], float]:
    """``(direction, push time) -> largest recovered impulse`` of another map's cells; ValueError
    unless it has this map's gait and every one of its cells."""
    bases = {(c["direction_deg"], c["phase_s"]): float(c["max_impulse_ns"]) for c in other.get("cells", [])}
    missing = [(a, t) for a in directions(settings.directions) for t in push_times(settings.gait, settings.phases)
               if (a, t) not in bases]
    if other.get("gait") != settings.gait or missing:
        raise ValueError(f"the edge map must be of the {settings.gait} gait and hold every cell of this one "
                         f"(missing: {missing[:4]})")
    return bases


def compare_cells(result: dict, other: dict, tolerance_dv: float = TOLERANCE_DV_MPS) -> dict:
    """Cell by cell, this map against another (ValueError unless of the same gait and sensors):
    the largest recovered push (better / worse by more than ``tolerance_dv``, or level) and the
    edge pushes' outcomes. ``same_edge_pushes`` when every cell's edge pushes had the other's
    impulses; then also the outcomes without the other map's own maxima (recovered there by
    construction), the fair count."""
    for key in ("gait", "sensors"):
        if result.get(key) != other.get(key):
            raise ValueError(f"cannot compare maps of different {key}: {result.get(key)!r} and {other.get(key)!r}")
    theirs = {(c["direction_deg"], c["phase_s"]): c for c in other["cells"]}
    cells, unmatched, better, worse = [], 0, 0, 0
    same, fair = True, [0, 0, 0]
    for c in result["cells"]:
        o = theirs.get((c["direction_deg"], c["phase_s"]))
        if o is None:
            unmatched += 1
            continue
        d = c["max_dv_mps"] - o["max_dv_mps"]
        better += d > tolerance_dv
        worse += d < -tolerance_dv
        cells.append({"direction_deg": c["direction_deg"], "phase_s": c["phase_s"], "dv_mps": c["max_dv_mps"],
                      "other_dv_mps": o["max_dv_mps"], "success_rate": c["success_rate"],
                      "other_success_rate": o["success_rate"]})
        mine = {e["factor"]: e for e in c["success"]}
        yours = {e["factor"]: e for e in o["success"]}
        same &= mine.keys() == yours.keys() and all(
            math.isclose(mine[f]["impulse_ns"], yours[f]["impulse_ns"], rel_tol=1e-9) for f in mine)
        for f in mine.keys() & yours.keys():
            if f != 1.0:
                fair[0] += bool(mine[f]["recovered"])
                fair[1] += bool(yours[f]["recovered"])
                fair[2] += 1
    same = same and bool(cells)
    rates = [(c["success_rate"], c["other_success_rate"]) for c in cells
             if c["success_rate"] is not None and c["other_success_rate"] is not None]
    return {
        "cells": cells,
        "n": len(cells),
        "unmatched": unmatched,
        "better": int(better),
        "worse": int(worse),
        "level": len(cells) - int(better) - int(worse),
        "mean_success_rate": float(np.mean([r[0] for r in rates])) if rates else None,
        "other_mean_success_rate": float(np.mean([r[1] for r in rates])) if rates else None,
        "same_edge_pushes": same,
        # recovered of the same edge pushes but the other map's own maxima: (this, other, pushes)
        "recovered_without_others_maxima": fair if same and fair[2] else None,
    }


def froude(dv_mps: float, z_com_m: float) -> float:
    """The velocity change in units of sqrt(g z_com): comparable across robot sizes."""
    return dv_mps / math.sqrt(GRAVITY * z_com_m)


def assemble(plan: MapPlan, measured: list[dict]) -> dict:
    """The map's one object (``map.json``) from the plan and the measured cells (any order)."""
    cells = []
    for m in sorted(measured, key=lambda c: (directions(plan.settings.directions).index(c["direction_deg"]),
                                             c["phase_s"])):
        cell = {"direction_deg": m["direction_deg"], **plan.labels[(m["direction_deg"], m["phase_s"])], **m}
        cell["froude"] = froude(m["max_dv_mps"], plan.z_com_m)
        cells.append(cell)
    by_dir: dict[str, list[dict]] = {}
    for c in cells:
        by_dir.setdefault(f"{c['direction_deg']:g}", []).append(c)
    by_rel: dict[str, float] = {}
    for c in cells:
        by_rel[c["relative_direction"]] = min(by_rel.get(c["relative_direction"], math.inf), c["max_dv_mps"])
    s = plan.settings
    return {
        "gait": s.gait,
        "sensors": str(s.sensors),
        "strategies": str(s.strategies),
        "strategy_policy": ("analytic bounds" if s.policy is None
                            else f"{s.policy_task} model {s.policy_model_id} in {s.policy_models}"),
        "z_com_m": plan.z_com_m,
        "settings": s.to_dict(),
        "directions_deg": directions(s.directions),
        "phases_s": [ph.time_s for ph in plan.phases],
        "cells": cells,
        "min_by_direction": {d: min(c["max_dv_mps"] for c in cs) for d, cs in by_dir.items()},
        "max_by_direction": {d: max(c["max_dv_mps"] for c in cs) for d, cs in by_dir.items()},
        "min_froude_by_direction": {d: froude(min(c["max_dv_mps"] for c in cs), plan.z_com_m)
                                    for d, cs in by_dir.items()},
        "min_by_relative_direction": by_rel,
        "analytic_by_direction": {d: {k: min(c["analytic"][k] for c in cs) for k in ANALYTIC_KEYS}
                                  for d, cs in by_dir.items()},
    }


__all__ = ["EDGE_FACTORS", "STEPS_AFTER", "CellTask", "MapPlan", "MapSettings", "Phase", "assemble", "compare_cells",
           "directions", "edge_bases", "froude", "measure_cell", "phases_of", "plan_map", "relative_direction"]
