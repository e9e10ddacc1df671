"""Environment: gravity, ISA atmosphere, Earth magnetic field at home, wind, and the paper's disturbance (eq. 34).

Pure: wind gusts draw from an injected ``numpy.random.Generator``; nothing reads a clock.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Final

import numpy as np
from mypy_extensions import mypyc_attr

from simulator.airframe import ConfigError
from simulator.normals import NormalStream
from simulator.rotation import Vec3

# ISA troposphere (ICAO Doc 7488; the constants Gazebo's barometer plugin uses, docs/model.md §7).
ISA_T0_K: Final = 288.15  # [K] sea-level temperature
ISA_P0_PA: Final = 101325.0  # [Pa] sea-level pressure
ISA_LAPSE_K_PER_M: Final = 0.0065  # [K/m] temperature lapse rate
ISA_EXPONENT: Final = 5.25588  # g M / (R L)

# WGS84 ellipsoid, for the flat-earth NED <-> geodetic map around home.
WGS84_A_M: Final = 6378137.0
WGS84_E2: Final = 6.69437999014e-3

# IGRF-13 degree-1 Gauss coefficients for epoch 2020.0 [nT] (a tilted centred dipole).
IGRF_G10_NT, IGRF_G11_NT, IGRF_H11_NT = -29404.8, -1450.9, 4652.5


class DisturbanceMode(str, Enum):
    """How eq. 34 enters the attitude dynamics (docs/model.md §3.7)."""

    OFF = "off"
    TORQUE = "torque"  # primary reading: body torque d_τ [N m]
    ACCEL = "accel"  # sensitivity reading: angular acceleration [rad/s²], i.e. d_τ = J d


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class Disturbance:
    """d(t) = a1 sin(w1 t) + a2 sin(w2 t) on each body axis (eq. 34: a = 0.15, w1 = π, w2 = π/10 rad/s)."""

    mode: DisturbanceMode = DisturbanceMode.OFF
    amp1: float = 0.15  # [N m] or [rad/s²] by mode
    omega1: float = math.pi  # [rad/s]
    amp2: float = 0.15
    omega2: float = math.pi / 10.0
    axes: Vec3 = (1.0, 1.0, 1.0)  # per-axis weight (1 = eq. 34 on that axis)


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class Wind:
    """Steady wind plus first-order Gauss–Markov gusts per NED axis (a Dryden-like low-pass turbulence)."""

    steady_ned: Vec3 = (0.0, 0.0, 0.0)  # [m/s] air velocity in NED (the direction the air moves to)
    gust_sigma: Vec3 = (0.0, 0.0, 0.0)  # [m/s] stationary standard deviation of the gust per NED axis
    gust_tau: float = 2.0  # [s] gust correlation time


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class Environment:
    """World the vehicle flies in. Home is the NED origin, on the ground."""

    gravity: float = 9.8  # [m/s²] the paper's Table 1 value
    home_lat_deg: float = 47.397742  # [deg] PX4's default SITL home (Zurich)
    home_lon_deg: float = 8.545594  # [deg]
    home_alt_m: float = 488.0  # [m] AMSL of the ground at home
    wind: Wind = field(default_factory=Wind)
    disturbance: Disturbance = field(default_factory=Disturbance)
    ground_contact: bool = True  # False: no ground at all (the paper's scenario starts airborne at z = 0)

    def validate(self) -> "Environment":
        """Raise ConfigError naming the first impossible field and its allowed range."""
        checks = [
            ("gravity", self.gravity, 0.0, 30.0),
            ("home_lat_deg", self.home_lat_deg, -89.0, 89.0),
            ("home_lon_deg", self.home_lon_deg, -180.0, 180.0),
            ("home_alt_m", self.home_alt_m, -500.0, 10000.0),
            ("wind.gust_tau", self.wind.gust_tau, 1e-3, 1e4),
        ]
        checks += [(f"wind.steady_ned[{i}]", v, -50.0, 50.0) for i, v in enumerate(self.wind.steady_ned)]
        checks += [(f"wind.gust_sigma[{i}]", v, 0.0, 20.0) for i, v in enumerate(self.wind.gust_sigma)]
        d = self.disturbance
        checks += [("disturbance.amp1", d.amp1, -100.0, 100.0), ("disturbance.amp2", d.amp2, -100.0, 100.0),
                   ("disturbance.omega1", d.omega1, 0.0, 1e4), ("disturbance.omega2", d.omega2, 0.0, 1e4)]
        for name, v, lo, hi in checks:
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ConfigError(f"environment: {name} = {v} outside the allowed range [{lo}, {hi}]")
        if not self.gravity > 0.0:
            raise ConfigError(f"environment: gravity = {self.gravity} must be > 0")
        return self

    def with_disturbance(self, mode: DisturbanceMode | str) -> "Environment":
        return dataclasses.replace(self, disturbance=dataclasses.replace(self.disturbance,
                                                                         mode=DisturbanceMode(mode)))


def isa_pressure_pa(alt_amsl_m: float) -> float:
    """Static pressure [Pa] of the ISA troposphere at an altitude above mean sea level [m]."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_K_PER_M * alt_amsl_m / ISA_T0_K) ** ISA_EXPONENT


def isa_temperature_degc(alt_amsl_m: float) -> float:
    """Static temperature [°C] of the ISA troposphere at an altitude AMSL [m]."""
    return ISA_T0_K - ISA_LAPSE_K_PER_M * alt_amsl_m - 273.15


def magnetic_field_ned_gauss(lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    """Earth field (north, east, down) [gauss] of the IGRF-13 2020 tilted dipole (degree 1) at a geodetic point.

    Geodetic latitude is used as geocentric (error < 0.2° of inclination, far below the dipole's own error):
    this is a plausible field for simulation, not a navigation-grade model.
    """
    a = WGS84_A_M
    r = a + alt_m
    colat = math.radians(90.0 - lat_deg)
    lon = math.radians(lon_deg)
    k = (a / r) ** 3
    gh = IGRF_G11_NT * math.cos(lon) + IGRF_H11_NT * math.sin(lon)
    b_north = k * (-IGRF_G10_NT * math.sin(colat) + gh * math.cos(colat))
    b_east = k * (IGRF_G11_NT * math.sin(lon) - IGRF_H11_NT * math.cos(lon))
    b_down = -2.0 * k * (IGRF_G10_NT * math.cos(colat) + gh * math.sin(colat))
    nt_to_gauss = 1e-5
    return (b_north * nt_to_gauss, b_east * nt_to_gauss, b_down * nt_to_gauss)


def ned_to_geodetic(pos_ned: Vec3, lat0_deg: float, lon0_deg: float, alt0_m: float) -> tuple[float, float, float]:
    """Flat-earth map of a NED offset [m] from home to (lat [deg], lon [deg], alt AMSL [m]); fine within ~10 km."""
    lat0 = math.radians(lat0_deg)
    s = math.sin(lat0)
    den = math.sqrt(1.0 - WGS84_E2 * s * s)
    r_meridian = WGS84_A_M * (1.0 - WGS84_E2) / den ** 3
    r_normal = WGS84_A_M / den
    lat = lat0_deg + math.degrees(pos_ned[0] / r_meridian)
    lon = lon0_deg + math.degrees(pos_ned[1] / (r_normal * math.cos(lat0)))
    return lat, lon, alt0_m - pos_ned[2]


class WindField:
    """Wind velocity [m/s, NED] over time: steady part plus exact-discretised Gauss–Markov gusts."""

    def __init__(self, wind: Wind, rng: np.random.Generator) -> None:
        self._wind = wind
        self._normals = NormalStream(rng)
        self._gusty = any(wind.gust_sigma)
        self._gust = [0.0, 0.0, 0.0]
        self._dt = -1.0  # dt_s of the cached coefficients
        self._phi = 0.0
        self._q = (0.0, 0.0, 0.0)

    def update(self, dt_s: float) -> Vec3:
        """Advance the gusts by dt_s [s] and return the air velocity in NED [m/s]."""
        w = self._wind
        s = w.steady_ned
        if not self._gusty:
            return (s[0], s[1], s[2])
        if dt_s != self._dt:
            self._dt = dt_s
            self._phi = phi = math.exp(-dt_s / w.gust_tau)
            k = math.sqrt(1.0 - phi * phi)
            self._q = (k * w.gust_sigma[0], k * w.gust_sigma[1], k * w.gust_sigma[2])
        phi, q, g = self._phi, self._q, self._gust
        n, i = self._normals.take(3)
        g[0] = phi * g[0] + q[0] * n[i]
        g[1] = phi * g[1] + q[1] * n[i + 1]
        g[2] = phi * g[2] + q[2] * n[i + 2]
        return (s[0] + g[0], s[1] + g[1], s[2] + g[2])


def disturbance_torque_frd(d: Disturbance, t_s: float, inertia: Vec3) -> Vec3:
    """Eq. 34 as a body torque [N m, FRD] at time t_s [s]: the torque reading as is, the accel reading times J."""
    if d.mode is DisturbanceMode.OFF:
        return (0.0, 0.0, 0.0)
    v = d.amp1 * math.sin(d.omega1 * t_s) + d.amp2 * math.sin(d.omega2 * t_s)
    if d.mode is DisturbanceMode.TORQUE:
        return (v * d.axes[0], v * d.axes[1], v * d.axes[2])
    return (v * d.axes[0] * inertia[0], v * d.axes[1] * inertia[1], v * d.axes[2] * inertia[2])
