"""Stability boundaries: the largest recoverable push, measured by bisection and predicted by the LIPM.

For each strategy set and each of K gait phases, the exact-impulse push mode is bisected for the
largest impulse after which the robot neither falls nor stops walking; the result is reported as
the COM velocity change that push caused, measured on the plant over the push (``delta_v_mps``
of its record), next to the impulse. Next to it stand the analytic bounds of
``pushlab.control.recovery.capturability`` at the same phases (the capture point's nominal offset from the stance
sole taken from an unpushed run).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from pushlab import robot
from pushlab.analysis.options import STEPS, TOLERANCE_DV_MPS
from pushlab.config import DEFAULT_GAIT, GAITS, PUSH_LEVEL_NAMES
from pushlab.control.recovery.capturability import bounds
from pushlab.episode.fork import PrePushWalk
from pushlab.episode.runner import EarlyStop, Episode, EpisodeConfig, EpisodeResult, run_episode
from pushlab.vocabulary import PushMode, SensorProfile, Strategy, StrategySet, Support
from pushlab.world.pushes import PushSpec

FIRST_PUSH_S = 2.0  # the walk is established by then
MAX_IMPULSE_NS = 30.0
#: A trial stops once the robot walks again this many footsteps after the push (``EarlyStop``);
#: it gives the full episode's ``recovered`` (tests/integration/test_push_map.py).
STOP_STEPS = 4
#: The first bracket of a search, as fractions of the one-step bound at the push's phase (in impulse).
BRACKET = (0.3, 1.5)


@dataclass(frozen=True)
class Probe:
    """One search: a walk pushed at ``time_s`` toward ``angle_deg`` with an exact impulse."""

    gait: str
    strategies: str
    time_s: float
    angle_deg: float
    sensors: str = SensorProfile.REALISTIC
    steps: int = STEPS  # the plan's footsteps
    stop_steps: int | None = STOP_STEPS  # None: every trial runs to the end of its plan
    #: (absolute models folder, task, model id): that trained model chooses the strategy in the
    #: loop (``level_policy.cached_policy``) instead of the analytic bounds; None: the bounds
    policy: tuple[str, str, str] | None = None


def push_times(gait: str, phases: int) -> list[float]:
    """K push instants spread over one gait cycle (two steps)."""
    cycle = 2.0 * GAITS[gait].step_period
    return [round(FIRST_PUSH_S + i * cycle / phases, 3) for i in range(phases)]


def probe_config(probe: Probe, impulse: float) -> EpisodeConfig:
    """The episode of one bisection step: the probe's walk, pushed by an exact ``impulse`` (N s)."""
    return EpisodeConfig(
        gait=probe.gait,
        steps=probe.steps,
        strategies=probe.strategies,
        pushes=[PushSpec(PushMode.IMPULSE, probe.time_s, probe.angle_deg, impulse_ns=impulse)],
        sensors=probe.sensors,
    )


class WalkFork:
    """A probe's walk up to just before its push, simulated once and copied for every trial
    (``pushlab.episode.fork.PrePushWalk``): each trial is the same trajectory, bit for bit, as a
    fresh episode of ``probe_config(probe, impulse)`` (tests/integration/test_push_map.py)."""

    def __init__(self, probe: Probe):
        self.probe = probe
        policy = None
        if probe.policy is not None:
            from pushlab.analysis.level_policy import cached_policy

            policy = cached_policy(*probe.policy)
        self.walk = PrePushWalk(probe_config(probe, 1.0), push_level_policy=policy)  # the impulse is set per trial

    def episode(self, impulse: float) -> Episode:
        """A copy of the walk, its push set to ``impulse`` (N s)."""
        p = self.probe
        return self.walk.episode(PushSpec(PushMode.IMPULSE, p.time_s, p.angle_deg, impulse_ns=impulse).validate())

    def run(self, impulse: float) -> EpisodeResult:
        stop = None if self.probe.stop_steps is None else EarlyStop(self.probe.stop_steps)
        return self.episode(impulse).run(stop)


@functools.lru_cache(maxsize=2)
def walk_fork(probe: Probe) -> WalkFork:
    """The fork of ``probe`` (a search's trials run one after another in one process)."""
    return WalkFork(probe)


#: One trial of a search: ``(probe, impulse N s) -> (recovered, measured COM velocity change m/s)``.
Trial = Callable[[Probe, float], tuple[bool, float]]


def trial(probe: Probe, impulse: float) -> tuple[bool, float]:
    """(recovered, the COM velocity change the push caused along its direction, measured).

    In-process, with the built-in controller: a copy of the probe's walk forked just before the
    push (``WalkFork``), stopped as soon as the outcome is known (``EarlyStop(probe.stop_steps)``).
    Any other ``Trial`` (e.g. an episode run by a controller service over Zenoh) must give the same
    pass criterion: not fallen, and walking ``stop_steps`` whole footsteps after the push.
    """
    push = walk_fork(probe).run(impulse).summary()["pushes"][0]
    return bool(push["recovered"]), float(push["delta_v_mps"])


def largest_recoverable_impulse(probe: Probe, bracket: tuple[float, float] | None = None,
                                tolerance_dv: float = TOLERANCE_DV_MPS,
                                lo_dv: float | None = None, run_trial: Trial | None = None) -> tuple[float, float]:
    """(the largest recovered impulse, N s, and the COM velocity change it caused, m/s).

    Bisects ``bracket`` (default 0 .. ``MAX_IMPULSE_NS``) until it spans ``tolerance_dv`` of
    measured velocity change. Its ends are guesses, tried only when the search ends at one: an
    upper end that is recovered moves the bracket up (to ``MAX_IMPULSE_NS`` at most), a lower end
    that falls moves it down to 0. ``lo_dv``: the measured change of the lower end, if it was
    already found recovered. ``run_trial``: how one push is tried (default ``trial``, in-process).
    """
    run_trial = trial if run_trial is None else run_trial  # looked up per call (tests replace ``trial``)
    lo, hi = bracket or (0.0, MAX_IMPULSE_NS)
    lo, hi = max(0.0, lo), min(MAX_IMPULSE_NS, hi)
    lo_known, hi_known = lo == 0.0 or lo_dv is not None, False
    lo_dv = lo_dv or 0.0
    per_ns = 1.0 / robot.geometry().mass  # velocity change per impulse, refined by each trial
    while per_ns * (hi - lo) > tolerance_dv:
        mid = 0.5 * (lo + hi)
        ok, dv = run_trial(probe, mid)
        per_ns = dv / mid if dv > 0.0 else per_ns
        if ok:
            lo, lo_dv, lo_known = mid, dv, True
        else:
            hi, hi_known = mid, True
    if not hi_known:  # every push tried was recovered: is the upper end?
        ok, dv = run_trial(probe, hi)
        if ok:
            return (hi, dv) if hi >= MAX_IMPULSE_NS else largest_recoverable_impulse(
                probe, (hi, min(MAX_IMPULSE_NS, 2.0 * hi)), tolerance_dv, dv, run_trial)
    if not lo_known:  # every push tried fell: is the lower end recovered?
        ok, dv = run_trial(probe, lo)
        if not ok:
            return largest_recoverable_impulse(probe, (0.0, lo), tolerance_dv, run_trial=run_trial)
        lo_dv = dv
    return lo, lo_dv


def stop_steps_for(strategies: str) -> int | None:
    """The early stop of a boundary trial: none for the bare gait, which can walk ``STOP_STEPS``
    whole footsteps after a push near its edge and fall on the next (0.06 s after the fourth at
    2.0 s, 15.2 N s); the recovery sets' trials stop after ``STOP_STEPS``."""
    return None if strategies == StrategySet.NONE else STOP_STEPS


def first_bracket(step1_dv: float, mass: float, floor_dv: float) -> tuple[float, float]:
    """The guessed bracket (N s) of a search: ``BRACKET`` times the one-step bound at the phase
    (``step1_dv``, m/s, at least ``floor_dv``), as impulse."""
    guess = max(step1_dv, floor_dv) * mass
    return BRACKET[0] * guess, BRACKET[1] * guess


def nominal_walk(gait: str, sensors: str = SensorProfile.REALISTIC, steps: int = STEPS) -> dict[str, np.ndarray]:
    """The log of the unpushed walk the searches perturb (bare gait, no recovery strategy)."""
    return run_episode(EpisodeConfig(gait=gait, steps=steps, strategies=StrategySet.NONE, sensors=sensors)).log


def nominal_offsets(gait: str, times: list[float], angle_deg: float,
                    sensors: str = SensorProfile.REALISTIC, log: dict | None = None) -> dict[float, tuple[float, bool]]:
    """(capture point ahead of the stance sole along the push, double support?) at each push time
    (of ``log``, the unpushed walk, run here when not given)."""
    log = nominal_walk(gait, sensors) if log is None else log
    u = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    out = {}
    for t in times:
        i = int(np.searchsorted(log["t"], t))
        support = str(log["support"][i])
        zmp_ref = log["zmp_ref"][i]
        out[t] = (float(np.dot(log["capture_point"][i] - zmp_ref, u)), support == Support.DOUBLE)
    return out


#: The analytic bounds (the keys of ``Bounds.as_dv``), weakest first.
BANDS: tuple[str, ...] = (Strategy.ANKLE, Strategy.HIP, "step1", "step_inf")
BEYOND = "beyond"  # a push past every analytic bound


def level_impulses(gait: str, angle_deg: float = 0.0, sensors: str = SensorProfile.REALISTIC) -> dict[str, float]:
    """The impulse (N s) each ball level delivers, measured on the standing robot."""
    out = {}
    for level in PUSH_LEVEL_NAMES:
        cfg = EpisodeConfig(gait=gait, steps=0, strategies=StrategySet.NONE, pushes=[PushSpec(level, 0.5, angle_deg)],
                            sensors=sensors)
        out[level] = float(run_episode(cfg).summary()["pushes"][0]["impulse_ns"])
    return out


def band(dv: float, analytic: dict[str, float]) -> str:
    """The weakest analytic strategy whose bound covers a COM velocity change (else ``beyond``)."""
    return next((name for name in BANDS if dv <= analytic[name]), BEYOND)


def level_calibration(gait: str, per_phase: dict, mass: float, angle_deg: float = 0.0,
                      sensors: str = SensorProfile.REALISTIC) -> dict:
    """Where each ball level falls against the analytic bounds, phase by phase.

    The paper's levels are meant as: ``low`` within the ankle bound, ``medium`` needing the hip,
    ``medium-high`` a step, ``high`` more than one step or beyond recovery.
    """
    out = {}
    for level, impulse in level_impulses(gait, angle_deg, sensors).items():
        dv = impulse / mass  # derived: the LIPM's velocity change for this impulse, the bounds' own unit
        bands = {t: band(dv, entry["analytic"]) for t, entry in per_phase.items()}
        counts = {name: sum(b == name for b in bands.values()) for name in (*BANDS, BEYOND)}
        out[level] = {"impulse_ns": impulse, "dv_mps": dv, "band_per_phase": bands, "phases_per_band": counts}
    return out


def boundary(gait: str = DEFAULT_GAIT, angle_deg: float = 0.0, phases: int = 8, workers: int = 2,
             sensors: str = SensorProfile.REALISTIC) -> dict:
    mass = robot.geometry().mass
    times = push_times(gait, phases)
    from pushlab.control.controller import WalkingController  # z_c of the gait, as the controller uses it

    z_c = WalkingController(gait, steps=0).z_c
    offsets = nominal_offsets(gait, times, angle_deg, sensors)
    step_width = GAITS[gait].step_width
    analytic_at = {t: bounds(z_c, angle_deg, double_support=offsets[t][1], step_width=step_width).as_dv(offsets[t][0])
                   for t in times}
    standing = bounds(z_c, angle_deg, double_support=True, step_width=step_width).as_dv()
    probes = [Probe(gait, s, t, angle_deg, sensors, stop_steps=stop_steps_for(s)) for s in StrategySet for t in times]
    brackets = [first_bracket(analytic_at[p.time_s]["step1"], mass, 0.5 * standing["step1"]) for p in probes]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        found = list(pool.map(largest_recoverable_impulse, probes, brackets))
    per_phase: dict[str, dict] = {}
    for probe, (impulse, dv) in zip(probes, found, strict=True):
        key = f"{probe.time_s:.3f}"
        entry = per_phase.setdefault(key, {"measured": {}, "impulse_ns": {}, "analytic": None})
        entry["measured"][probe.strategies] = dv  # measured on the plant, not impulse / mass
        entry["impulse_ns"][probe.strategies] = impulse
    for t in times:
        per_phase[f"{t:.3f}"]["analytic"] = analytic_at[t]
        per_phase[f"{t:.3f}"]["capture_point_offset_m"] = offsets[t][0]
    measured = {s: min(per_phase[k]["measured"][s] for k in per_phase) for s in StrategySet}
    analytic = {name: min(per_phase[k]["analytic"][name] for k in per_phase) for name in BANDS}
    return {
        "gait": gait,
        "direction_deg": angle_deg,
        "phases": phases,
        "sensors": str(sensors),
        "mass_kg": mass,
        "analytic": analytic,
        "analytic_standing": standing,
        "measured": measured,
        "ratio_to_step1": {s: (measured[s] / analytic["step1"] if analytic["step1"] > 0 else None) for s in measured},
        "per_phase": per_phase,
        "levels": level_calibration(gait, per_phase, mass, angle_deg, sensors),
    }
