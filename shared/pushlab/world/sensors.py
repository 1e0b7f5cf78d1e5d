"""The robot's sensors on the plant: joint encoders, the pelvis IMU and the ankle force/torque
sensors, with the noise, bias, quantisation and latency of the parts they model.

Every channel is sampled at the physics rate (1 kHz, the IMU's output rate). ``capture`` stores
the exact values after each physics step; ``end_tick`` turns a control period's samples into
readings (noise, bias random walk, quantisation, the drives' velocity filter) and ``readings``
gives the controller what has arrived by now: each channel ``delay`` samples old. The noise is
drawn from ``seed`` alone, so an episode is reproducible and another seed is another draw.

Figures of the ``realistic`` profile (``../shared/control-notes.md`` has the sources):

- gyro, Bosch BMI088: 0.014 deg/s/sqrt(Hz) over a 116 Hz noise bandwidth gives 2.6e-3 rad/s per
  sample; a constant bias of sigma 1e-4 rad/s: what the power-on standstill calibration leaves of
  the part's +-1 deg/s turn-on offset (2 s at 1 kHz average the noise to 5.8e-5 rad/s; rounded up
  for temperature drift), and a random walk of 1e-6 rad/s/sqrt(s); 2 ms latency;
- accelerometer, BMI088: 160-190 ug/sqrt(Hz) over 280 Hz gives 0.029 m/s^2 per sample; bias
  sigma 0.02 m/s^2, random walk 1e-4 m/s^2/sqrt(s); 2 ms latency;
- joint encoders, 17-bit absolute (RLS AksIM-2 class): rounded to 2 pi / 2^17 = 4.8e-5 rad; the
  drives differentiate them and low-pass the velocity at 25 Hz (as Valkyrie's estimator does);
  1 ms latency;
- ankle 6-axis force/torque, ATI Mini58 SI-1400-60 class (a Mini45 saturates at our 30 N m):
  0.6 N (x, y), 1 N (z), 0.015 N m per sample, zeroed at start (no offset); 2 ms latency.

Hot path: ``capture_step`` after every physics step (slices of MuJoCo's arrays, the views taken
once per ``MjData``), ``end_tick`` and ``readings`` once per control tick. The
noise is drawn ``NOISE_BLOCK_TICKS`` ticks at a time (the same draws as tick by tick: a
``Generator`` fills an array element by element), the bias random walk summed over the block
once, and the drives' velocity filter is one product with a constant matrix per tick
(``velocity_filter_matrix``); both sum in another order than a sample-by-sample recursion, so
their last bits differ from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from pushlab import robot
from pushlab.config import PHYSICS_HZ
from pushlab.state import SensorReadings
from pushlab.vocabulary import SensorProfile

#: The independent stream of the sensor noise inside an episode's seed (the ball has its own).
NOISE_STREAM = 0x5E45
#: Control ticks of noise drawn at once (the draws do not depend on it).
NOISE_BLOCK_TICKS = 256


@dataclass(frozen=True)
class SensorFigures:
    """One profile's figures, per 1 kHz sample (SI units; zero means exact)."""

    gyro_noise: float  # rad/s
    gyro_bias: float  # rad/s, sigma of the per-episode constant bias
    gyro_bias_walk: float  # rad/s/sqrt(s)
    accel_noise: float  # m/s^2
    accel_bias: float  # m/s^2
    accel_bias_walk: float  # m/s^2/sqrt(s)
    encoder_bits: int  # 0 = exact angles
    velocity_cutoff_hz: float  # the drives' low-pass on differentiated encoders; 0 = exact velocity
    force_noise: tuple[float, float, float]  # N, foot frame x, y, z
    torque_noise: float  # N m
    imu_delay: int  # samples (ms at 1 kHz)
    encoder_delay: int
    ft_delay: int


PROFILES: dict[SensorProfile, SensorFigures] = {
    SensorProfile.IDEAL: SensorFigures(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, (0.0, 0.0, 0.0), 0.0, 0, 0, 0),
    SensorProfile.REALISTIC: SensorFigures(
        gyro_noise=2.6e-3, gyro_bias=1e-4, gyro_bias_walk=1e-6,
        accel_noise=0.029, accel_bias=0.02, accel_bias_walk=1e-4,
        encoder_bits=17, velocity_cutoff_hz=25.0,
        force_noise=(0.6, 0.6, 1.0), torque_noise=0.015,
        imu_delay=2, encoder_delay=1, ft_delay=2,
    ),
}

# columns of one raw sample row: accel 3, gyro 3, (force 3, torque 3) left then right, q 12, qd 12
_ACC, _GYR, _FT = slice(0, 3), slice(3, 6), slice(6, 18)
_Q, _QD = slice(18, 18 + robot.NUM_JOINTS), slice(18 + robot.NUM_JOINTS, 18 + 2 * robot.NUM_JOINTS)
_WIDTH = 18 + 2 * robot.NUM_JOINTS


def velocity_filter_matrix(n: int, gain: float, rate_hz: float) -> np.ndarray:
    """``G`` (n, n + 2) with ``G @ [v0; q0; q1 .. qn]`` the drives' filtered velocity after each of
    ``n`` encoder samples: the recursion ``v_k = v_(k-1) + gain (rate_hz (q_k - q_(k-1)) - v_(k-1))``
    from the filter state ``v0`` and the previous sample ``q0``, unrolled."""
    keep = 1.0 - gain
    g = np.zeros((n, n + 2))
    for k in range(1, n + 1):
        g[k - 1, 0] = keep**k
        for j in range(1, k + 1):  # rate_j = rate_hz (q_j - q_(j-1)) enters v_k with gain keep^(k-j)
            w = gain * keep ** (k - j) * rate_hz
            g[k - 1, 1 + j] += w
            g[k - 1, j] -= w
    return g


def index_span(idx) -> slice | np.ndarray:
    """``slice(a, b)`` when the indices are ``a, a + 1, ..., b - 1`` (indexing by it gives a view
    and writes through it cost no scatter), else the indices themselves."""
    idx = np.asarray(idx, dtype=int).ravel()
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


class SensorSuite:
    """The sensors of one world: raw samples in, delayed noisy readings out."""

    def __init__(self, model: mujoco.MjModel, samples_per_tick: int, profile: SensorProfile):
        self.profile = SensorProfile(profile)
        self.fig = PROFILES[self.profile]
        self.n = samples_per_tick
        sensor = {name: int(model.sensor_adr[model.sensor(name).id]) for name in (
            robot.ACCEL_SENSOR, robot.GYRO_SENSOR, *robot.ANKLE_FORCE_SENSORS.values(),
            *robot.ANKLE_TORQUE_SENSORS.values())}
        left, right = robot.LEGS
        self._sensor_idx = np.concatenate([np.arange(sensor[name], sensor[name] + 3) for name in (
            robot.ACCEL_SENSOR, robot.GYRO_SENSOR,
            robot.ANKLE_FORCE_SENSORS[left], robot.ANKLE_TORQUE_SENSORS[left],
            robot.ANKLE_FORCE_SENSORS[right], robot.ANKLE_TORQUE_SENSORS[right])])
        self.qadr = np.array([model.joint(n).qposadr[0] for n in robot.JOINT_NAMES])
        self.vadr = np.array([model.joint(n).dofadr[0] for n in robot.JOINT_NAMES])
        self._sensors, self._q, self._v = index_span(self._sensor_idx), index_span(self.qadr), index_span(self.vadr)
        fig = self.fig
        self._keep = max(fig.imu_delay + self.n, fig.encoder_delay + 1, fig.ft_delay + 1)
        self._raw = np.zeros((self.n, _WIDTH))
        self._i = 0
        self._rng = np.random.default_rng()
        self._history = np.zeros((self._keep, _WIDTH))
        self._lp_gain = 1.0 - math.exp(-2.0 * math.pi * fig.velocity_cutoff_hz / PHYSICS_HZ)
        walk = np.repeat([fig.accel_bias_walk, fig.gyro_bias_walk], 3) / math.sqrt(PHYSICS_HZ)
        white = np.repeat([fig.accel_noise, fig.gyro_noise], 3)
        ft = np.concatenate([fig.force_noise, [fig.torque_noise] * 3, fig.force_noise, [fig.torque_noise] * 3])
        self._sigma = np.concatenate([walk, white, ft])
        self._quantum = 2.0 * math.pi / 2**fig.encoder_bits if fig.encoder_bits else 0.0
        self._noisy = self.profile != SensorProfile.IDEAL
        self._filter = velocity_filter_matrix(self.n, self._lp_gain, PHYSICS_HZ) if fig.velocity_cutoff_hz else None
        self._filter_in = np.zeros((self.n + 2, robot.NUM_JOINTS))  # [v0; q0; this tick's encoder samples]
        self._noise = np.zeros((0, 18))  # drawn ahead: rows of what is added to columns 0:18
        self._noise_i = 0
        self._views: tuple | None = None  # (data, its sensor, qpos and qvel views), see _sources

    def __getstate__(self) -> dict:
        """A copy (a forked walk's ``deepcopy``) takes its own views of its own ``MjData``: views kept
        here would be copied as arrays of their own, no longer reading the copy's state."""
        return {**self.__dict__, "_views": None}

    # -- lifecycle -----------------------------------------------------------------------------
    def reset(self, data: mujoco.MjData, seed: int) -> None:
        """Start an episode from the current (forwarded) state: every buffer holds its reading."""
        fig = self.fig
        self._rng = np.random.default_rng([seed, NOISE_STREAM])
        self._bias = np.concatenate([self._rng.normal(0.0, fig.accel_bias, 3), self._rng.normal(0.0, fig.gyro_bias, 3)])
        self._i = 0
        row = np.empty(_WIDTH)
        self._sample_into(row, data)
        if self._quantum:
            row[_Q] = np.round(row[_Q] / self._quantum) * self._quantum
        self._filter_in[0] = 0.0  # the drives' velocity filter starts at rest
        self._filter_in[1] = row[_Q]
        self._noise, self._noise_i = np.zeros((0, 18)), 0
        row[_QD] = 0.0 if fig.velocity_cutoff_hz > 0.0 else row[_QD]
        self._history = np.tile(row, (self._keep, 1))

    def _sample_into(self, row: np.ndarray, data: mujoco.MjData) -> None:
        row[0:18] = data.sensordata[self._sensors]
        row[_Q] = data.qpos[self._q]
        row[_QD] = data.qvel[self._v]

    def _sources(self, data: mujoco.MjData) -> tuple:
        """(sensor values, joint positions, joint velocities) of ``data``: views taken once per
        ``MjData`` when the indices are slices (MuJoCo's arrays stay where they are)."""
        views = self._views
        if views is None or views[0] is not data:
            if not all(isinstance(i, slice) for i in (self._sensors, self._q, self._v)):
                return data.sensordata[self._sensors], data.qpos[self._q], data.qvel[self._v]
            views = self._views = (data, data.sensordata[self._sensors], data.qpos[self._q], data.qvel[self._v])
        return views[1:]

    def capture_joints(self, data: mujoco.MjData) -> None:
        """The joint state of the next sample (``mj_step`` moves qpos past its sensor values)."""
        raw = self._raw[self._i]
        _, q, qd = self._sources(data)
        raw[_Q] = q
        raw[_QD] = qd

    def capture_step(self, data: mujoco.MjData) -> None:
        """After an ``mj_step``: its sensor values close the sample whose joints were taken before
        it, and the new joint state opens the next (``capture_joints`` and ``capture(joints=False)``
        in one call)."""
        i = self._i
        if i + 1 >= self.n:
            raise RuntimeError(f"more than {self.n} samples in one control tick")
        raw = self._raw
        sensors, q, qd = self._sources(data)
        raw[i, 0:18] = sensors
        nxt = raw[i + 1]
        nxt[_Q] = q
        nxt[_QD] = qd
        self._i = i + 1

    def capture(self, data: mujoco.MjData, joints: bool = True) -> None:
        """Store the exact sensor values of one physics step (``n`` per control tick); with
        ``joints=False`` the joint state of the sample was taken before by ``capture_joints``."""
        if self._i >= self.n:
            raise RuntimeError(f"more than {self.n} samples in one control tick")
        raw = self._raw[self._i]
        sensors, q, qd = self._sources(data)
        raw[0:18] = sensors
        if joints:
            raw[_Q] = q
            raw[_QD] = qd
        self._i += 1

    def end_tick(self) -> None:
        """The control period's samples become readings (noise, bias walk, encoder, filter)."""
        if self._i != self.n:
            raise RuntimeError(f"a control tick needs {self.n} samples, got {self._i}")
        self._i = 0
        block = self._raw  # overwritten by the next tick's captures: corrupted in place, copied below
        if self._noisy:
            self._corrupt(block)
        if self._keep > self.n:
            self._history = np.concatenate([self._history[self.n:], block])
        else:
            self._history = block[-self._keep:].copy()

    def _draw_noise(self) -> None:
        """The next ``NOISE_BLOCK_TICKS`` ticks of additive noise, one row per sample: IMU bias
        (its random walk summed from the carried bias) plus white noise, then the F/T noise."""
        z = self._rng.standard_normal((NOISE_BLOCK_TICKS * self.n, 24)) * self._sigma  # walk 6, white 6, F/T 12
        bias = np.cumsum(z[:, 0:6], axis=0)
        bias += self._bias
        self._bias = bias[-1].copy()
        noise = np.empty((len(z), 18))
        np.add(bias, z[:, 6:12], out=noise[:, 0:6])
        noise[:, 6:18] = z[:, 12:24]
        self._noise, self._noise_i = noise, 0

    def _corrupt(self, block: np.ndarray) -> None:
        fig, n = self.fig, self.n
        if self._noise_i >= len(self._noise):
            self._draw_noise()
        i = self._noise_i
        block[:, 0:18] += self._noise[i : i + n]
        self._noise_i = i + n
        if self._quantum:  # np.round(q / quantum) * quantum, in place
            q = block[:, _Q]
            scaled = q * (1.0 / self._quantum)
            np.rint(scaled, out=scaled)
            np.multiply(scaled, self._quantum, out=q)
        if fig.velocity_cutoff_hz > 0.0:  # differentiate the encoders, then the drives' first-order low-pass
            f = self._filter_in
            f[2:] = block[:, _Q]
            np.matmul(self._filter, f, out=block[:, _QD])
            f[0] = block[-1, _QD]
            f[1] = f[-1]

    # -- what the controller receives ----------------------------------------------------------
    def readings(self, seq: int, t: float) -> SensorReadings:
        h, fig = self._history, self.fig
        last = len(h) - 1
        imu = h[last - fig.imu_delay - self.n + 1 : last - fig.imu_delay + 1]
        enc = h[last - fig.encoder_delay]
        wrench = h[last - fig.ft_delay, _FT].reshape(2, 6)
        return SensorReadings(
            seq=seq, t=t, q=enc[_Q].tolist(), qd=enc[_QD].tolist(),
            accel=imu[:, _ACC].tolist(), gyro=imu[:, _GYR].tolist(),
            ankle_force=wrench[:, 0:3].tolist(), ankle_torque=wrench[:, 3:6].tolist(),
        )


__all__ = ["NOISE_STREAM", "PROFILES", "SensorFigures", "SensorSuite"]
