"""Sensor, estimator and actuator telemetry (pure): HIGHRES_IMU, SCALED_PRESSURE, VFR_HUD, ODOMETRY, ALTITUDE,
ATTITUDE_TARGET, ESTIMATOR_STATUS, VIBRATION, SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS, WIND_COV, RC_CHANNELS, with
PX4's fields and units (docs/mavlink.md §5). Builders read one VehicleSnapshot and return None when there is nothing
to say yet (no sample, no estimate, not flying for the controller's messages).

Decisions where PX4's own source differs from this vehicle:
* SERVO_OUTPUT_RAW / ACTUATOR_OUTPUT_STATUS: outputs 1–3 are the rotors as PWM [µs] 1000 + 1000 ω/ω_max (900 when
  disarmed, PX4's PWM_MAIN_DIS), output 4 the tail servo 1500 + 500 α/α_max; ACTUATOR_OUTPUT_STATUS carries the same
  four values as floats (active = 4).
* VFR_HUD airspeed: there is no airspeed sensor; PX4 then sends the ground speed minus the wind estimate's
  projection — here the speed relative to the estimated wind (the ground speed when there is none).
* ESTIMATOR_STATUS: the flags come from the estimator's health; the test ratios are not computed (0), the accuracies
  are the GPS eph/epv.
"""
from __future__ import annotations

import math
from typing import Any, Callable

from pymavlink.dialects.v20 import development as m

from autopilot.core.rotation import quat_from_euler, rotate_ned_to_frd, yaw_from_quat
from autopilot.mavlink.manual import rc_channels as rc_channels_of
from autopilot.mavlink.manual import rc_frame_message
from autopilot.vehicle.snapshot import VehicleSnapshot

NAN = math.nan
PWM_DISARMED = 900  # [µs] PX4's PWM_MAIN_DIS default
P0_PA, T0_K, LAPSE_K_M, G0, R_AIR = 101325.0, 288.15, 0.0065, 9.80665, 287.053  # ISA sea level


def _usec(v: VehicleSnapshot) -> int:
    return max(v.time_us, 0)


def _boot_ms(v: VehicleSnapshot) -> int:
    return _usec(v) // 1000 & 0xFFFFFFFF


def isa_altitude_m(pressure_pa: float) -> float:
    """[m] ISA pressure altitude of a static pressure [Pa] (the barometric altitude PX4 reports)."""
    return T0_K / LAPSE_K_M * (1.0 - (pressure_pa / P0_PA) ** (LAPSE_K_M * R_AIR / G0))


def _alt_amsl(v: VehicleSnapshot) -> float:
    e = v.estimate
    if e is None or not math.isfinite(e.origin_alt_m):
        return NAN
    return e.origin_alt_m - e.pos_ned[2]


def highres_imu(v: VehicleSnapshot):
    i, mg, b = v.imu, v.mag, v.baro
    if i is None:
        return None
    fields = 0b111111  # accelerometer and gyro
    mag = (NAN, NAN, NAN)
    if mg is not None:
        mag, fields = mg.field_frd_gauss, fields | 0b111000000
    press, alt, temp = NAN, NAN, NAN
    if b is not None:
        press, alt, temp = b.pressure_pa / 100.0, isa_altitude_m(b.pressure_pa), b.temperature_degc
        fields |= (1 << 9) | (1 << 11) | (1 << 12)  # abs pressure, pressure altitude, temperature
    return m.MAVLink_highres_imu_message(i.time_us, *i.accel_frd, *i.gyro_frd, *mag, press, 0.0, alt, temp, fields, 0)


def scaled_pressure(v: VehicleSnapshot):
    b = v.baro
    if b is None:
        return None
    return m.MAVLink_scaled_pressure_message(_boot_ms(v), b.pressure_pa / 100.0, 0.0, round(b.temperature_degc * 100),
                                             0)


def vfr_hud(v: VehicleSnapshot):
    e = v.estimate
    if e is None:
        return None
    vn, ve, vd = e.vel_ned
    w = v.wind_ned or (0.0, 0.0, 0.0)
    heading = math.degrees(yaw_from_quat(e.q_ned_frd)) % 360.0
    thr = 0
    if v.flight is not None and v.limits is not None:
        thr = round(100.0 * min(max(v.flight.thrust_demand / v.limits.thrust_max_n, 0.0), 1.0))
    return m.MAVLink_vfr_hud_message(math.hypot(vn - w[0], ve - w[1]), math.hypot(vn, ve), round(heading) % 360, thr,
                                     _alt_amsl(v), -vd)


def odometry(v: VehicleSnapshot):
    """Pose in MAV_FRAME_LOCAL_NED, velocity in the body frame (child MAV_FRAME_BODY_FRD), as PX4 sends it."""
    e = v.estimate
    if e is None:
        return None
    vel_frd = rotate_ned_to_frd(e.q_ned_frd, e.vel_ned)
    cov = [NAN] + [0.0] * 20  # first element NaN: covariance unknown (MAVLink convention)
    return m.MAVLink_odometry_message(_usec(v), m.MAV_FRAME_LOCAL_NED, m.MAV_FRAME_BODY_FRD, *e.pos_ned,
                                      list(e.q_ned_frd), *vel_frd, *e.omega_frd, cov, cov, 0,
                                      m.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100 if e.health.position_ok else 0)


def altitude(v: VehicleSnapshot):
    e = v.estimate
    if e is None:
        return None
    mono = isa_altitude_m(v.baro.pressure_pa) if v.baro is not None else NAN
    rel = v.home_ned[2] - e.pos_ned[2] if v.home is not None else NAN
    return m.MAVLink_altitude_message(_usec(v), mono, _alt_amsl(v), -e.pos_ned[2], rel, NAN, NAN)


def attitude_target(v: VehicleSnapshot):
    f = v.flight
    if f is None or v.limits is None:
        return None
    q = quat_from_euler(*f.eta_ref)
    thrust = min(max(f.thrust_demand / v.limits.thrust_max_n, 0.0), 1.0)
    mask = (m.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | m.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
            | m.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
    return m.MAVLink_attitude_target_message(_boot_ms(v), mask, list(q), NAN, NAN, NAN, thrust)


def estimator_status(v: VehicleSnapshot):
    e = v.estimate
    if e is None:
        return None
    h = e.health
    flags = 0
    if h.attitude_ok:
        flags |= m.ESTIMATOR_ATTITUDE
    if h.position_ok:
        flags |= (m.ESTIMATOR_VELOCITY_HORIZ | m.ESTIMATOR_POS_HORIZ_REL | m.ESTIMATOR_POS_HORIZ_ABS
                  | m.ESTIMATOR_PRED_POS_HORIZ_REL | m.ESTIMATOR_PRED_POS_HORIZ_ABS)
    if h.height_ok:
        flags |= m.ESTIMATOR_VELOCITY_VERT | m.ESTIMATOR_POS_VERT_ABS
    if not h.position_ok and h.attitude_ok:
        flags |= m.ESTIMATOR_CONST_POS_MODE
    g = v.gps
    eph, epv = (g.eph_m, g.epv_m) if g is not None else (NAN, NAN)
    return m.MAVLink_estimator_status_message(_usec(v), flags, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, eph, epv)


def vibration(v: VehicleSnapshot):
    if v.imu is None:
        return None
    c = v.clipping
    return m.MAVLink_vibration_message(_usec(v), *v.vibration, c[0] & 0xFFFFFFFF, c[1] & 0xFFFFFFFF,
                                       c[2] & 0xFFFFFFFF)


def _outputs(v: VehicleSnapshot) -> list[int] | None:
    lim = v.limits
    if lim is None:
        return None
    f = v.flight
    if f is None:  # disarmed (or no output yet): motors at the disarmed PWM, servo centred
        return [PWM_DISARMED] * 3 + [1500]
    rot = [round(1000 + 1000 * min(max(w / lim.omega_max, 0.0), 1.0)) for w in f.rotor_speed_cmd]
    return rot + [round(1500 + 500 * min(max(f.tilt_cmd / lim.tilt_max, -1.0), 1.0))]


def servo_output_raw(v: VehicleSnapshot):
    out = _outputs(v)
    if out is None:
        return None
    return m.MAVLink_servo_output_raw_message(_usec(v) & 0xFFFFFFFF, 0, *out, 0, 0, 0, 0, *([0] * 8))


def actuator_output_status(v: VehicleSnapshot):
    out = _outputs(v)
    if out is None:
        return None
    return m.MAVLink_actuator_output_status_message(_usec(v), len(out), [float(x) for x in out] + [0.0] * 28)


def wind_cov(v: VehicleSnapshot):
    w = v.wind_ned
    if w is None:
        return None
    return m.MAVLink_wind_cov_message(_usec(v), w[0], w[1], w[2], NAN, NAN, _alt_amsl(v), NAN, NAN)


def gps_global_origin(v: VehicleSnapshot):
    """GPS_GLOBAL_ORIGIN: where the local NED frame's origin is (degE7, mm AMSL), once the estimator has one."""
    e = v.estimate
    if e is None or not math.isfinite(e.origin_lat_deg + e.origin_lon_deg + e.origin_alt_m):
        return None
    return m.MAVLink_gps_global_origin_message(round(e.origin_lat_deg * 1e7), round(e.origin_lon_deg * 1e7),
                                               round(e.origin_alt_m * 1000), _usec(v))


RC_FRESH_US = 1_000_000  # [µs] the receiver's last frame is shown this long (then the MAVLink sticks, if any)


def rc_channels(v: VehicleSnapshot):
    """The RC receiver's channels as it sends them (PX4); without a receiver, the MAVLink sticks as channels 1-4."""
    rc = v.rc
    if rc is not None and v.time_us - rc.time_us < RC_FRESH_US:
        return rc_frame_message(rc, _boot_ms(v))
    return rc_channels_of(v.manual, _boot_ms(v)) if v.manual is not None else None


def system_time(v: VehicleSnapshot, unix_us: int):
    """SYSTEM_TIME: the wall clock [µs since 1970] the I/O shell read, and the vehicle's time since boot."""
    return m.MAVLink_system_time_message(unix_us, _boot_ms(v))


def timesync_request(v: VehicleSnapshot):
    """A TIMESYNC request (tc1 = 0, ts1 = our time [ns]) as PX4 streams it to companions."""
    return m.MAVLink_timesync_message(0, _usec(v) * 1000)


def timesync_reply(v: VehicleSnapshot, ts1: int):
    """The answer to a peer's TIMESYNC request: tc1 = our time [ns], ts1 echoed."""
    return m.MAVLink_timesync_message(_usec(v) * 1000, ts1)


BUILDERS: dict[int, Callable[..., Any]] = {
    m.MAVLINK_MSG_ID_HIGHRES_IMU: highres_imu,
    m.MAVLINK_MSG_ID_SCALED_PRESSURE: scaled_pressure,
    m.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    m.MAVLINK_MSG_ID_ODOMETRY: odometry,
    m.MAVLINK_MSG_ID_ALTITUDE: altitude,
    m.MAVLINK_MSG_ID_ATTITUDE_TARGET: attitude_target,
    m.MAVLINK_MSG_ID_ESTIMATOR_STATUS: estimator_status,
    m.MAVLINK_MSG_ID_VIBRATION: vibration,
    m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: servo_output_raw,
    m.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: actuator_output_status,
    m.MAVLINK_MSG_ID_WIND_COV: wind_cov,
    m.MAVLINK_MSG_ID_RC_CHANNELS: rc_channels,
    m.MAVLINK_MSG_ID_TIMESYNC: timesync_request,
    m.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: gps_global_origin,
}
