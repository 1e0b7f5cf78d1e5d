"""The floating-base state estimator (``control/estimation``) and the boundary around the controller.

On real walks: the estimate against the plant's ground truth, with ideal and realistic sensors. On
a standing robot: the centre of pressure from the ankle F/T sensors. On their own: the contact
detector's hysteresis and dwell, and the attitude filter learning a gyro bias. And the controller
cannot import or receive ground truth.
"""

from __future__ import annotations

import ast
import math
import tomllib
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from pushlab import robot
from pushlab.config import GRAVITY, PHYSICS_HZ
from pushlab.control.controller import WalkingController
from pushlab.control.estimation.attitude import AttitudeFilter
from pushlab.control.estimation.contact import BREAK_N, DWELL_S, MAKE_N, ContactDetector
from pushlab.control.estimation.estimator import StateEstimator
from pushlab.episode.config import EpisodeConfig
from pushlab.episode.runner import Episode
from pushlab.state import SensorReadings
from pushlab.vocabulary import SensorProfile
from pushlab.world.truth import GroundTruth

ROOT = Path(__file__).resolve().parents[3]
CORE = ROOT / "shared"
WALK_STEPS = 10
GROUND_TRUTH_FIELDS = ("com", "com_vel", "base_pos", "base_quat", "base_linvel", "base_angvel", "foot_pos",
                       "foot_cop", "zmp", "foot_force")
FORBIDDEN = ("pushlab.world", "pushlab.episode", "pushlab.analysis")


def _quat_angle(a, b) -> float:
    return 2.0 * math.acos(min(1.0, abs(float(np.dot(a, b)))))


def _rms(errors: list[float]) -> float:
    return math.sqrt(sum(e * e for e in errors) / len(errors))


class Walks:
    """A normal 10-step walk per sensor profile, run once: the estimate against the truth each tick."""

    def __init__(self):
        self._done: dict[SensorProfile, dict] = {}

    def __getitem__(self, sensors: SensorProfile) -> dict:
        if sensors not in self._done:
            self._done[sensors] = self._walk(sensors)
        return self._done[sensors]

    @staticmethod
    def _walk(sensors: SensorProfile) -> dict:
        ep = Episode(EpisodeConfig(gait="normal", steps=WALK_STEPS, seed=0, sensors=sensors))
        com_vel, orientation, com = [], [], []
        while not ep.finished:
            truth = ep.plant.truth  # the state whose readings the controller is about to estimate
            ep.tick()
            est = ep.controller._state
            com_vel.append(float(np.linalg.norm(est.com_vel - np.asarray(truth.com_vel))))
            orientation.append(_quat_angle(est.base_quat, truth.base_quat))
            com.append(float(np.linalg.norm(est.com - np.asarray(truth.com))))
        return {"com_vel": _rms(com_vel), "orientation": _rms(orientation), "com": _rms(com),
                "summary": ep.plant.summary(), "fell": ep.fell}


@pytest.fixture(scope="module")
def walks() -> Walks:
    return Walks()


# -- the estimate on real walks ------------------------------------------------------------------
def test_with_ideal_sensors_the_estimate_follows_the_truth_closely(walks):
    w = walks[SensorProfile.IDEAL]
    assert not w["fell"] and w["summary"]["steps_completed"] == WALK_STEPS
    assert w["com_vel"] < 0.01  # m/s
    assert w["orientation"] < 0.005  # rad
    assert w["com"] < 0.005  # m


def test_with_realistic_sensors_the_estimate_meets_the_issues_bounds(walks):
    w = walks[SensorProfile.REALISTIC]
    assert not w["fell"] and w["summary"]["steps_completed"] == WALK_STEPS
    assert w["com_vel"] <= 0.03  # m/s
    assert w["orientation"] <= 0.01  # rad


@pytest.mark.parametrize("sensors", list(SensorProfile))
def test_the_summary_scores_the_estimate_the_controller_worked_on(walks, sensors):
    w = walks[sensors]
    score = w["summary"]["estimation"]
    assert w["summary"]["sensors"] == sensors
    assert score["com_vel_rms_mps"] == pytest.approx(w["com_vel"], rel=1e-9)
    assert score["orientation_rms_rad"] == pytest.approx(w["orientation"], rel=1e-6)
    assert score["com_pos_rms_m"] == pytest.approx(w["com"], rel=1e-9)
    assert score["tilt_rms_rad"] <= score["orientation_rms_rad"] + 1e-12  # tilt is part of the orientation


# -- the ankle force/torque sensors --------------------------------------------------------------
def test_the_ft_centre_of_pressure_of_a_loaded_sole_is_the_true_one_while_standing(standing_world):
    world, readings, hold = standing_world(200, sensors=SensorProfile.IDEAL)
    estimator = StateEstimator(world.dt)
    estimator.update(readings)
    errors, cop_x = [], []
    for _ in range(300):  # 1.5 s: the held robot rocks, its centre of pressure travels along the soles
        est = estimator.update(world.step(hold))
        truth = world.truth()
        for i in range(len(robot.LEGS)):
            assert est.foot_cop[i] is not None and truth.foot_cop[i] is not None  # both soles loaded
            est_rel = np.asarray(est.foot_cop[i]) - est.foot_pos[i][:2]  # from the sole centre
            true_rel = np.asarray(truth.foot_cop[i]) - truth.foot_pos[i][:2]
            errors.append(float(np.linalg.norm(est_rel - true_rel)))
            cop_x.append(float(true_rel[0]))
    assert max(cop_x) - min(cop_x) > 0.03
    assert max(errors) < 0.005


# -- pure units ----------------------------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.001, 0.005, 0.010])
def test_contact_makes_and_breaks_with_hysteresis_and_dwell(dt):
    dwell = round(DWELL_S / dt)  # ticks a crossing must last
    between, low, high = 0.5 * (MAKE_N + BREAK_N), BREAK_N - 1.0, MAKE_N + 1.0
    c = ContactDetector(dt)
    assert c.in_contact  # a walk starts standing
    assert c.update(between)  # above the break threshold: stays in contact
    for _ in range(dwell - 1):
        assert c.update(low)  # below it, but not for long enough
    assert c.update(between)  # the dwell starts again
    for _ in range(dwell - 1):
        assert c.update(low)
    assert not c.update(low)  # DWELL_S below BREAK_N: contact breaks
    assert not c.update(between)  # under MAKE_N it stays broken (hysteresis)
    for _ in range(dwell - 1):
        assert not c.update(high)
    assert not c.update(between)
    for _ in range(dwell - 1):
        assert not c.update(high)
    assert c.update(high)  # DWELL_S above MAKE_N: contact made


def test_the_attitude_filter_learns_a_constant_gyro_bias_on_roll():
    bias = 0.005  # rad/s on the roll axis, the robot at rest and upright
    f = AttitudeFilter([1.0, 0.0, 0.0, 0.0], 1.0 / PHYSICS_HZ)
    gyro, accel = [bias, 0.0, 0.0], [0.0, 0.0, GRAVITY]
    peak = 0.0
    for _ in range(150 * PHYSICS_HZ):  # 150 s: the bias loop's time constant is 1 / (TILT_GAIN / 2) = 40 s
        f.update(gyro, accel)
        peak = max(peak, _quat_angle(f.quat, [1.0, 0.0, 0.0, 0.0]))
    assert f.bias[0] == pytest.approx(bias, rel=0.1)
    assert f.bias[1:] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert peak > 0.02  # the bias tilted the estimate first ...
    assert _quat_angle(f.quat, [1.0, 0.0, 0.0, 0.0]) < 0.005  # ... then the learnt bias brought it back


# -- the controller sees sensor readings only ----------------------------------------------------
def _truth() -> GroundTruth:
    n = robot.NUM_JOINTS
    return GroundTruth(seq=0, t=0.0, q=[0.0] * n, qd=[0.0] * n, base_pos=[0.0, 0.0, 0.6],
                       base_quat=[1.0, 0.0, 0.0, 0.0], base_linvel=[0.0] * 3, base_angvel=[0.0] * 3,
                       com=[0.0, 0.0, 0.55], com_vel=[0.0] * 3, foot_force=[150.0, 150.0],
                       foot_pos=[[0.0, 0.09, 0.0], [0.0, -0.09, 0.0]], foot_yaw=[0.0, 0.0], zmp=[0.0, 0.0],
                       foot_cop=[[0.0, 0.09], [0.0, -0.09]])


def test_the_controller_refuses_ground_truth():
    controller = WalkingController("normal", steps=2)
    with pytest.raises(TypeError, match="SensorReadings"):
        controller.step(_truth())
    with pytest.raises(TypeError):
        controller.step(_truth().to_dict())


def test_sensor_readings_carry_no_ground_truth_field():
    names = {f.name for f in fields(SensorReadings)}
    assert names.isdisjoint(GROUND_TRUTH_FIELDS)
    assert names & {f.name for f in fields(GroundTruth)} == {"seq", "t", "q", "qd"}  # stamps and encoders


def _module_path(name: str) -> Path | None:
    base = CORE.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _module_name(path: Path) -> str:
    parts = path.relative_to(CORE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The pushlab modules a core module imports (absolute or relative, any form)."""
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            out.add(base)
            out.update(f"{base}.{alias.name}" for alias in node.names if _module_path(f"{base}.{alias.name}"))
    return {m for m in out if m == "pushlab" or m.startswith("pushlab.")}


def test_no_controller_module_imports_the_plant_the_episode_or_the_analysis():
    start = [*sorted((CORE / "pushlab" / "control").rglob("*.py")), CORE / "pushlab" / "state.py"]
    assert len(start) > 20
    seen: dict[str, str] = {_module_name(p): "" for p in start}  # module -> the module that imports it
    todo = list(start)
    while todo:  # the closure: modules the controller imports, directly or not
        path = todo.pop()
        for name in _imports(path):
            assert not name.startswith(FORBIDDEN), f"{_module_name(path)} imports {name}"
            target = _module_path(name)
            if target is not None and name not in seen:
                seen[name] = _module_name(path)
                todo.append(target)
    assert "pushlab.control.estimation.estimator" in seen and "pushlab.robot" in seen


def test_the_import_linter_contract_says_the_same():
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    boundary = [c for c in contracts if c["type"] == "forbidden" and "pushlab.control" in c["source_modules"]
                and set(FORBIDDEN) <= set(c["forbidden_modules"])]
    assert boundary, "no import-linter contract keeps pushlab.control away from the plant and the evaluation"
    assert "pushlab.state" in boundary[0]["source_modules"]


def test_the_attitude_filters_tick_update_is_its_sample_updates_summed_in_order():
    rng = np.random.default_rng(5)
    a, b = AttitudeFilter(np.array([1.0, 0.0, 0.0, 0.0]), 1e-3), AttitudeFilter(np.array([1.0, 0.0, 0.0, 0.0]), 1e-3)
    for _ in range(50):
        gyro = rng.normal(0.0, 0.2, (5, 3)).tolist()
        accel = (np.array([0.0, 0.0, GRAVITY]) + rng.normal(0.0, 0.5, (5, 3))).tolist()
        total = np.zeros(3)
        for g, f in zip(gyro, accel, strict=True):
            total += a.update(g, f)
        assert b.update_all(gyro, accel) == total.tolist()
        assert np.array_equal(a.quat, b.quat) and np.array_equal(a.bias, b.bias) and a.omega_xyz == b.omega_xyz
