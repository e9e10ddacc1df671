"""GPS receiver: fixes at a fixed rate, delivered after a latency, with white noise and a slow position bias.

Timing follows the Gazebo GPS plugin (5 Hz, 120 ms delay buffer; docs/model.md §7): a truth sample is taken
on a fixed grid (t = 0, 1/rate, 2/rate, ...), queued, and handed out once its latency has passed. The position
error is white noise plus a first-order Gauss–Markov bias (stationary from the first fix), both in NED metres,
then mapped to geodetic coordinates with the flat-earth :func:`simulator.environment.ned_to_geodetic`.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import Final, NamedTuple

import numpy as np
from mypy_extensions import mypyc_attr

from simulator.airframe import ConfigError
from simulator.environment import ned_to_geodetic
from simulator.rotation import Vec3
from simulator.sensors.noise import stationary_gm_coeffs

FIX_TYPE_3D: Final = 3  # GPS_FIX_TYPE_3D_FIX


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class GpsNoise:
    """GPS timing and error parameters."""

    rate_hz: float = 5.0  # [Hz] fix rate, Gazebo gps plugin
    latency_s: float = 0.12  # [s] delivery delay, Gazebo gps plugin (120 ms delay buffer)
    # White position noise per fix [m] (our choice: u-blox-class short-term jitter).
    pos_sigma_xy: float = 0.05
    pos_sigma_z: float = 0.10
    # Slow position wander: stationary σ [m] and correlation time of a first-order Gauss–Markov bias (our
    # choice). τ = 300 s makes the short-term wander ≈ σ √(2Δt/τ) ≈ 0.08 m per axis over 10 s (≈ 1 cm/s, a
    # u-blox-class receiver's short-term stability) while keeping a 0.3 m absolute error. PX4's Gazebo GPS,
    # integrated per 4 ms physics step with its 60-"step" decay, has a bias of only a few mm. τ = 60 s (first
    # choice here) gave 0.17 m per axis in 10 s, more wander than a real receiver shows.
    bias_sigma_xy: float = 0.3
    bias_sigma_z: float = 0.5
    bias_tau: float = 300.0  # [s]
    # White velocity noise per fix [m/s], u-blox class speed accuracy. Gazebo's 0.2 (m/s)/√Hz density gives
    # 0.2/√0.2 s ≈ 0.45 m/s per 5 Hz fix, far noisier than a real receiver's Doppler velocity.
    vel_sigma_xy: float = 0.05
    vel_sigma_z: float = 0.10
    eph_m: float = 1.0  # [m] reported horizontal accuracy (Gazebo sends 1.0)
    epv_m: float = 1.5  # [m] reported vertical accuracy (vertical is worse on a real receiver)
    satellites: int = 10  # Gazebo gps plugin

    @classmethod
    def zero(cls) -> "GpsNoise":
        """No position/velocity error; the default rate and latency are kept. Draws no random numbers."""
        return cls(pos_sigma_xy=0.0, pos_sigma_z=0.0, bias_sigma_xy=0.0, bias_sigma_z=0.0,
                   vel_sigma_xy=0.0, vel_sigma_z=0.0)

    def validate(self) -> "GpsNoise":
        """Raise ConfigError naming the first impossible field and its range; return self when valid."""
        ranges = {"rate_hz": (1e-3, 1000.0), "latency_s": (0.0, 10.0), "bias_tau": (1e-3, 1e6),
                  "eph_m": (0.0, 1e4), "epv_m": (0.0, 1e4), "satellites": (0, 255)}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            lo, hi = ranges.get(f.name, (0.0, 1e3))
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ConfigError(f"gps noise: {f.name} = {v} outside the allowed range [{lo}, {hi}]")
        return self


class GpsSample(NamedTuple):
    """One GPS fix as the receiver delivers it."""

    time_us: int  # [µs] simulation time at which the fix is delivered
    sample_time_us: int  # [µs] simulation time of the truth it measures
    lat_deg: float  # [deg] WGS84 latitude
    lon_deg: float  # [deg] WGS84 longitude
    alt_m: float  # [m] altitude AMSL
    vel_ned: Vec3  # [m/s] velocity, NED
    eph_m: float  # [m] horizontal position accuracy (1σ)
    epv_m: float  # [m] vertical position accuracy (1σ)
    fix_type: int  # 3 = 3D fix
    satellites: int  # satellites visible


class Gps:
    """A GPS receiver at the vehicle's CG; home is the NED origin at (home_lat_deg, home_lon_deg, home_alt_m).
    (A GPS fault is applied by the simulator core to the receiver's output, so the receiver keeps its state.)"""

    def __init__(self, noise: GpsNoise, home_lat_deg: float, home_lon_deg: float, home_alt_m: float,
                 rng: np.random.Generator) -> None:
        self.noise = noise.validate()
        self.home = (float(home_lat_deg), float(home_lon_deg), float(home_alt_m))
        self._rng = rng
        self._period_us = round(1e6 / noise.rate_hz)
        self._latency_us = round(noise.latency_s * 1e6)
        self._next_us = 0
        self._last_us: int | None = None
        self._queue: deque[tuple[int, float, float, float, Vec3]] = deque()
        n = noise
        self._pos_sigma = (n.pos_sigma_xy, n.pos_sigma_xy, n.pos_sigma_z)
        self._vel_sigma = (n.vel_sigma_xy, n.vel_sigma_xy, n.vel_sigma_z)
        self._bias_sigma = (n.bias_sigma_xy, n.bias_sigma_xy, n.bias_sigma_z)
        self._pos_on, self._vel_on = any(self._pos_sigma), any(self._vel_sigma)
        self._bias_on = any(self._bias_sigma)
        self._k = 3 * (self._pos_on + self._vel_on + self._bias_on)
        self._bias = [0.0, 0.0, 0.0]
        if self._bias_on:  # start in the stationary distribution: the receiver has been running for a while
            b0 = rng.standard_normal(3).tolist()
            self._bias = [s * v for s, v in zip(self._bias_sigma, b0)]

    @property
    def pos_bias_ned(self) -> Vec3:
        """Current true position bias [m, NED] (for tests)."""
        return (self._bias[0], self._bias[1], self._bias[2])

    def update(self, time_us: int, pos_ned: Vec3, vel_ned: Vec3) -> GpsSample | None:
        """Call every simulation step with the truth at time_us [µs]; return the fix due now (at most one)."""
        if time_us >= self._next_us:
            self._sample(time_us, pos_ned, vel_ned)
            while self._next_us <= time_us:
                self._next_us += self._period_us
        q = self._queue
        if q and time_us >= q[0][0] + self._latency_us:
            t_s, lat, lon, alt, vel = q.popleft()
            n = self.noise
            return GpsSample(time_us=time_us, sample_time_us=t_s, lat_deg=lat, lon_deg=lon, alt_m=alt,
                             vel_ned=vel, eph_m=n.eph_m, epv_m=n.epv_m, fix_type=FIX_TYPE_3D,
                             satellites=n.satellites)
        return None

    def _sample(self, time_us: int, pos_ned: Vec3, vel_ned: Vec3) -> None:
        """Measure the truth at time_us and queue the result."""
        k = self._k
        n = self._rng.standard_normal(k).tolist() if k else []
        i = 0
        b = self._bias
        if self._bias_on:
            if self._last_us is not None and time_us > self._last_us:
                dt = (time_us - self._last_us) * 1e-6
                for j in range(3):
                    phi, qj = stationary_gm_coeffs(self._bias_sigma[j], self.noise.bias_tau, dt)
                    b[j] = phi * b[j] + qj * n[j]
            i = 3
        pos = [pos_ned[j] + b[j] for j in range(3)]
        if self._pos_on:
            pos = [pos[j] + self._pos_sigma[j] * n[i + j] for j in range(3)]
            i += 3
        vel: Vec3 = (vel_ned[0], vel_ned[1], vel_ned[2])
        if self._vel_on:
            s = self._vel_sigma
            vel = (vel[0] + s[0] * n[i], vel[1] + s[1] * n[i + 1], vel[2] + s[2] * n[i + 2])
        self._last_us = time_us
        lat, lon, alt = ned_to_geodetic((pos[0], pos[1], pos[2]), *self.home)
        self._queue.append((time_us, lat, lon, alt, vel))
