"""The autopilot's side of the HIL contract (PX4's simulator_mavlink conventions, docs/mavlink.md §2). Pure.

Decoding converts wire units once into typed samples and validates every field: a message with a NaN/inf field,
a value out of physical range, time going backwards or a duplicate is dropped and counted by kind, never fed to the
estimator. Units: HIL_SENSOR accel [m/s²] and gyro [rad/s] body FRD, mag [gauss] FRD, abs_pressure [hPa] (×100 →
Pa), temperature [°C]; ``fields_updated`` groups must be complete (PX4 tests ``(bits & GROUP) == GROUP``); bit 31 =
simulator reset. HIL_GPS lat/lon [degE7], alt [mm], eph/epv [cm] (PX4 reads them ×0.01 m), vn/ve/vd [cm/s]. RC_CHANNELS
(the simulated radio receiver, when the simulator runs one): pulses [µs], chancount, rssi.

Encoding HIL_ACTUATOR_CONTROLS (the channel map of simulator/hil.py, checked by tests/contract): controls[0..2] =
rotors 1 (tail), 2 (front-left), 3 (front-right) as ω/ω_max in [0, 1]; controls[3] = tail tilt α/tilt_max in
[−1, 1]; mode = 1 | 128 when armed (outputs zero when disarmed); flags = 1 in lockstep.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from collections import Counter
from typing import Any, Final

from pymavlink.dialects.v20 import common as mavlink2

import mavwire
from autopilot.control.model import VehicleModel
from autopilot.commander.radio import RcFrame
from autopilot.core.cycle import ActuatorCommand, BaroSample, ImuSample, MagSample
from autopilot.core.rotation import clamp, finite
from autopilot.core.topics import BatteryState, GpsSample

ACCEL: Final = 0b111
GYRO: Final = 0b111000
MAG: Final = 0b111000000
BARO: Final = 0b1101000000000
RESET: Final = 1 << 31
# HIL_ACTUATOR_CONTROLS.mode: MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED (tests/contract
# checks them)
MODE_CUSTOM: Final = 1
MODE_ARMED: Final = 128
ZERO_CONTROLS = (0.0,) * 12  # controls[4:16], unused
# Physical ranges (PX4's simulated FIFO: ±16 g, ±2000 deg/s), with 1 % headroom: a saturated sensor reads its
# full scale (float32 on the wire may round just past it), which is valid data, not garbage.
MAX_ACCEL: Final = 16.0 * 9.80665 * 1.01  # [m/s²]
MAX_GYRO: Final = math.radians(2000.0) * 1.01  # [rad/s]
MAX_MAG_GAUSS: Final = 4.0
PRESSURE_MIN_HPA: Final = 10.0
PRESSURE_MAX_HPA: Final = 1200.0
TEMPERATURE_MIN_DEGC: Final = -80.0
TEMPERATURE_MAX_DEGC: Final = 120.0

HIL_ACTUATOR_CONTROLS = mavwire.Spec(mavlink2.MAVLink_hil_actuator_controls_message)
# what the autopilot reads fast on the simulator link (everything else goes to pymavlink's robust parser)
RECEIVED = mavwire.specs(mavlink2.MAVLink_hil_sensor_message, mavlink2.MAVLink_hil_gps_message,
                         mavlink2.MAVLink_hil_state_quaternion_message, mavlink2.MAVLink_battery_status_message,
                         mavlink2.MAVLink_heartbeat_message, mavlink2.MAVLink_command_ack_message,
                         mavlink2.MAVLink_rc_channels_message)
RC_MAX_CHANNELS: Final = 18  # RC_CHANNELS carries chan1..chan18
RC_UNUSED: Final = 65535  # RC_CHANNELS: a channel the receiver does not send


class HilDecoder:
    """Validating HIL decoder. ``drops`` counts refused messages by reason; ``first_drops`` lists reasons seen
    for the first time since the caller last read it (so the caller logs the first of each kind)."""

    def __init__(self) -> None:
        self.drops: Counter[str] = Counter()
        self.first_drops: list[str] = []
        self.last_sensor_us = -1
        self.last_gps_us = -1

    def _drop(self, reason: str) -> None:
        if reason not in self.drops:
            self.first_drops.append(reason)
        self.drops[reason] += 1

    def sensor(self, m) -> tuple[str, ImuSample | None, MagSample | None,
                                                                     BaroSample | None]:
        """("ok" | "reset" | "duplicate" | "dropped", imu, mag, baro) from a HIL_SENSOR (a pymavlink message or a
        mavwire view: the same field names)."""
        bits: int = m.fields_updated  # typed locals: compiled, the checks below run on C integers and doubles
        t: int = m.time_usec
        if getattr(m, "id", 0) != 0:
            self._drop("sensor_id")
            return "dropped", None, None, None
        reset = bool(bits & RESET)
        if not reset:
            if t == self.last_sensor_us:
                return "duplicate", None, None, None
            if t < self.last_sensor_us:
                self._drop("time_backwards")
                return "dropped", None, None, None
        if (bits & (ACCEL | GYRO)) != (ACCEL | GYRO):
            self._drop("no_imu")
            return "dropped", None, None, None
        acc_frd: tuple[float, float, float] = (m.xacc, m.yacc, m.zacc)  # typed: compiled, read as C doubles
        gyr_frd: tuple[float, float, float] = (m.xgyro, m.ygyro, m.zgyro)
        if not finite(acc_frd[0] + acc_frd[1] + acc_frd[2] + gyr_frd[0] + gyr_frd[1] + gyr_frd[2]):
            self._drop("imu_not_finite")  # NaN and ±inf survive a sum; float32 wire values cannot overflow it
            return "dropped", None, None, None
        if (abs(acc_frd[0]) > MAX_ACCEL or abs(acc_frd[1]) > MAX_ACCEL or abs(acc_frd[2]) > MAX_ACCEL
                or abs(gyr_frd[0]) > MAX_GYRO or abs(gyr_frd[1]) > MAX_GYRO or abs(gyr_frd[2]) > MAX_GYRO):
            self._drop("imu_out_of_range")
            return "dropped", None, None, None
        mag = baro = None
        if (bits & MAG) == MAG:
            f: tuple[float, float, float] = (m.xmag, m.ymag, m.zmag)
            if (finite(f[0] + f[1] + f[2]) and -MAX_MAG_GAUSS <= f[0] <= MAX_MAG_GAUSS
                    and -MAX_MAG_GAUSS <= f[1] <= MAX_MAG_GAUSS and -MAX_MAG_GAUSS <= f[2] <= MAX_MAG_GAUSS):
                mag = MagSample(t, f)
            else:
                self._drop("mag_invalid")
        if (bits & BARO) == BARO:
            p: float = m.abs_pressure
            temp: float = m.temperature
            if (finite(p + temp) and PRESSURE_MIN_HPA <= p <= PRESSURE_MAX_HPA
                    and TEMPERATURE_MIN_DEGC <= temp <= TEMPERATURE_MAX_DEGC):
                baro = BaroSample(t, p * 100.0, temp)
            else:
                self._drop("baro_invalid")
        self.last_sensor_us = t
        return ("reset" if reset else "ok"), ImuSample(t, acc_frd, gyr_frd), mag, baro

    def gps(self, m, now_us: int) -> GpsSample | None:
        """A GpsSample stamped with the autopilot time of arrival now_us, or None (dropped and counted)."""
        if getattr(m, "id", 0) != 0:
            self._drop("gps_id")
            return None
        lat, lon = m.lat * 1e-7, m.lon * 1e-7
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            self._drop("gps_out_of_range")
            return None
        if m.time_usec < self.last_gps_us:
            self._drop("gps_time_backwards")
            return None
        self.last_gps_us = m.time_usec
        eph = m.eph * 0.01 if m.eph != 65535 else math.inf
        epv = m.epv * 0.01 if m.epv != 65535 else math.inf
        return GpsSample(time_us=now_us, lat_deg=lat, lon_deg=lon, alt_m=m.alt * 1e-3,
                         vel_ned=(m.vn * 0.01, m.ve * 0.01, m.vd * 0.01), eph_m=eph, epv_m=epv,
                         fix_type=m.fix_type, satellites=m.satellites_visible if m.satellites_visible != 255 else 0)


    def battery(self, m, now_us: int) -> BatteryState | None:
        """A BatteryState from BATTERY_STATUS (cells [mV] summed, current [cA]) stamped now_us, or None when the
        reading is not plausible (no cells, voltage outside (0, 100) V). The power monitor's voltage and current are
        what a real vehicle measures; its ``remaining`` is carried for logs only (the vehicle estimates its own)."""
        cells = [c for c in m.voltages if c != 65535]
        volt = sum(cells) / 1000.0
        rem = m.battery_remaining / 100.0 if 0 <= m.battery_remaining <= 100 else math.nan
        cur = m.current_battery / 100.0 if m.current_battery >= 0 else 0.0  # −1: not measured
        if cells and 0.0 < volt < 100.0:
            return BatteryState(volt, cur, rem, now_us)
        self._drop("battery_invalid")
        return None

    def rc(self, m, now_us: int) -> RcFrame | None:
        """An RcFrame from RC_CHANNELS (the simulator's radio receiver, as PX4's simulator_mavlink reads it): the
        first ``chancount`` pulses [µs] (UINT16_MAX, unused, reads 0: no pulse), stamped now_us; None when chancount
        exceeds 18 or a pulse is outside 0..2500 µs (counted)."""
        n = int(m.chancount)
        if n > RC_MAX_CHANNELS:
            self._drop("rc_chancount")
            return None
        pulses = tuple(0 if v == RC_UNUSED else int(v) for v in
                       (getattr(m, f"chan{k}_raw") for k in range(1, n + 1)))
        if any(p > 2500 for p in pulses):
            self._drop("rc_pulse_range")
            return None
        return RcFrame(now_us, pulses, int(m.rssi))


def encode_actuators(cmd: ActuatorCommand, lockstep: bool, model: VehicleModel, writer: mavwire.Writer) -> bytes:
    """One HIL_ACTUATOR_CONTROLS frame (the channel map in the module docstring)."""
    return writer.pack(HIL_ACTUATOR_CONTROLS, *actuator_fields(cmd, lockstep, model))


def actuator_fields(cmd: ActuatorCommand, lockstep: bool, model: VehicleModel) -> tuple[Any, ...]:
    """HIL_ACTUATOR_CONTROLS's field values in declared order (what ``encode_actuators`` frames)."""
    if cmd.armed:
        w = cmd.rotor_speed_cmd
        om, tm = model.omega_max, model.tilt_max
        controls = [clamp(w[0] / om, 0.0, 1.0), clamp(w[1] / om, 0.0, 1.0), clamp(w[2] / om, 0.0, 1.0),
                    clamp(cmd.tilt_cmd / tm, -1.0, 1.0), *ZERO_CONTROLS]
        mode = MODE_CUSTOM | MODE_ARMED
    else:
        controls = [0.0] * 16
        mode = MODE_CUSTOM
    return (cmd.time_us, controls, mode, 1 if lockstep else 0)

