"""The state estimator: one core and one fusion model per sensor, behind push / estimate.

Samples are pushed as they arrive (any order between sensors, each sensor's time strictly increasing);
:meth:`Estimator.estimate` returns the state after the last IMU sample and the health at the caller's time.

* :class:`~autopilot.estimation.core.EstimatorCore`: the shared state (attitude, position filters, counters).
* IMU (every sample, :mod:`~autopilot.estimation.fuse_imu`): attitude correction from the accelerometer and
  propagation with the gyro, then the kinematic acceleration a = R f + g e3 drives the position filters.
* Magnetometer (:mod:`~autopilot.estimation.fuse_mag`): heading correction about NED down (never tilts roll/pitch);
  initialises the attitude from the still-vehicle averages.
* Barometer (:mod:`~autopilot.estimation.fuse_baro`): ISA altitude; the height reference, then the vertical
  correction.
* GPS (:mod:`~autopilot.estimation.fuse_gps`): the local origin, then horizontal position and velocity and the
  vertical velocity against the estimate at arrival − gps_delay_s, and the GPS-derived acceleration the IMU model
  uses.
* Health (:mod:`~autopilot.estimation.health`): freshness, attitude convergence, the flags.

Innovations beyond gate_sigma σ are rejected and counted in :attr:`Estimator.rejected` (by reason). A channel
whose innovations stay rejected for reject_reset_s, or whose aiding resumes after a timeout, is reset to the
measurement (counted in :attr:`Estimator.resets`). Samples with non-increasing time or non-finite values are
ignored and counted. Pure: no I/O, no clock (the caller passes times), no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.core.cycle import BaroSample, ImuSample, MagSample, VehicleEstimate
from autopilot.core.topics import GpsSample
from autopilot.estimation.core import EstimatorCore
from autopilot.estimation.fuse_baro import BaroFusion
from autopilot.estimation.fuse_gps import GpsFusion
from autopilot.estimation.fuse_imu import ImuFusion
from autopilot.estimation.fuse_mag import MagFusion
from autopilot.estimation.health import AttitudeConvergence, estimator_health
from autopilot.estimation.params import EstimatorParams

__all__ = ["Estimator", "EstimatorParams"]


class Estimator:
    """Attitude, velocity and position of the vehicle from IMU, magnetometer, barometer and GPS samples."""

    def __init__(self, params: EstimatorParams | None = None) -> None:
        p = (params or EstimatorParams()).validate()
        self.params = p
        core = self._core = EstimatorCore(p)
        self._imu = ImuFusion(core)
        self._mag = MagFusion(core)
        self._baro = BaroFusion(core)
        self._gps = GpsFusion(core)
        self._convergence = AttitudeConvergence(ok_rad=p.att_residual_ok_rad, fail_rad=p.att_residual_fail_rad,
                                                converge_s=p.att_converge_s)
        self.reset()

    def reset(self) -> None:
        """Forget everything (states, origin, references, counters): as freshly constructed."""
        self._core.reset()
        for model in (self._imu, self._mag, self._baro, self._gps, self._convergence):
            model.reset()

    @property
    def aligning(self) -> bool:
        """True while the attitude filter runs on its still-vehicle alignment gains."""
        return self._core.aligning

    @property
    def rejected(self) -> dict[str, int]:
        """Ignored samples and rejected measurements by reason (a copy; keys params.REJECT_REASONS)."""
        return dict(self._core.rejected)

    @property
    def resets(self) -> dict[str, int]:
        """State resets by reason (a copy; keys params.RESET_REASONS)."""
        return dict(self._core.resets)

    def push_imu(self, s: ImuSample) -> None:
        """One IMU sample: accelerometer correction, gyro propagation, position prediction, convergence."""
        imu = self._imu
        dt = imu.fuse(s)
        if dt is not None and imu.acc_used:
            mag = self._mag
            self._convergence.update(dt, imu.acc_residual, mag.heading_residual, mag.heading_fresh(s.time_us))

    def push_mag(self, s: MagSample) -> None:
        """One magnetometer sample: initialises the attitude or corrects the heading."""
        self._mag.fuse(s)

    def push_baro(self, s: BaroSample) -> None:
        """One barometer sample: builds the height reference, then corrects the vertical filter."""
        self._baro.fuse(s)

    def push_gps(self, s: GpsSample) -> None:
        """One GPS fix (arrival time s.time_us; it measures the vehicle gps_delay_s earlier)."""
        self._gps.fuse(s)

    def realign(self) -> None:
        """A sensor calibration changed what the samples mean: the attitude starts over from the still vehicle,
        as at start-up (position, origin and counters stay)."""
        self._core.att.reset()
        self._core.still.clear()
        self._convergence.reset()

    def set_gyro_bias(self, bias_frd: tuple[float, float, float]) -> None:
        """A gyro calibration's result [rad/s, FRD]: the bias estimate starts from it (if the attitude exists)."""
        att = self._core.att
        if att.initialised:
            att.set_bias(*bias_frd)

    def estimate(self, now_us: int) -> VehicleEstimate:
        """The state after the last IMU sample (time_us is that sample's time) and the health at now_us [µs]."""
        core, imu, gps = self._core, self._imu, self._gps
        att, pos = core.att, core.pos
        health = estimator_health(initialised=att.initialised, converged=self._convergence.converged,
                                  aligned=self._convergence.aligned,
                                  imu_ok=imu.ok(now_us), mag_ok=self._mag.ok(now_us), baro_ok=self._baro.ok(now_us),
                                  gps_ok=gps.ok(now_us),
                                  height_valid=self._baro.height_valid(now_us) or gps.height_valid(now_us),
                                  position_valid=gps.position_valid(now_us))
        o = gps.origin
        pp, vv = pos.p, pos.v
        return VehicleEstimate(time_us=imu.imu_us if imu.imu_us is not None else now_us,
                               pos_ned=(pp[0], pp[1], pp[2]), vel_ned=(vv[0], vv[1], vv[2]), q_ned_frd=att.q,
                               omega_frd=imu.omega_frd, gyro_bias_frd=att.bias, accel_ned=pos.accel_ned,
                               origin_lat_deg=o.lat0_deg if o is not None else math.nan,
                               origin_lon_deg=o.lon0_deg if o is not None else math.nan,
                               origin_alt_m=gps.origin_alt_m if o is not None else math.nan, health=health)
