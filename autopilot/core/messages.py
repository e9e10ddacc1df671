"""Typed samples and topics inside the autopilot (the MAVLink codec converts wire units into these once).

Every field carries its unit and frame. Times are integer microseconds of the autopilot clock, which in lockstep
is HIL_SENSOR ``time_usec``.
"""
from __future__ import annotations

from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class ImuSample(NamedTuple):
    time_us: int  # [µs] sample time
    accel_frd: Vec3  # [m/s²] specific force, body FRD
    gyro_frd: Vec3  # [rad/s] angular rate, body FRD (not bias-corrected)


class MagSample(NamedTuple):
    time_us: int  # [µs]
    field_frd_gauss: Vec3  # [gauss] magnetic field, body FRD


class BaroSample(NamedTuple):
    time_us: int  # [µs]
    pressure_pa: float  # [Pa] static pressure
    temperature_degc: float  # [°C]


class GpsSample(NamedTuple):
    time_us: int  # [µs] autopilot time of arrival (the measurement is older by the receiver latency)
    lat_deg: float  # [deg] WGS84
    lon_deg: float  # [deg]
    alt_m: float  # [m] AMSL
    vel_ned: Vec3  # [m/s] NED
    eph_m: float  # [m] horizontal accuracy
    epv_m: float  # [m] vertical accuracy
    fix_type: int  # 0-1 none, 2 2D, 3 3D
    satellites: int


class EstimatorHealth(NamedTuple):
    imu_ok: bool  # IMU samples fresh
    mag_ok: bool  # magnetometer fresh and consistent
    baro_ok: bool  # barometer fresh, innovations within the gate
    gps_ok: bool  # 3D fix, fresh, accurate enough, innovations within the gate
    attitude_ok: bool  # attitude converged
    height_ok: bool  # vertical position/velocity valid
    position_ok: bool  # horizontal position/velocity valid (needs GPS)

    @property
    def all_ok(self) -> bool:
        return (self.imu_ok and self.mag_ok and self.baro_ok and self.gps_ok and self.attitude_ok
                and self.height_ok and self.position_ok)


class StateEstimate(NamedTuple):
    time_us: int  # [µs]
    pos_ned: Vec3  # [m] relative to the local origin (where the estimator started, on the ground), NED
    vel_ned: Vec3  # [m/s] NED
    q_ned_frd: Quat  # attitude [w, x, y, z]
    omega_frd: Vec3  # [rad/s] bias-corrected body rate, FRD
    gyro_bias_frd: Vec3  # [rad/s] estimated gyro bias
    accel_ned: Vec3  # [m/s²] estimated kinematic acceleration, NED
    origin_lat_deg: float  # [deg] local origin (NaN until the first good GPS fix)
    origin_lon_deg: float  # [deg]
    origin_alt_m: float  # [m] AMSL of the origin (NaN until known)
    health: EstimatorHealth
