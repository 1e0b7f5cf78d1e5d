"""The robot's sensors on the plant (``pushlab.world.sensors``), on a real MuJoCo model.

The reference for the timing checks is an ideal world at 1 kHz: one control tick per physics
step, so its readings are the exact sensor values after every physics step. A world at a slower
control rate under the same zero-order-held commands runs bit-identical physics (asserted), so
its readings can be compared with the exact value of any earlier physics step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushlab import robot
from pushlab.config import PHYSICS_HZ
from pushlab.state import JointCommand, SensorReadings
from pushlab.vocabulary import SensorProfile
from pushlab.world.sensors import NOISE_BLOCK_TICKS, NOISE_STREAM, PROFILES, velocity_filter_matrix

IDEAL, REALISTIC = SensorProfile.IDEAL, SensorProfile.REALISTIC
FIG = PROFILES[REALISTIC]
ENCODER_QUANTUM = 2.0 * math.pi / 2**17  # a 17-bit absolute encoder
KNEE = [robot.joint_index(f"{leg}_knee") for leg in robot.LEGS]
HIP_PITCH = [robot.joint_index(f"{leg}_hip_pitch") for leg in robot.LEGS]
ANKLE_PITCH = [robot.joint_index(f"{leg}_ankle_pitch") for leg in robot.LEGS]
SQUAT_RAD, SQUAT_HZ = 0.15, 1.5  # knee amplitude and rate: joints up to ~2 rad/s
NOD_RAD, NOD_HZ = 0.08, 2.5  # hip pitch on top: the trunk pitches (within 0.14 rad) for the gyro
COMMAND_DT = 0.01  # the commands change at 100 Hz whatever the control rate (held in between)
SKIP_STEPS = 10  # the first physics steps, whose delayed readings are still the reset state
MAX_SHIFT = 4


def _squat(hold: JointCommand, t: float) -> JointCommand:
    """The hold command with knees, hips and ankles bending together (a slow squat) and the trunk
    nodding, qd_des = 0."""
    q = np.array(hold.q_des)
    a = SQUAT_RAD * math.sin(2.0 * math.pi * SQUAT_HZ * t)
    q[KNEE] += a
    q[HIP_PITCH] += NOD_RAD * math.sin(2.0 * math.pi * NOD_HZ * t) - 0.5 * a
    q[ANKLE_PITCH] -= 0.5 * a
    return JointCommand(0, q_des=q.tolist(), qd_des=hold.qd_des, kp=hold.kp, kd=hold.kd, tau_ff=hold.tau_ff)


class Runs:
    """Standing worlds under the hold or the squat, each run once per module."""

    def __init__(self, standing_world):
        self.standing_world = standing_world
        self._cache: dict[tuple, tuple[list[SensorReadings], list]] = {}

    def run(self, control_hz: int, sensors: SensorProfile, seconds: float, squat: bool):
        """(readings after each tick, ground truth after each tick)."""
        key = (control_hz, sensors, seconds, squat)
        if key not in self._cache:
            world, _, hold = self.standing_world(control_hz, sensors=sensors)
            readings, truths = [], []
            for k in range(round(seconds * control_hz)):
                t = math.floor(k / control_hz / COMMAND_DT + 1e-9) * COMMAND_DT
                readings.append(world.step(_squat(hold, t) if squat else hold))
                truths.append(world.truth())
            assert not world.fallen
            self._cache[key] = readings, truths
        return self._cache[key]

    def reference(self, seconds: float, squat: bool):
        """The exact value of every sensor after each physics step (ideal world at 1 kHz)."""
        return self.run(PHYSICS_HZ, IDEAL, seconds, squat)


@pytest.fixture(scope="module")
def runs(standing_world) -> Runs:
    return Runs(standing_world)


def _samples(readings: list[SensorReadings], name: str) -> np.ndarray:
    """An IMU channel as one stream of samples, oldest first."""
    return np.concatenate([np.asarray(getattr(r, name)) for r in readings])


def _latest(readings: list[SensorReadings], name: str) -> np.ndarray:
    return np.array([np.ravel(getattr(r, name)) for r in readings])


def _shift_rms(runs: Runs, control_hz: int, channel: str, seconds: float = 1.0) -> list[float]:
    """RMS difference (over components and time) between a realistic channel and the exact value
    ``d`` physics steps earlier, for d = 0 .. MAX_SHIFT."""
    n = PHYSICS_HZ // control_hz
    ref_read, ref_truth = runs.reference(seconds, squat=True)
    read, truth = runs.run(control_hz, REALISTIC, seconds, True)
    assert [t.q for t in truth] == [ref_truth[n * k + n - 1].q for k in range(len(truth))]  # the same physics
    if channel in ("accel", "gyro"):
        ref, got = _samples(ref_read, channel), _samples(read, channel)
        now = np.arange(len(got))  # sample j is the state after physics step j + 1: reference row j
    else:
        ref, got = _latest(ref_read, channel), _latest(read, channel)
        now = n * np.arange(len(got)) + n - 1  # tick k's reading is after physics step n (k + 1)
    keep = now >= SKIP_STEPS
    return [float(np.sqrt(np.mean((got[keep] - ref[now[keep] - d]) ** 2))) for d in range(MAX_SHIFT + 1)]


def test_ideal_readings_are_the_exact_values_with_no_latency(standing_world):
    world, readings, hold = standing_world(200, sensors=IDEAL)
    m = world.model
    names = (robot.ACCEL_SENSOR, robot.GYRO_SENSOR, *robot.ANKLE_FORCE_SENSORS.values(),
             *robot.ANKLE_TORQUE_SENSORS.values())
    adr = {name: int(m.sensor_adr[m.sensor(name).id]) for name in names}

    def mujoco_sensor(name: str) -> list[float]:
        return world.data.sensordata[adr[name] : adr[name] + 3].tolist()

    for k in range(40):
        readings = world.step(_squat(hold, COMMAND_DT * k))
        truth = world.truth()
        assert readings.q == truth.q and readings.qd == truth.qd
        assert readings.gyro[-1] == mujoco_sensor(robot.GYRO_SENSOR)
        assert readings.accel[-1] == mujoco_sensor(robot.ACCEL_SENSOR)
        assert readings.ankle_force == [mujoco_sensor(robot.ANKLE_FORCE_SENSORS[leg]) for leg in robot.LEGS]
        assert readings.ankle_torque == [mujoco_sensor(robot.ANKLE_TORQUE_SENSORS[leg]) for leg in robot.LEGS]


@pytest.mark.parametrize("control_hz", [200, 100])
def test_ideal_imu_samples_are_every_physics_step_in_order(runs, control_hz):
    ref, _ = runs.reference(1.0, squat=True)
    read, _ = runs.run(control_hz, IDEAL, 1.0, True)
    assert np.array_equal(_samples(read, "gyro"), _samples(ref, "gyro"))
    assert np.array_equal(_samples(read, "accel"), _samples(ref, "accel"))


@pytest.mark.parametrize("control_hz", [200, 100])
def test_a_tick_carries_physics_hz_over_control_hz_imu_samples(standing_world, control_hz):
    world, first, hold = standing_world(control_hz)
    n = PHYSICS_HZ // control_hz
    for readings in (first, world.step(hold), world.step(hold)):
        assert len(readings.accel) == len(readings.gyro) == n
        assert all(len(s) == 3 for s in (*readings.accel, *readings.gyro))
        assert len(readings.q) == len(readings.qd) == robot.NUM_JOINTS
        assert np.shape(readings.ankle_force) == np.shape(readings.ankle_torque) == (2, 3)


def test_realistic_encoders_read_multiples_of_the_17_bit_quantum(runs):
    assert FIG.encoder_bits == 17
    read, truth = runs.run(200, REALISTIC, 1.0, True)
    q = np.array([r.q for r in read])
    quanta = q / ENCODER_QUANTUM
    assert np.max(np.abs(quanta - np.round(quanta))) < 1e-6
    assert len(np.unique(q[:, KNEE[0]])) > 100  # the knee moves through many quanta
    assert np.max(np.abs(q - [t.q for t in truth])) < 0.01  # and the reading is the joint's


@pytest.mark.parametrize(("channel", "noise", "bias", "walk"), [
    ("gyro", 2.6e-3, FIG.gyro_bias, FIG.gyro_bias_walk),
    ("accel", 0.029, FIG.accel_bias, FIG.accel_bias_walk),
])
def test_standing_imu_noise_and_bias_follow_the_datasheet_figures(runs, channel, noise, bias, walk):
    seconds = 2.0
    ref, _ = runs.reference(seconds, squat=False)
    read, _ = runs.run(200, REALISTIC, seconds, False)
    got, exact = _samples(read, channel), _samples(ref, channel)
    err = got[SKIP_STEPS:] - exact[SKIP_STEPS - FIG.imu_delay : len(exact) - FIG.imu_delay]
    n = len(err)
    assert n == seconds * PHYSICS_HZ - SKIP_STEPS
    assert np.std(err, axis=0) == pytest.approx([noise] * 3, rel=0.2)  # white noise per 1 kHz sample
    # the mean error is the episode's bias (sigma ``bias``), plus its random walk and the noise's mean
    sigma_mean = math.sqrt(bias**2 + walk**2 * seconds + noise**2 / n)
    assert np.all(np.abs(np.mean(err, axis=0)) < 4.0 * sigma_mean)


CHANNEL_DELAY = {"q": FIG.encoder_delay, "gyro": FIG.imu_delay, "accel": FIG.imu_delay,
                 "ankle_force": FIG.ft_delay, "ankle_torque": FIG.ft_delay}


@pytest.mark.parametrize(("control_hz", "channel"), [
    *[(PHYSICS_HZ, c) for c in CHANNEL_DELAY],
    *[(hz, c) for hz in (200, 100) for c in CHANNEL_DELAY],
])
def test_each_realistic_channel_lags_by_its_documented_delay(runs, control_hz, channel):
    rms = _shift_rms(runs, control_hz, channel)
    delay = CHANNEL_DELAY[channel]
    assert int(np.argmin(rms)) == delay, rms
    if channel == "q":
        assert rms[delay] <= ENCODER_QUANTUM / 2.0  # the reading is the exact value, rounded
    else:  # the exact value `delay` steps earlier, up to the noise: clearly closer than any other
        assert rms[delay] < 0.8 * min(r for d, r in enumerate(rms) if d != delay), rms


def test_the_same_seed_gives_the_same_readings_and_another_seed_another_draw(standing_world):
    def readings(seed: int) -> list[dict]:
        world, first, hold = standing_world(200, seed=seed)
        return [first.to_dict()] + [world.step(hold).to_dict() for _ in range(20)]

    a, b, c = readings(7), readings(7), readings(8)
    assert a == b
    for name in ("accel", "gyro", "ankle_force", "ankle_torque"):  # the noisy channels
        assert a[-1][name] != c[-1][name], name


@pytest.mark.parametrize("n", [1, 5, 10])
def test_the_velocity_filter_matrix_is_the_drives_recursion_unrolled(n):
    gain, rate_hz = 0.145, float(PHYSICS_HZ)
    rng = np.random.default_rng(7)
    v0, q = rng.normal(0.0, 1.0, 3), np.cumsum(rng.normal(0.0, 1e-3, (n + 1, 3)), axis=0) + 0.8
    v, expected = v0.copy(), []
    for k in range(1, n + 1):
        v = v + gain * (rate_hz * (q[k] - q[k - 1]) - v)
        expected.append(v)
    got = velocity_filter_matrix(n, gain, rate_hz) @ np.vstack([v0, q])
    assert np.allclose(got, expected, rtol=0.0, atol=1e-12)


def test_noise_drawn_in_blocks_is_the_tick_by_tick_draw():
    """The sensors draw ``NOISE_BLOCK_TICKS`` ticks of noise at once: a ``Generator`` gives the
    same numbers as the draws one tick at a time."""
    a, b = np.random.default_rng([3, NOISE_STREAM]), np.random.default_rng([3, NOISE_STREAM])
    ticks = np.concatenate([a.standard_normal((5, 24)) for _ in range(NOISE_BLOCK_TICKS)])
    assert np.array_equal(b.standard_normal((NOISE_BLOCK_TICKS * 5, 24)), ticks)
