"""Accelerometer and gyroscope: the Gazebo Classic IMU error model (docs/model.md §7).

Per axis and sample: ``meas = true + turn_on_bias + bias + (ND/√dt)·n`` where the bias is a Gauss–Markov walk
(:func:`simulator.sensors.noise.gauss_markov_step`) and the turn-on bias is drawn once when the IMU is built.
Body frame FRD. Pure: randomness comes only from the injected ``numpy.random.Generator``.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from mypy_extensions import mypyc_attr

from simulator.normals import NormalStream
from simulator.record import Sample
from simulator.rotation import Vec3
from simulator.sensors.noise import Vec3Noise, check_noise_fields


# Full-scale ranges (PX4's simulated IMU FIFO: ±16 g, ±2000 deg/s; docs/mavlink.md §2).
ACCEL_RANGE = 16.0 * 9.80665  # [m/s²]
GYRO_RANGE = math.radians(2000.0)  # [rad/s]


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class ImuNoise:
    """IMU noise parameters. Defaults mix the current Gazebo Classic IMU with the pre-2025 iris bias model."""

    # Current Gazebo Classic default ("for use with IIM42653 IMU", PX4-SITL_gazebo-classic commit 70683dc):
    accel_noise_density: float = 0.00637  # [m/s²/√Hz] (0.65 mg-rms)
    # Pre-2025 iris.sdf.jinja (current Gazebo sets 0; a slow walk exercises the estimator's bias states):
    accel_random_walk: float = 0.006  # [m/s³/√Hz]
    accel_bias_tau: float = 300.0  # [s] iris.sdf.jinja (also the current Gazebo default)
    # Current Gazebo default 0 (iris had 0.196): an accel bias the estimator has not yet learnt tilts its
    # attitude estimate (it reads as a gravity direction error of ~bias/g rad), which only hurts take-off.
    accel_turn_on_sigma: float = 0.0  # [m/s²]
    # Current Gazebo Classic default (IIM42653, commit 70683dc): 0.05 deg/s.
    gyro_noise_density: float = 0.0008726646  # [rad/s/√Hz]
    gyro_random_walk: float = 3.8785e-05  # [rad/s²/√Hz] pre-2025 iris.sdf.jinja
    gyro_bias_tau: float = 1000.0  # [s] pre-2025 iris.sdf.jinja (also the current Gazebo default)
    gyro_turn_on_sigma: float = 0.0087  # [rad/s] pre-2025 iris.sdf.jinja (0.5 deg/s)

    @classmethod
    def zero(cls) -> "ImuNoise":
        """All noise off: the IMU reads the truth exactly and draws no random numbers."""
        return cls(accel_noise_density=0.0, accel_random_walk=0.0, accel_turn_on_sigma=0.0,
                   gyro_noise_density=0.0, gyro_random_walk=0.0, gyro_turn_on_sigma=0.0)

    def validate(self) -> "ImuNoise":
        """Raise ConfigError naming the first impossible field; return self when valid."""
        check_noise_fields(self, "imu noise")
        return self


class ImuSample(Sample):
    """One IMU reading."""

    _fields: ClassVar[tuple[str, ...]] = ("time_us", "accel_frd", "gyro_frd")

    def __init__(self, time_us: int, accel_frd: Vec3, gyro_frd: Vec3) -> None:
        self.time_us = time_us  # [µs] simulation time of the sample
        self.accel_frd = accel_frd  # [m/s²] specific force, body FRD
        self.gyro_frd = gyro_frd  # [rad/s] angular rate, body FRD


class Imu:
    """A 3-axis accelerometer and gyroscope with white noise, bias walk and turn-on bias."""

    def __init__(self, noise: ImuNoise, rng: np.random.Generator) -> None:
        self.noise = noise.validate()
        self._rng = rng
        sa, sg = noise.accel_turn_on_sigma, noise.gyro_turn_on_sigma
        k_on = (3 if sa > 0.0 else 0) + (3 if sg > 0.0 else 0)
        on = rng.standard_normal(k_on).tolist() if k_on else []
        a_on: Vec3 = (sa * on[0], sa * on[1], sa * on[2]) if sa > 0.0 else (0.0, 0.0, 0.0)
        j = 3 if sa > 0.0 else 0
        g_on: Vec3 = (sg * on[j], sg * on[j + 1], sg * on[j + 2]) if sg > 0.0 else (0.0, 0.0, 0.0)
        nz = noise
        self._accel = Vec3Noise(nz.accel_noise_density, nz.accel_random_walk, nz.accel_bias_tau, a_on)
        self._gyro = Vec3Noise(nz.gyro_noise_density, nz.gyro_random_walk, nz.gyro_bias_tau, g_on)
        self._k = self._accel.n_draws + self._gyro.n_draws
        self._normals = NormalStream(rng)  # the same draws as one call per sample, fetched in blocks

    @property
    def accel_bias_frd(self) -> Vec3:
        """Current true accelerometer bias (turn-on + walk) [m/s², FRD]."""
        return self._accel.bias

    @property
    def gyro_bias_frd(self) -> Vec3:
        """Current true gyro bias (turn-on + walk) [rad/s, FRD]."""
        return self._gyro.bias

    def measure(self, time_us: int, specific_force_frd: Vec3, omega_frd: Vec3, dt_s: float) -> ImuSample:
        """Read the true specific force [m/s², FRD] and rate [rad/s, FRD]; dt_s [s] is the time since the last
        sample.

        The biases advance by dt_s first, then the reading gets bias plus white noise of σ = ND/√dt_s.
        """
        n, i = self._normals.take(self._k)
        accel = self._accel.apply(specific_force_frd, n, i, dt_s)
        gyro = self._gyro.apply(omega_frd, n, i + self._accel.n_draws, dt_s)
        a, g = ACCEL_RANGE, GYRO_RANGE  # a real IMU saturates at its full-scale range
        accel = (min(max(accel[0], -a), a), min(max(accel[1], -a), a), min(max(accel[2], -a), a))
        gyro = (min(max(gyro[0], -g), g), min(max(gyro[1], -g), g), min(max(gyro[2], -g), g))
        return ImuSample(time_us=time_us, accel_frd=accel, gyro_frd=gyro)
