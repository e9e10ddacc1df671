"""The simulator's side of the HIL contract, as PX4's simulators speak it (docs/mavlink.md §2, §3). Pure.

Simulator → autopilot
* HIL_SENSOR (id 0): ``xacc..zacc`` specific force [m/s²] body FRD; ``xgyro..zgyro`` [rad/s] FRD; ``xmag..zmag``
  [gauss] FRD; ``abs_pressure`` [hPa]; ``pressure_alt`` [m]; ``temperature`` [°C]. ``fields_updated``: bits 0–2
  accel, 3–5 gyro (every message), 6–8 mag, 9/11/12 baro (only when that sensor has a new sample: PX4 tests whole
  groups), bit 31 reset (sent once after a simulator reset). ``time_usec`` is simulation time since start [µs].
* HIL_GPS: ``lat``/``lon`` [degE7], ``alt`` [mm AMSL], ``eph``/``epv`` [cm] of accuracy (PX4 reads them ×0.01 m),
  ``vel`` ground speed [cm/s], ``vn/ve/vd`` [cm/s] NED, ``cog`` [cdeg], ``time_usec`` = time it is sent [µs].
* BATTERY_STATUS (2 Hz): the simulated pack, as a power module would report it (voltages [mV] per cell,
  current [cA], consumed [mAh], remaining [%]). HIL has no battery message; PX4 simulates its battery onboard.
* HIL_STATE_QUATERNION: truth (quaternion w,x,y,z FRD→NED; body rates [rad/s]; lat/lon degE7; alt mm;
  vx/vy/vz [cm/s] NED; xacc..zacc [mG] specific force). For logs and tests only; never fed to the estimator.

Autopilot → simulator: HIL_ACTUATOR_CONTROLS (the channel map, documented here once)
* ``controls[0]`` rotor 1 (tail), ``controls[1]`` rotor 2 (front-left), ``controls[2]`` rotor 3 (front-right):
  rotor speed command as a fraction of ``omega_max`` in [0, 1] (PX4 scales non-reversible motors to [0, 1]).
* ``controls[3]`` tail tilt servo in [−1, 1], mapped linearly onto [−tilt_max, +tilt_max].
* all outputs are zero unless ``mode & 128`` (MAV_MODE_FLAG_SAFETY_ARMED); ``flags & 1`` = lockstep.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Any, Final

from pymavlink.dialects.v20 import common as mavlink2

import mavwire
from simulator.airframe import Airframe
from simulator.battery import Battery
from simulator.core import SensorFrame
from simulator.dynamics import TruthState
from simulator.environment import ned_to_geodetic
from simulator.rotation import Vec3

FIELDS_ACCEL: Final = 0b111
FIELDS_GYRO: Final = 0b111000
FIELDS_MAG: Final = 0b111000000
FIELDS_BARO: Final = 0b1101000000000
FIELDS_RESET: Final = 1 << 31
MODE_ARMED: Final = 128
FLAG_LOCKSTEP: Final = 1

HIL_SENSOR = mavwire.Spec(mavlink2.MAVLink_hil_sensor_message)
HIL_GPS = mavwire.Spec(mavlink2.MAVLink_hil_gps_message)
HIL_STATE_QUATERNION = mavwire.Spec(mavlink2.MAVLink_hil_state_quaternion_message)
BATTERY_STATUS = mavwire.Spec(mavlink2.MAVLink_battery_status_message)
RC_CHANNELS = mavwire.Spec(mavlink2.MAVLink_rc_channels_message)
RC_UNUSED = 65535  # RC_CHANNELS: a channel the receiver does not send
RSSI_UNKNOWN = 255
# what the simulator reads fast: the actuator reply, and failure injection
RECEIVED = mavwire.specs(mavlink2.MAVLink_hil_actuator_controls_message, mavlink2.MAVLink_command_long_message,
                         mavlink2.MAVLink_heartbeat_message)


class SensorEncoder:
    """Frames HIL_SENSOR from a SensorFrame, repeating the last mag/baro values with their bits cleared."""

    def __init__(self, writer: mavwire.Writer) -> None:
        self.writer = writer
        self._mag: Vec3 = (0.0, 0.0, 0.0)
        self._baro = (0.0, 0.0, 0.0)  # pressure [hPa], pressure altitude [m], temperature [°C]
        self._reset_pending = False

    def mark_reset(self) -> None:
        """Set bit 31 on the next HIL_SENSOR (the simulation was reset)."""
        self._reset_pending = True

    def encode(self, frame: SensorFrame) -> bytes:
        return self.writer.pack(HIL_SENSOR, *self.fields(frame))

    def fields(self, frame: SensorFrame) -> tuple[Any, ...]:
        """HIL_SENSOR's field values in declared order (what ``encode`` frames)."""
        imu = frame.imu
        bits = FIELDS_ACCEL | FIELDS_GYRO
        if frame.mag is not None:
            self._mag = frame.mag.field_frd_gauss
            bits |= FIELDS_MAG
        if frame.baro is not None:
            b = frame.baro
            self._baro = (b.pressure_hpa, b.pressure_alt_m, b.temperature_degc)
            bits |= FIELDS_BARO
        if self._reset_pending:
            bits |= FIELDS_RESET
            self._reset_pending = False
        a, g, m = imu.accel_frd, imu.gyro_frd, self._mag
        return (imu.time_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2],
                self._baro[0], 0.0, self._baro[1], self._baro[2], bits, 0)


def rc_fields(pulses_us: tuple[int, ...], t_us: int) -> tuple[Any, ...]:
    """RC_CHANNELS's field values for the radio receiver's frame (simulator/rc.py): time_boot_ms, chancount,
    chan1..18 [µs] (UINT16_MAX beyond chancount), rssi unknown."""
    chans = list(pulses_us[:18]) + [RC_UNUSED] * (18 - min(len(pulses_us), 18))
    return (t_us // 1000 & 0xFFFFFFFF, len(pulses_us), *chans, RSSI_UNKNOWN)


def encode_gps(frame: SensorFrame, writer: mavwire.Writer) -> bytes | None:
    f = gps_fields(frame)
    return None if f is None else writer.pack(HIL_GPS, *f)


def gps_fields(frame: SensorFrame) -> tuple[Any, ...] | None:
    """HIL_GPS's field values in declared order for the frame's GPS sample (None when it has none)."""
    s = frame.gps
    if s is None:
        return None
    vn, ve, vd = s.vel_ned
    speed = math.hypot(vn, ve)
    cog = round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0) % 36000 if speed > 0.1 else 65535
    return (s.time_us, s.fix_type, round(s.lat_deg * 1e7), round(s.lon_deg * 1e7), round(s.alt_m * 1000.0),
            min(round(s.eph_m * 100.0), 65534), min(round(s.epv_m * 100.0), 65534), min(round(speed * 100.0), 65534),
            _i16(vn * 100.0), _i16(ve * 100.0), _i16(vd * 100.0), cog, s.satellites, 0, 0)


def encode_truth(t: TruthState, home: tuple[float, float, float], gravity: float, writer: mavwire.Writer) -> bytes:
    lat, lon, alt = ned_to_geodetic(t.pos_ned, *home)
    sf = t.specific_force_frd
    mg = 1000.0 / gravity
    return writer.pack(
        HIL_STATE_QUATERNION, t.time_us, t.q_ned_frd, t.omega_frd[0], t.omega_frd[1], t.omega_frd[2],
        round(lat * 1e7), round(lon * 1e7), round(alt * 1000.0),
        _i16(t.vel_ned[0] * 100.0), _i16(t.vel_ned[1] * 100.0), _i16(t.vel_ned[2] * 100.0), 0, 0,
        _i16(sf[0] * mg), _i16(sf[1] * mg), _i16(sf[2] * mg))


def encode_battery(b: Battery, writer: mavwire.Writer) -> bytes:
    return writer.pack(BATTERY_STATUS, *battery_fields(b))


def battery_fields(b: Battery) -> tuple[Any, ...]:
    """BATTERY_STATUS's field values in declared order for the simulated pack."""
    cells = b.cfg.cells
    per_cell = round(max(b.voltage_v, 0.0) / cells * 1000.0)
    voltages = [min(per_cell, 65534)] * cells + [65535] * (10 - cells)
    return (0, mavlink2.MAV_BATTERY_FUNCTION_ALL, mavlink2.MAV_BATTERY_TYPE_LIPO, 2500, voltages,
            round(b.current_a * 100.0), round(b.consumed_mah), -1, round(100.0 * b.soc))


def _unit(u: float, lo: float) -> float:
    """u limited to [lo, 1]; NaN or ±inf (u − u is NaN for both) → 0."""
    if u - u != 0.0:
        return 0.0
    return lo if u < lo else (1.0 if u > 1.0 else u)


def decode_actuators(msg, airframe: Airframe) -> tuple[bool, tuple[float, float, float, float]]:
    """(armed, (ω1, ω2, ω3 [rad/s], α [rad])) from HIL_ACTUATOR_CONTROLS (a pymavlink message or a mavwire view);
    disarmed or non-finite → 0."""
    mode: int = msg.mode
    if not mode & MODE_ARMED:
        return False, (0.0, 0.0, 0.0, 0.0)
    c = msg.controls
    u1: float = c[0]
    u2: float = c[1]
    u3: float = c[2]
    s: float = c[3]
    om = airframe.omega_max
    return True, (_unit(u1, 0.0) * om, _unit(u2, 0.0) * om, _unit(u3, 0.0) * om,
                  _unit(s, -1.0) * airframe.tilt_max)


def decode_inject_failure(msg) -> tuple[int, int, int] | None:
    """(unit, type, instance) of a MAV_CMD_INJECT_FAILURE COMMAND_LONG, or None when its parameters are not
    finite, reasonably small numbers (NaN, inf or absurd values are refused, never int()-ed)."""
    p = (msg.param1, msg.param2, msg.param3)
    if not all(math.isfinite(v) and abs(v) < 1e6 for v in p):
        return None
    return int(p[0]), int(p[1]), int(p[2])


def _i16(v: float) -> int:
    return max(-32768, min(32767, round(v)))
