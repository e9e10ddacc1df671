"""Magnetometer: the Earth field rotated into the body, plus the Gazebo magnetometer plugin's noise model.

``field_frd = R_ned_frdᵀ · field_ned + bias + (ND/√dt)·n`` with the same Gauss–Markov bias as the IMU
(``gazebo_magnetometer_plugin.cpp`` uses the IMU plugin's formulas; docs/model.md §7). Gauss, body FRD.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from mypy_extensions import mypyc_attr

from simulator.normals import NormalStream
from simulator.record import Sample
from simulator.rotation import Quat, Vec3, dcm_from_quat, rotate_transposed
from simulator.sensors.noise import Vec3Noise, check_noise_fields


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class MagNoise:
    """Magnetometer noise parameters; defaults are the Gazebo magnetometer plugin's (iris sets the same)."""

    noise_density: float = 0.4e-3  # [gauss/√Hz] gazebo_magnetometer_plugin.h
    # gazebo_magnetometer_plugin.h writes the unit as "gauss·√Hz", but the plugin applies it exactly like the
    # IMU's random walk (Maybeck 4-114), so its meaning is [gauss/s/√Hz].
    random_walk: float = 6.4e-6
    bias_tau: float = 600.0  # [s] bias correlation time, gazebo_magnetometer_plugin.h

    @classmethod
    def zero(cls) -> "MagNoise":
        """No noise: the magnetometer reads the rotated field exactly and draws no random numbers."""
        return cls(noise_density=0.0, random_walk=0.0)

    def validate(self) -> "MagNoise":
        """Raise ConfigError naming the first impossible field; return self when valid."""
        check_noise_fields(self, "mag noise")
        return self


class MagSample(Sample):
    """One magnetometer reading."""

    _fields: ClassVar[tuple[str, ...]] = ("time_us", "field_frd_gauss")

    def __init__(self, time_us: int, field_frd_gauss: Vec3) -> None:
        self.time_us = time_us  # [µs] simulation time of the sample
        self.field_frd_gauss = field_frd_gauss  # [gauss] magnetic field, body FRD


class Magnetometer:
    """A 3-axis magnetometer in a constant Earth field (no hard/soft iron; the bias walk stands for both)."""

    def __init__(self, noise: MagNoise, field_ned_gauss: Vec3, rng: np.random.Generator) -> None:
        self.noise = noise.validate()
        self.field_ned_gauss: Vec3 = (float(field_ned_gauss[0]), float(field_ned_gauss[1]),
                                      float(field_ned_gauss[2]))
        self._normals = NormalStream(rng)
        self._noise = Vec3Noise(noise.noise_density, noise.random_walk, noise.bias_tau)

    @property
    def bias_frd(self) -> Vec3:
        """Current true bias [gauss, FRD] (for tests)."""
        return self._noise.bias

    def measure(self, time_us: int, q_ned_frd: Quat, dt_s: float) -> MagSample:
        """Read the field at attitude q_ned_frd (body FRD → NED); dt_s [s] is the time since the last one."""
        body = rotate_transposed(dcm_from_quat(q_ned_frd), self.field_ned_gauss)
        n, i = self._normals.take(self._noise.n_draws)
        return MagSample(time_us=time_us, field_frd_gauss=self._noise.apply(body, n, i, dt_s))
