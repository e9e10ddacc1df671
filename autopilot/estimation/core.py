"""The estimator's core: the state every fusion model reads and corrects (Crazyflie's ``kalman_core``; the models
are the ``fuse_*`` modules, its ``mm_*.c``).

It owns the attitude state (:class:`~autopilot.estimation.attitude.AttitudeState`), the position filters
(:class:`~autopilot.estimation.position.PositionFilter`), the rejection and reset counters, the still-vehicle
averages taken before initialisation, and the few facts one sensor's model hands to another:

* the GPS-derived kinematic acceleration and the time of the GPS velocity it comes from (written by
  :mod:`~autopilot.estimation.fuse_gps`, read by :mod:`~autopilot.estimation.fuse_imu` to predict the specific
  force);
* the barometric height reference (written by :mod:`~autopilot.estimation.fuse_baro`; the GPS vertical velocity is
  fused only once it exists).

Everything else a model keeps (sample times, reject timers, residuals) is its own. Pure: no I/O, no clock, no globals.
"""
from __future__ import annotations

import math

from autopilot.core.rotation import Vec3
from autopilot.estimation.attitude import AttitudeState
from autopilot.estimation.params import REJECT_REASONS, RESET_REASONS, EstimatorParams
from autopilot.estimation.position import PositionFilter

ZERO3: Vec3 = (0.0, 0.0, 0.0)


class StillAverages:
    """Sums of the samples taken while the attitude is not yet initialised (the vehicle is assumed still).

    acc = [Σf_x, Σf_y, Σf_z [m/s², FRD], n IMU samples], gyro = [Σω_x, Σω_y, Σω_z [rad/s, FRD]] over the same
    samples, mag = [Σm_x, Σm_y, Σm_z [gauss, FRD], n magnetometer samples].
    """

    __slots__ = ("acc", "gyro", "mag")

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Start averaging again."""
        self.acc: list[float] = [0.0, 0.0, 0.0, 0]
        self.gyro: list[float] = [0.0, 0.0, 0.0]
        self.mag: list[float] = [0.0, 0.0, 0.0, 0]

    def add_imu(self, accel_frd: Vec3, gyro_frd: Vec3) -> None:
        """Add one IMU sample (specific force [m/s²], rate [rad/s], FRD)."""
        acc, gs = self.acc, self.gyro
        acc[0] += accel_frd[0]
        acc[1] += accel_frd[1]
        acc[2] += accel_frd[2]
        acc[3] += 1
        gs[0] += gyro_frd[0]
        gs[1] += gyro_frd[1]
        gs[2] += gyro_frd[2]

    def add_mag(self, field_frd: Vec3) -> None:
        """Add one magnetometer sample [gauss, FRD]."""
        ms = self.mag
        ms[0] += field_frd[0]
        ms[1] += field_frd[1]
        ms[2] += field_frd[2]
        ms[3] += 1


class EstimatorCore:
    """The shared state of the fusion models (see the module docstring); ``params`` validated by the caller."""

    __slots__ = ("params", "att", "pos", "rejected", "resets", "still", "gps_vel_us", "gps_accel_ned",
                 "height_ref_m")

    def __init__(self, params: EstimatorParams) -> None:
        p = params
        self.params = p
        self.att = AttitudeState(bias_limit=p.gyro_bias_limit, align_s=p.align_s)
        self.pos = PositionFilter(tau_xy=p.tau_xy, tau_z=p.tau_z, kv_xy=p.kv_xy, kvb_xy=p.kvb_xy, kv_z=p.kv_z,
                                  kvb_z=p.kvb_z, accel_bias_limit=p.accel_bias_limit, history_s=p.history_s,
                                  history_len=p.history_len)
        self.still = StillAverages()
        self.reset()

    def reset(self) -> None:
        """Forget everything: states, averages, shared facts and counters."""
        self.att.reset()
        self.pos.reset()
        self.still.clear()
        self.rejected = dict.fromkeys(REJECT_REASONS, 0)  # by reason (params.REJECT_REASONS)
        self.resets = dict.fromkeys(RESET_REASONS, 0)  # by reason (params.RESET_REASONS)
        self.gps_vel_us: int | None = None  # [µs] last accepted GPS velocity
        self.gps_accel_ned: Vec3 = ZERO3  # [m/s²] GPS-derived kinematic acceleration, NED (low-passed)
        self.height_ref_m: float | None = None  # [m] AMSL (ISA) barometric height of local z = 0

    @property
    def aligning(self) -> bool:
        """True while the attitude is initialised and still on its still-vehicle alignment gains."""
        return self.att.initialised and self.att.aligning

    def accel_aid_ned(self, t_us: int) -> Vec3:
        """The kinematic acceleration [m/s², NED] to predict the specific force with at t_us [µs]: the GPS-derived
        one while the GPS velocity is fresh (within gps_timeout_us), else zero."""
        v = self.gps_vel_us
        if v is not None and t_us - v <= self.params.gps_timeout_us:
            return self.gps_accel_ned
        return ZERO3


def norm3(v: Vec3) -> float:
    """Euclidean norm of a 3-vector."""
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
