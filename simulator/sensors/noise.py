"""Noise helpers shared by the sensor models: white noise from a density and first-order Gauss–Markov biases.

Pure arithmetic on floats: the caller draws the standard normals from its injected ``numpy.random.Generator``.
The bias functions use ``math`` only on their scalar parameters, so ``bias`` and ``n`` may also be numpy
arrays (the tests run whole ensembles that way).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import dataclasses
import math
from typing import Any

from simulator.airframe import ConfigError

Samples = Any  # a float, or a numpy array of them (an ensemble: the tests' use); compiled code then checks no type


def white_sigma(noise_density: float, dt_s: float) -> float:
    """Per-sample σ of white noise of density ``noise_density`` [unit/√Hz] sampled every dt_s [s].

    σ = ND / √dt: the discrete equivalent of an integrating sampler with integration time dt (Gazebo IMU).
    """
    return noise_density / math.sqrt(dt_s)


def gauss_markov_coeffs(sigma_rw: float, tau_s: float, dt_s: float) -> tuple[float, float]:
    """State transition φ and driving-noise σ_bd of the Gazebo bias model over one step of dt_s [s].

    φ = exp(−dt/τ),  σ_bd = sqrt(−σ_rw²·τ/2·(exp(−2dt/τ) − 1))  (Maybeck 4-114, ``gazebo_imu_plugin.cpp``),
    with σ_rw the random walk [unit/s/√Hz] and τ the correlation time [s]. The stationary standard deviation
    of the bias is σ_rw·sqrt(τ/2).
    """
    phi = math.exp(-dt_s / tau_s)
    sigma_bd = math.sqrt(-sigma_rw * sigma_rw * tau_s / 2.0 * (math.exp(-2.0 * dt_s / tau_s) - 1.0))
    return phi, sigma_bd


def gauss_markov_step(bias: Samples, sigma_rw: float, tau_s: float, dt_s: float, n: Samples) -> Samples:
    """Advance a Gazebo-style bias by dt_s [s]: bias·exp(−dt/τ) + σ_bd·n, n a standard normal draw."""
    phi, sigma_bd = gauss_markov_coeffs(sigma_rw, tau_s, dt_s)
    return phi * bias + sigma_bd * n


def stationary_gm_coeffs(sigma: float, tau_s: float, dt_s: float) -> tuple[float, float]:
    """Exact discretisation (φ, q) of a first-order Gauss–Markov process given its stationary σ [unit].

    x ← φ·x + q·n with φ = exp(−dt/τ), q = σ·sqrt(1 − φ²) keeps Var(x) = σ² for any dt. It is the same
    process as :func:`gauss_markov_coeffs` with σ = σ_rw·sqrt(τ/2).
    """
    phi = math.exp(-dt_s / tau_s)
    return phi, sigma * math.sqrt(1.0 - phi * phi)


class Vec3Noise:
    """Gazebo's IMU/magnetometer error model on a 3-vector: ``meas = true + bias + offset + (ND/√dt)·n``.

    ``bias`` is the Gauss–Markov walk of :func:`gauss_markov_step` (starting at zero, as in Gazebo),
    ``offset`` a constant (the turn-on bias, drawn by the owner). Terms with a zero density or walk draw
    nothing, so :attr:`n_draws` (0, 3 or 6) is how many standard normals one :meth:`apply` consumes.
    """

    __slots__ = ("_nd", "_rw", "_tau", "_offset", "_walk", "_dt", "_sigma", "_phi", "_sigma_bd", "n_draws")

    def __init__(self, noise_density: float, random_walk: float, tau_s: float,
                 offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self._nd, self._rw, self._tau = noise_density, random_walk, tau_s
        self._offset = (float(offset[0]), float(offset[1]), float(offset[2]))
        self._walk = [0.0, 0.0, 0.0]
        self._dt = -1.0  # dt of the cached coefficients below
        self._sigma = self._phi = self._sigma_bd = 0.0
        self.n_draws = (3 if noise_density > 0.0 else 0) + (3 if random_walk > 0.0 else 0)

    @property
    def bias(self) -> tuple[float, float, float]:
        """Current total bias (walk + offset) [unit of the measured quantity]."""
        w, o = self._walk, self._offset
        return (w[0] + o[0], w[1] + o[1], w[2] + o[2])

    def apply(self, v: tuple[float, float, float], n: list[float], i: int,
              dt_s: float) -> tuple[float, float, float]:
        """Advance the bias by dt_s [s] and return the noisy v, reading normals n[i : i + n_draws]."""
        if self.n_draws == 0:
            if self._offset == (0.0, 0.0, 0.0):
                return v
            o = self._offset
            return (v[0] + o[0], v[1] + o[1], v[2] + o[2])
        if dt_s != self._dt:
            if not dt_s > 0.0:
                raise ValueError(f"dt_s = {dt_s} must be > 0 for a noisy sensor")
            self._dt = dt_s
            self._sigma = white_sigma(self._nd, dt_s)
            if self._rw > 0.0:
                self._phi, self._sigma_bd = gauss_markov_coeffs(self._rw, self._tau, dt_s)
        w = self._walk
        if self._rw > 0.0:
            phi, sbd = self._phi, self._sigma_bd
            w[0] = phi * w[0] + sbd * n[i]
            w[1] = phi * w[1] + sbd * n[i + 1]
            w[2] = phi * w[2] + sbd * n[i + 2]
            i += 3
        o = self._offset
        if self._nd > 0.0:
            s = self._sigma
            return (v[0] + w[0] + o[0] + s * n[i], v[1] + w[1] + o[1] + s * n[i + 1],
                    v[2] + w[2] + o[2] + s * n[i + 2])
        return (v[0] + w[0] + o[0], v[1] + w[1] + o[1], v[2] + w[2] + o[2])


def check_noise_fields(cfg, label: str) -> None:
    """Every field of a noise dataclass must be finite and >= 0, and a time constant (``*tau``) > 0.

    Raises ConfigError naming the field and its bound."""
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        positive = f.name.endswith("tau")
        if not (math.isfinite(v) and (v > 0.0 if positive else v >= 0.0)):
            raise ConfigError(f"{label}: {f.name} = {v} must be finite and {'> 0' if positive else '>= 0'}")
