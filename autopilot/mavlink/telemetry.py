"""Telemetry to ground stations: message builders from the vehicle's state and a stream scheduler. Pure.

Rates are in wall-clock time (links to people are wall-clock); SET_MESSAGE_INTERVAL / REQUEST_MESSAGE change them.
SYS_STATUS bits come from the estimator's real health and the pre-arm checks, never constants. Every builder reads
one ``VehicleSnapshot`` (the vehicle's only view for telemetry) and returns a message, or None when there is
nothing to say yet.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as m

from typing import NamedTuple

from autopilot.core.geo import FlatEarth
from autopilot.core.rotation import euler_from_quat
from autopilot.core.topics import Mode
from autopilot.mavlink import modes
from autopilot.mavlink import streams_nav, streams_sensors
from autopilot.vehicle.snapshot import VehicleSnapshot


class LinkIdentity(NamedTuple):
    """How the vehicle presents itself (fixed for a run)."""

    px4: bool  # HEARTBEAT autopilot PX4 (else GENERIC with ArduCopter mode numbers, mavlink/modes.py)
    battery_min: float  # [-] COM_ARM_BAT_MIN: the battery counts as healthy at or above it

S = m  # MAV_SYS_STATUS_* flags
SENSORS = (S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL | S.MAV_SYS_STATUS_SENSOR_3D_MAG
           | S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | S.MAV_SYS_STATUS_SENSOR_GPS
           | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_SENSOR_BATTERY
           | S.MAV_SYS_STATUS_PREARM_CHECK)

M = m
# Stream rates [Hz] per link profile, PX4's (mavlink_main.cpp, configure_streams_to_default): "normal" for ground
# stations (14550), "onboard" for companion computers and the API port (14540). 0 = only on request.
PROFILES: dict[str, dict[int, float]] = {
    "normal": {
        M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0, M.MAVLINK_MSG_ID_ATTITUDE: 15.0,
        M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 0.0, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
        M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0, M.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0, M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
        M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5, M.MAVLINK_MSG_ID_DEBUG_VECT: 1.0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: 0.0,
        M.MAVLINK_MSG_ID_ALTITUDE: 1.0, M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 2.0, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 0.5,
        M.MAVLINK_MSG_ID_RC_CHANNELS: 5.0, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 1.0, M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
        M.MAVLINK_MSG_ID_VIBRATION: 0.1, M.MAVLINK_MSG_ID_WIND_COV: 0.5, M.MAVLINK_MSG_ID_SCALED_PRESSURE: 1.0,
        M.MAVLINK_MSG_ID_HIGHRES_IMU: 0.0, M.MAVLINK_MSG_ID_ODOMETRY: 0.0, M.MAVLINK_MSG_ID_SYSTEM_TIME: 0.0,
        M.MAVLINK_MSG_ID_TIMESYNC: 0.0, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 0.0,
        M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 1.5, M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
        M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: 1.0,
        M.MAVLINK_MSG_ID_CURRENT_MODE: 0.5, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 0.1,
        M.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR: 0.3,
    },
    "onboard": {
        M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 5.0, M.MAVLINK_MSG_ID_ATTITUDE: 100.0,
        M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
        M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0, M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0, M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
        M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5, M.MAVLINK_MSG_ID_DEBUG_VECT: 10.0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: 0.0,
        M.MAVLINK_MSG_ID_ALTITUDE: 10.0, M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 10.0, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,
        M.MAVLINK_MSG_ID_RC_CHANNELS: 20.0, M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10.0, M.MAVLINK_MSG_ID_VFR_HUD: 10.0,
        M.MAVLINK_MSG_ID_VIBRATION: 0.5, M.MAVLINK_MSG_ID_WIND_COV: 10.0, M.MAVLINK_MSG_ID_SCALED_PRESSURE: 0.0,
        M.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0, M.MAVLINK_MSG_ID_ODOMETRY: 30.0, M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
        M.MAVLINK_MSG_ID_TIMESYNC: 10.0, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 0.0,
        M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 10.0, M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
        M.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: 10.0,
        M.MAVLINK_MSG_ID_CURRENT_MODE: 0.5, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
        M.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR: 0.3,
    },
}
DEFAULT_RATES_HZ = PROFILES["normal"]


class StreamScheduler:
    """Which messages are due at a wall time on one link; intervals changeable per message id (PX4: per link)."""

    def __init__(self, profile: str = "normal") -> None:
        if profile not in PROFILES:
            raise ValueError(f"stream profile {profile!r}: expected one of {', '.join(PROFILES)}")
        self.defaults = PROFILES[profile]
        self.interval_s = {mid: (1.0 / hz if hz > 0 else 0.0) for mid, hz in self.defaults.items()}
        self._next = {mid: 0.0 for mid in self.interval_s}

    def supported(self, msg_id: int) -> bool:
        return msg_id in self.interval_s

    def set_interval_us(self, msg_id: int, interval_us: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: −1 disables, 0 restores the default, > 0 sets [µs]."""
        if interval_us == 0:
            hz = self.defaults[msg_id]
            self.interval_s[msg_id] = 1.0 / hz if hz > 0 else 0.0
        elif interval_us < 0:
            self.interval_s[msg_id] = 0.0
        else:
            self.interval_s[msg_id] = max(interval_us * 1e-6, 0.005)  # at most 200 Hz
        self._next[msg_id] = 0.0

    def due(self, now_s: float) -> list[int]:
        out = []
        for mid, iv in self.interval_s.items():
            if iv > 0.0 and now_s >= self._next[mid]:
                out.append(mid)
                nxt = self._next[mid] + iv
                self._next[mid] = nxt if nxt > now_s else now_s + iv
        return out


def heartbeat(v: VehicleSnapshot, ident: LinkIdentity):
    """PX4's HEARTBEAT: custom mode main << 16 | sub << 24, the mode's base_mode flags, HIL, armed."""
    base = modes.base_mode(v.mode, v.armed) | m.MAV_MODE_FLAG_HIL_ENABLED
    if v.crashed:
        status = m.MAV_STATE_FLIGHT_TERMINATION
    elif v.failsafe >= 2:  # a failsafe action (hold, return, land) is in force
        status = m.MAV_STATE_CRITICAL
    elif v.armed:
        status = m.MAV_STATE_ACTIVE
    else:
        status = m.MAV_STATE_STANDBY if v.estimate is not None else m.MAV_STATE_BOOT
    ap = m.MAV_AUTOPILOT_PX4 if ident.px4 else m.MAV_AUTOPILOT_GENERIC
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_TRICOPTER, ap, base, modes.custom_mode(v.mode, ident.px4), status, 3)


def sys_status(v: VehicleSnapshot, ident: LinkIdentity):
    est = v.estimate
    health = 0
    if est is not None:
        h = est.health
        if h.imu_ok and h.attitude_ok:  # like PX4: the gyro counts as healthy once its bias is estimated
            health |= S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        if h.mag_ok:
            health |= S.MAV_SYS_STATUS_SENSOR_3D_MAG
        if h.baro_ok:
            health |= S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        if h.gps_ok and h.position_ok:
            health |= S.MAV_SYS_STATUS_SENSOR_GPS
        if h.attitude_ok:
            health |= S.MAV_SYS_STATUS_AHRS
        if not v.crashed and v.controller_faults == 0:
            health |= (S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                       | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
                       | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
    present = SENSORS
    if v.fence_enabled:  # present/enabled: a fence is configured; health: it is not breached (MAVProxy says
        present |= S.MAV_SYS_STATUS_GEOFENCE  # "fence breach" when health drops, so it is set without a fence too)
    if not v.fence_breach:
        health |= S.MAV_SYS_STATUS_GEOFENCE
    b = v.battery
    if b is not None and b.remaining >= ident.battery_min:
        health |= S.MAV_SYS_STATUS_SENSOR_BATTERY
    if not v.prearm_failures:
        health |= S.MAV_SYS_STATUS_PREARM_CHECK
    volt = round(b.voltage_v * 1000) if b is not None else 65535
    cur = round(b.current_a * 100) if b is not None else -1
    rem = round(b.remaining * 100) if b is not None else -1
    return m.MAVLink_sys_status_message(present, present, health, 0, volt, cur, rem, 0, 0, 0, 0, 0, 0)


def _boot_ms(v: VehicleSnapshot) -> int:
    return max(v.time_us, 0) // 1000 & 0xFFFFFFFF


def attitude(v):
    est = v.estimate
    r, p, y = euler_from_quat(est.q_ned_frd)
    w = est.omega_frd
    return m.MAVLink_attitude_message(_boot_ms(v), r, p, y, w[0], w[1], w[2])


def attitude_quaternion(v):
    est = v.estimate
    q, w = est.q_ned_frd, est.omega_frd
    return m.MAVLink_attitude_quaternion_message(_boot_ms(v), q[0], q[1], q[2], q[3], w[0], w[1], w[2])


def global_position_int(v):
    est = v.estimate
    if not math.isfinite(est.origin_lat_deg):
        return None
    lat, lon = FlatEarth(est.origin_lat_deg, est.origin_lon_deg).to_geodetic(est.pos_ned[0], est.pos_ned[1])
    alt = est.origin_alt_m - est.pos_ned[2]
    home_alt = v.home[2] if v.home is not None else est.origin_alt_m
    yaw = euler_from_quat(est.q_ned_frd)[2]
    vn, ve, vd = est.vel_ned
    return m.MAVLink_global_position_int_message(
        _boot_ms(v), round(lat * 1e7), round(lon * 1e7), round(alt * 1000), round((alt - home_alt) * 1000),
        _i16(vn * 100), _i16(ve * 100), _i16(vd * 100), round(math.degrees(yaw) % 360 * 100) % 36000)


def local_position_ned(v):
    est = v.estimate
    p, vel = est.pos_ned, est.vel_ned
    return m.MAVLink_local_position_ned_message(_boot_ms(v), p[0], p[1], p[2], vel[0], vel[1], vel[2])


def gps_raw_int(v):
    """The receiver's last fix, with the MAVLink 2 extensions PX4 fills: alt_ellipsoid (the simulated world has
    no geoid separation, so it equals the AMSL altitude, as in PX4 SITL), h_acc / v_acc from eph / epv [mm].
    Course over ground: 0..35999 cdeg while moving faster than 0.5 m/s, else UINT16_MAX (unknown)."""
    g = v.gps
    if g is None:
        return None
    speed = math.hypot(g.vel_ned[0], g.vel_ned[1])
    cog = round(math.degrees(math.atan2(g.vel_ned[1], g.vel_ned[0])) % 360.0 * 100) % 36000 if speed > 0.5 else 65535
    alt_mm = round(g.alt_m * 1000)
    return m.MAVLink_gps_raw_int_message(max(v.time_us, 0), g.fix_type, round(g.lat_deg * 1e7),
                                         round(g.lon_deg * 1e7), alt_mm, min(round(g.eph_m * 100), 65535),
                                         min(round(g.epv_m * 100), 65535), min(round(speed * 100), 65534), cog,
                                         g.satellites, alt_ellipsoid=alt_mm, h_acc=_u32(g.eph_m * 1000),
                                         v_acc=_u32(g.epv_m * 1000))


def _u32(x: float) -> int:
    """A non-negative uint32 MAVLink field from x (clamped; NaN → 0, "unknown")."""
    return min(max(round(x), 0), 0xFFFFFFFF) if math.isfinite(x) else 0


def extended_sys_state(v):
    if not v.armed or (v.landed and not v.wants_air):
        state = m.MAV_LANDED_STATE_ON_GROUND
    elif v.landed or v.mode is Mode.TAKEOFF:
        state = m.MAV_LANDED_STATE_TAKEOFF
    elif v.mode is Mode.LAND or v.maybe_landed:
        state = m.MAV_LANDED_STATE_LANDING
    else:
        state = m.MAV_LANDED_STATE_IN_AIR
    return m.MAVLink_extended_sys_state_message(m.MAV_VTOL_STATE_UNDEFINED, state)


def home_position(v):
    if v.home is None or v.estimate is None:
        return None
    lat, lon, alt = v.home
    est = v.estimate
    n, e = (0.0, 0.0)
    if math.isfinite(est.origin_lat_deg):
        n, e = FlatEarth(est.origin_lat_deg, est.origin_lon_deg).to_ne(lat, lon)
    z = -(alt - est.origin_alt_m) if math.isfinite(est.origin_alt_m) else 0.0
    return m.MAVLink_home_position_message(round(lat * 1e7), round(lon * 1e7), round(alt * 1000), n, e, z,
                                           [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, max(v.time_us, 0))


def battery_status(v):
    """BATTERY_STATUS from the onboard estimate: the pack voltage spread over BAT1_N_CELLS cells [mV], current
    [cA], discharged [mAh], remaining [%], time remaining [s] and the charge state (warning level + 1), as PX4."""
    b = v.battery
    if b is None:
        return None
    n = max(1, min(v.battery_cells, 10))
    cells = [min(round(b.voltage_v * 1000 / n), 65534)] * n + [65535] * (10 - n)
    e = v.battery_est
    used = round(e.discharged_mah) if e is not None and math.isfinite(e.discharged_mah) else -1
    left = round(e.time_remaining_s) if e is not None and math.isfinite(e.time_remaining_s) else 0
    state = int(e.warning) + 1 if e is not None else m.MAV_BATTERY_CHARGE_STATE_UNDEFINED
    return m.MAVLink_battery_status_message(0, m.MAV_BATTERY_FUNCTION_ALL, m.MAV_BATTERY_TYPE_LIPO, 32767, cells,
                                            round(b.current_a * 100), used, -1, round(b.remaining * 100), left,
                                            state)


def debug_vect(v):
    f = v.flight
    d = f.d_hat if f is not None else (0.0, 0.0, 0.0)  # the observer is reset on the ground (no flight output)
    return m.MAVLink_debug_vect_message(b"NDO_DHAT", max(v.time_us, 0), d[0], d[1], d[2])


def autopilot_version(v):
    caps = (m.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | m.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | m.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
            | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT | m.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
            | m.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION | m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
            | m.MAV_PROTOCOL_CAPABILITY_FTP)
    # flight_sw_version: the PX4 release whose interface this vehicle follows (QGroundControl warns below 1.4.1 and
    # picks PX4 behaviour by it); middleware_sw_version: this autopilot's own version (0.1.0)
    return m.MAVLink_autopilot_version_message(caps, PX4_INTERFACE_VERSION, OWN_VERSION, 0, 0,
                                               list(b"trirotor"), [0] * 8, [0] * 8, 0, 0, 0x7472697230310001)


PX4_INTERFACE_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # 1.15.0, FIRMWARE_VERSION_TYPE_OFFICIAL
OWN_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 255  # 0.1.0 (pyproject.toml)


BUILDERS = {
    m.MAVLINK_MSG_ID_ATTITUDE: attitude,
    m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    m.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    m.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    m.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    m.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    m.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    m.MAVLINK_MSG_ID_DEBUG_VECT: debug_vect,
    m.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
    **streams_nav.BUILDERS,
    **streams_sensors.BUILDERS,
}
NEEDS_ESTIMATE = {m.MAVLINK_MSG_ID_ATTITUDE, m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                  m.MAVLINK_MSG_ID_LOCAL_POSITION_NED}


def build(msg_id: int, v: VehicleSnapshot, ident: LinkIdentity, unix_us: int = 0):
    """The message for msg_id now, or None when there is nothing to say yet (unix_us: the wall clock the I/O shell
    read, for SYSTEM_TIME)."""
    if msg_id == m.MAVLINK_MSG_ID_SYSTEM_TIME:
        return streams_sensors.system_time(v, unix_us)
    if msg_id == m.MAVLINK_MSG_ID_HEARTBEAT:
        return heartbeat(v, ident)
    if msg_id == m.MAVLINK_MSG_ID_SYS_STATUS:
        return sys_status(v, ident)
    if msg_id == m.MAVLINK_MSG_ID_CURRENT_MODE:
        return modes.current_mode(v.mode, px4=ident.px4)
    if msg_id == m.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR:
        return modes.available_modes_monitor()
    if msg_id in NEEDS_ESTIMATE and v.estimate is None:
        return None
    fn = BUILDERS.get(msg_id)
    return fn(v) if fn is not None else None


def _i16(x: float) -> int:
    return max(-32768, min(32767, round(x)))
