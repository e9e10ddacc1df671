"""Barometer: ISA troposphere pressure and temperature at the vehicle, plus the Gazebo barometer errors.

``p = p_ISA(home_alt − pos_down) + drift + σ·n`` (``gazebo_barometer_plugin.cpp``, docs/model.md §7):
1 Pa RMS white noise and an optional linear drift. ``pressure_alt_m`` is the ISA altitude of the noisy
pressure, so it carries the noise as well (as the plugin's does).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from mypy_extensions import mypyc_attr

from simulator.airframe import ConfigError
from simulator.environment import (ISA_EXPONENT, ISA_LAPSE_K_PER_M, ISA_P0_PA, ISA_T0_K, isa_pressure_pa,
                                   isa_temperature_degc)
from simulator.normals import NormalStream
from simulator.record import Sample


def isa_altitude_m(pressure_pa: float) -> float:
    """Altitude AMSL [m] at which the ISA troposphere has static pressure pressure_pa [Pa] (inverse of
    :func:`simulator.environment.isa_pressure_pa`)."""
    return ISA_T0_K / ISA_LAPSE_K_PER_M * (1.0 - (pressure_pa / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class BaroNoise:
    """Barometer noise parameters (Gazebo barometer plugin)."""

    pressure_sigma_pa: float = 1.0  # [Pa] white noise RMS, gazebo_barometer_plugin.cpp
    drift_pa_per_s: float = 0.0  # [Pa/s] linear pressure drift (baroDriftPaPerSec; iris sets 0)

    @classmethod
    def zero(cls) -> "BaroNoise":
        """No noise and no drift: the barometer reads the ISA values exactly and draws no random numbers."""
        return cls(pressure_sigma_pa=0.0, drift_pa_per_s=0.0)

    def validate(self) -> "BaroNoise":
        """Raise ConfigError naming the first impossible field; return self when valid."""
        if not (math.isfinite(self.pressure_sigma_pa) and self.pressure_sigma_pa >= 0.0):
            raise ConfigError(f"baro noise: pressure_sigma_pa = {self.pressure_sigma_pa} must be >= 0")
        if not (math.isfinite(self.drift_pa_per_s) and abs(self.drift_pa_per_s) <= 1000.0):
            raise ConfigError(f"baro noise: drift_pa_per_s = {self.drift_pa_per_s} outside [-1000, 1000]")
        return self


class BaroSample(Sample):
    """One barometer reading."""

    _fields: ClassVar[tuple[str, ...]] = ("time_us", "pressure_hpa", "temperature_degc", "pressure_alt_m")

    def __init__(self, time_us: int, pressure_hpa: float, temperature_degc: float,
                 pressure_alt_m: float) -> None:
        self.time_us = time_us  # [µs] simulation time of the sample
        self.pressure_hpa = pressure_hpa  # [hPa] static (absolute) pressure
        self.temperature_degc = temperature_degc  # [°C] static temperature
        # [m] ISA pressure altitude AMSL of the measured (noisy) pressure
        self.pressure_alt_m = pressure_alt_m


class Barometer:
    """A static-pressure sensor at the vehicle's CG; home is the NED origin at home_alt_m [m] AMSL."""

    def __init__(self, noise: BaroNoise, home_alt_m: float, rng: np.random.Generator) -> None:
        self.noise = noise.validate()
        self.home_alt_m = float(home_alt_m)
        self._normals = NormalStream(rng)
        self._drift_pa = 0.0

    @property
    def drift_pa(self) -> float:
        """Pressure drift accumulated so far [Pa] (for tests)."""
        return self._drift_pa

    def measure(self, time_us: int, pos_down_m: float, dt_s: float) -> BaroSample:
        """Read pressure and temperature at NED down position pos_down_m [m].

        dt_s [s] is the time since the last sample (it advances the drift).
        """
        alt = self.home_alt_m - pos_down_m
        nz = self.noise
        self._drift_pa += nz.drift_pa_per_s * dt_s
        p = isa_pressure_pa(alt) + self._drift_pa
        if nz.pressure_sigma_pa > 0.0:
            n, i = self._normals.take(1)
            p += nz.pressure_sigma_pa * n[i]
        return BaroSample(time_us=time_us, pressure_hpa=p / 100.0, temperature_degc=isa_temperature_degc(alt),
                          pressure_alt_m=isa_altitude_m(p))
