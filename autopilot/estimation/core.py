"""The estimator's core: the state every fusion model reads and corrects (Crazyflie's ``kalman_core``; the models
are the ``fuse_*`` modules, its ``mm_*.c``).

It owns the attitude state (:class:`~autopilot.estimation.attitude.AttitudeState`), the position filters
(:class:`~autopilot.estimation.position.PositionFilter`), the rejection and reset counters, the still-vehicle
averages taken before initialisation, and the few facts one sensor's model hands to another:

* the integral of the measured specific force in NED, R̂ f, over the last second (written by
  :mod:`~autopilot.estimation.fuse_imu`), and the tilt error that :mod:`~autopilot.estimation.fuse_gps` finds by
  comparing its mean over each GPS velocity interval with the GPS velocity change over the same (delayed)
  interval (read back by :mod:`~autopilot.estimation.fuse_imu` as its accelerometer correction while GPS
  velocity is fresh);
* the barometric height reference (written by :mod:`~autopilot.estimation.fuse_baro`; the GPS vertical velocity is
  fused only once it exists).

Everything else a model keeps (sample times, reject timers, residuals) is its own. Pure: no I/O, no clock, no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from collections import deque
from typing import Final

from autopilot.core.rotation import Vec3
from autopilot.estimation.attitude import AttitudeState
from autopilot.estimation.params import REJECT_REASONS, RESET_REASONS, EstimatorParams
from autopilot.estimation.position import PositionFilter

ZERO3: Vec3 = (0.0, 0.0, 0.0)
SF_HISTORY_US: Final = 1_000_000  # [µs] depth of the specific-force integral (GPS delay + two GPS intervals fit)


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

    __slots__ = ("params", "att", "pos", "rejected", "resets", "still", "gps_vel_us", "gps_tilt_err_ned",
                 "height_ref_m", "sf_hist", "_sf_sum", "clip_us", "baro_hgt_us", "gps_hgt_us", "baro_fault")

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
        self.gps_tilt_err_ned: Vec3 | None = None  # [rad] f̂_imu × f̂_gps over the last GPS interval (NED)
        self.height_ref_m: float | None = None  # [m] AMSL (ISA) barometric height of local z = 0
        self.baro_hgt_us: int | None = None  # [µs] last barometric height accepted (BaroFusion)
        self.gps_hgt_us: int | None = None  # [µs] last GPS height within its gate (GpsFusion)
        self.baro_fault = False  # the GPS height disagrees with the barometer: it is not fused (GpsFusion sets it)
        self.sf_hist: deque[tuple[int, float, float, float]] = deque()  # (t [µs], ∫R̂f dt [m/s, NED])
        self._sf_sum = [0.0, 0.0, 0.0]
        self.clip_us: int | None = None  # [µs] the last accelerometer sample at its range (a touchdown, a crash)

    def add_specific_force(self, t_us: int, sf_ned: Vec3, dt_s: float) -> None:
        """Integrate the measured specific force R̂ f [m/s², NED] of the IMU step ending at t_us [µs]."""
        c = self._sf_sum
        c[0] += sf_ned[0] * dt_s
        c[1] += sf_ned[1] * dt_s
        c[2] += sf_ned[2] * dt_s
        h = self.sf_hist
        h.append((t_us, c[0], c[1], c[2]))
        while h[0][0] < t_us - SF_HISTORY_US:
            h.popleft()

    def _sf_integral_at(self, t_us: int) -> Vec3 | None:
        h = self.sf_hist
        if not h or t_us < h[0][0] or t_us > h[-1][0]:
            return None
        lo, hi = 0, len(h) - 1
        while hi - lo > 1:  # the last sample at or before t_us
            mid = (lo + hi) // 2
            if h[mid][0] <= t_us:
                lo = mid
            else:
                hi = mid
        a, b = h[lo], h[hi]
        w = (t_us - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 0.0
        return (a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]), a[3] + w * (b[3] - a[3]))

    def mean_specific_force_ned(self, t0_us: int, t1_us: int) -> Vec3 | None:
        """[m/s², NED] mean of R̂ f over [t0_us, t1_us], or None when the history does not cover it."""
        a, b = self._sf_integral_at(t0_us), self._sf_integral_at(t1_us)
        if a is None or b is None or t1_us <= t0_us:
            return None
        k = 1e6 / (t1_us - t0_us)
        return ((b[0] - a[0]) * k, (b[1] - a[1]) * k, (b[2] - a[2]) * k)

    @property
    def aligning(self) -> bool:
        """True while the attitude is initialised and still on its still-vehicle alignment gains."""
        return self.att.initialised and self.att.aligning

    def gps_tilt_error_ned(self, t_us: int) -> Vec3 | None:
        """The GPS-aided tilt error [rad, NED] while the GPS velocity is fresh at t_us [µs] (within
        gps_timeout_us), else None (the accelerometer is then compared with gravity alone)."""
        v = self.gps_vel_us
        if v is not None and t_us - v <= self.params.gps_timeout_us:
            return self.gps_tilt_err_ned
        return None


def norm3(v: Vec3) -> float:
    """Euclidean norm of a 3-vector."""
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
