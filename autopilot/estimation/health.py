"""Health of the estimate: freshness, attitude convergence, and the flags of
:class:`~autopilot.core.cycle.EstimatorHealth`.

* A sensor is fresh while its last sample (or last accepted measurement) is at most its timeout old.
* The attitude has converged after att_converge_s of accelerometer corrections with a low-passed tilt residual and
  a fresh heading residual both below att_residual_ok_rad; it loses convergence after att_converge_s of tilt
  residual above att_residual_fail_rad.
* attitude_ok, height_ok and position_ok need the attitude initialised and the IMU fresh besides their own aiding
  (converged attitude, an accepted barometer height, an accepted GPS position); each sensor's own flag (mag_ok,
  baro_ok, gps_ok) is decided by its fusion model.
* height_ok and position_ok also need the attitude to have converged once since it was initialised (``aligned``,
  latched), as PX4's EKF2 fuses height and GPS only after its tilt and yaw alignment: a vehicle never reports a
  valid position, and so never sets home or the GPS health bit, while arming would still be refused for an
  unconverged attitude (docs/mavlink.md, SYS_STATUS). A later loss of convergence in flight clears attitude_ok alone.

Pure: no I/O, no clock (the caller passes times), no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from autopilot.core.cycle import EstimatorHealth


def fresh(t_us: int | None, now_us: int, timeout_us: int) -> bool:
    """True when t_us [µs] is known and at most timeout_us [µs] before now_us [µs]."""
    return t_us is not None and now_us - t_us <= timeout_us


class AttitudeConvergence:
    """Whether the attitude filter has converged, from its residuals (see the module docstring).

    ok_rad [rad] residual below which a correction counts as good, fail_rad [rad] above which it counts as bad,
    converge_s [s] how long either must last.
    """

    __slots__ = ("ok_rad", "fail_rad", "converge_s", "converged", "aligned", "_good_s", "_bad_s")

    def __init__(self, *, ok_rad: float, fail_rad: float, converge_s: float) -> None:
        self.ok_rad, self.fail_rad, self.converge_s = ok_rad, fail_rad, converge_s
        self.reset()

    def reset(self) -> None:
        """Not converged, not aligned; both timers at zero."""
        self.converged = False
        self.aligned = False  # converged at least once since the reset (latched)
        self._good_s = 0.0  # [s] of good corrections in a row (while not yet converged)
        self._bad_s = 0.0  # [s] of bad corrections in a row

    def update(self, dt: float, tilt_residual_rad: float, heading_residual_rad: float, heading_fresh: bool) -> None:
        """One accelerometer correction covering dt [s], with the low-passed tilt residual [rad] (≥ 0), the
        low-passed heading residual [rad] (signed) and whether the heading was corrected recently."""
        ok = self.ok_rad
        if tilt_residual_rad < ok and heading_fresh and abs(heading_residual_rad) < ok:
            self._good_s += dt
            if self._good_s >= self.converge_s:
                self.converged = True
                self.aligned = True
        elif not self.converged:
            self._good_s = 0.0
        if tilt_residual_rad > self.fail_rad:
            self._bad_s += dt
            if self._bad_s >= self.converge_s:
                self.converged = False
                self._good_s = 0.0
        else:
            self._bad_s = 0.0


def estimator_health(*, initialised: bool, converged: bool, aligned: bool, imu_ok: bool, mag_ok: bool,
                     baro_ok: bool, gps_ok: bool, height_valid: bool, position_valid: bool) -> EstimatorHealth:
    """The health flags from the sensors' own flags and the state's validity.

    initialised: the attitude is initialised; converged, aligned: :class:`AttitudeConvergence` says so; height_valid: a
    height reference exists and a barometer height was accepted recently; position_valid: a local origin exists and
    a GPS position was accepted recently.
    """
    return EstimatorHealth(imu_ok=imu_ok, mag_ok=mag_ok, baro_ok=baro_ok, gps_ok=gps_ok,
                           attitude_ok=initialised and converged and imu_ok,
                           height_ok=height_valid and initialised and aligned and imu_ok,
                           position_ok=position_valid and initialised and aligned and imu_ok)
