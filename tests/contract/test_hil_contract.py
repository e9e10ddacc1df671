"""Contract: the simulator's HIL encoder and the autopilot's decoder agree on every field's unit, frame and scale,
and the reverse for actuators. Both ends are exercised through real MAVLink 2 bytes, parsed as the receiving
process parses them (mavwire's fast path) and checked against pymavlink's own decoding of the same bytes."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.control.model import table1 as ap_table1
from autopilot.estimation.geomag import field_ned_gauss
import mavwire
from autopilot.core.cycle import ActuatorCommand
from autopilot.mavlink import hil_codec as ap_hil
from autopilot.mavlink.hil_codec import RECEIVED as AP_RECEIVED
from autopilot.mavlink.hil_codec import HilDecoder, encode_actuators
from mavwire import FrameParser
from simulator import hil as sim_hil
from simulator.airframe import table1 as sim_table1
from simulator.core import SimCore
from simulator.environment import magnetic_field_ned_gauss
from simulator.hil import RECEIVED as SIM_RECEIVED
from simulator.hil import SensorEncoder, decode_actuators, encode_gps


def _same_as_pymavlink(data: bytes, msg):
    ref = mavlink2.MAVLink(None).parse_buffer(data)
    assert ref is not None and len(ref) == 1 and ref[0].get_msgId() == msg.get_msgId()
    for name in ref[0].get_fieldnames():
        a, b = getattr(msg, name), getattr(ref[0], name)
        assert (list(a) if isinstance(a, tuple) else a) == b or (a != a and b != b), name
    return msg


def _wire(data: bytes):
    """Parse bytes from the simulator as the autopilot does (and as pymavlink does)."""
    out = FrameParser(False, fast=AP_RECEIVED).parse(data)
    assert len(out) == 1 and isinstance(out[0], tuple)  # taken by the fast path
    return _same_as_pymavlink(data, out[0])


def _to_simulator(data: bytes):
    """Parse bytes from the autopilot as the simulator does (and as pymavlink does)."""
    out = mavwire.Reader(SIM_RECEIVED).parse(data)
    assert out is not None and len(out) == 1
    return _same_as_pymavlink(data, out[0])


def _encoder() -> SensorEncoder:
    return SensorEncoder(mavwire.Writer(1, 200))


def test_sensor_fields_keep_units_and_frames_across_the_wire():
    # GIVEN a simulator frame with every sensor present (t = 0: mag, baro and the first GPS sample are due)
    core = SimCore(seed=3)
    core.reset_hover(1.0)
    frames = [core.step(core.command, 4000) for _ in range(40)]
    frame = next(f for f in frames if f.mag is not None and f.baro is not None)
    # WHEN it is encoded by the simulator and decoded by the autopilot
    status, imu, mag, baro = HilDecoder().sensor(_wire(_encoder().encode(frame)))
    # THEN accel [m/s²] and gyro [rad/s] are body FRD as sent (float32 on the wire), mag in gauss, pressure in Pa
    assert status == "ok"
    assert imu.time_us == frame.imu.time_us
    for a, b in zip(imu.accel_frd + imu.gyro_frd, frame.imu.accel_frd + frame.imu.gyro_frd):
        assert a == pytest.approx(b, rel=1e-6, abs=1e-6)
    assert mag.field_frd_gauss == pytest.approx(frame.mag.field_frd_gauss, rel=1e-6)
    assert baro.pressure_pa == pytest.approx(frame.baro.pressure_hpa * 100.0, rel=1e-6)
    assert baro.temperature_degc == pytest.approx(frame.baro.temperature_degc, abs=1e-4)
    # AND a hovering vehicle's accelerometer shows −g along body z (FRD), not +g
    assert imu.accel_frd[2] < -9.0


def test_mag_and_baro_bits_are_group_complete_and_absent_samples_not_decoded():
    # GIVEN a frame without new mag/baro samples
    core = SimCore(seed=3)
    core.reset_hover(1.0)
    frames = [core.step(core.command, 4000) for _ in range(10)]
    frame = next(f for f in frames if f.mag is None and f.baro is None)
    msg = _wire(_encoder().encode(frame))
    # THEN only the accel and gyro groups are flagged and the autopilot does not take stale mag/baro
    assert msg.fields_updated == 0b111111
    _, imu, mag, baro = HilDecoder().sensor(msg)
    assert imu is not None and mag is None and baro is None


def test_gps_fields_keep_units_across_the_wire():
    core = SimCore(seed=5)
    core.reset_hover(1.0)
    frame = next(f for f in (core.step(core.command, 4000) for _ in range(100)) if f.gps is not None)
    s = HilDecoder().gps(_wire(encode_gps(frame, mavwire.Writer(1, 200))), now_us=frame.gps.time_us)
    g = frame.gps
    # degE7 → deg (1e-7 deg ≈ 1 cm), mm → m, cm/s → m/s, eph/epv cm → m
    assert s.lat_deg == pytest.approx(g.lat_deg, abs=1e-7) and s.lon_deg == pytest.approx(g.lon_deg, abs=1e-7)
    assert s.alt_m == pytest.approx(g.alt_m, abs=1e-3)
    assert s.vel_ned == pytest.approx(g.vel_ned, abs=0.006)
    assert s.eph_m == pytest.approx(g.eph_m, abs=0.01) and s.epv_m == pytest.approx(g.epv_m, abs=0.01)
    assert s.fix_type == g.fix_type and s.satellites == g.satellites


def test_the_radio_receivers_channels_cross_the_wire_as_pulses():
    # GIVEN the simulated receiver's 16 channels (simulator/rc.py) framed as RC_CHANNELS
    pulses = tuple(1000 + 60 * k for k in range(16))
    data = mavwire.Writer(1, 200).pack(sim_hil.RC_CHANNELS, *sim_hil.rc_fields(pulses, 7_000_000))
    # THEN the autopilot reads the same pulses [µs], the channel count and RSSI, stamped with its own time
    f = HilDecoder().rc(_wire(data), now_us=7_000_000)
    assert f is not None and f.channels_us == pulses and f.rssi == 255 and f.time_us == 7_000_000
    # AND a frame claiming more than 18 channels, or a pulse beyond 2500 µs, is dropped and counted
    d = HilDecoder()
    bad = mavlink2.MAVLink_rc_channels_message(0, 19, *([1500] * 18), 255)
    assert d.rc(bad, 0) is None and d.drops["rc_chancount"] == 1
    bad = mavlink2.MAVLink_rc_channels_message(0, 4, 1500, 1500, 3000, 1500, *([65535] * 14), 255)
    assert d.rc(bad, 0) is None and d.drops["rc_pulse_range"] == 1


@pytest.mark.parametrize("armed", [True, False])
def test_actuator_channel_map_round_trips(armed):
    # GIVEN rotor speed and tilt commands in SI
    model, airframe = ap_table1(), sim_table1()
    assert (model.omega_max, model.tilt_max) == (airframe.omega_max, airframe.tilt_max)
    rotors, tilt = (15.5, 11.7, 11.9), math.radians(15.3)
    # WHEN the autopilot encodes and the simulator decodes
    data = encode_actuators(ActuatorCommand(123, rotors, tilt, armed), True, model, mavwire.Writer(1, 1))
    got_armed, cmd = decode_actuators(_to_simulator(data), airframe)
    # THEN the same rotor speeds [rad/s] and tilt [rad] arrive, or zeros when disarmed
    assert got_armed is armed
    if armed:
        assert cmd == pytest.approx((*rotors, tilt), rel=1e-6)
    else:
        assert cmd == (0.0, 0.0, 0.0, 0.0)
    # AND the mode flags are MAVLink's, on both ends
    mode = _to_simulator(data).mode
    armed_flag = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
    assert mode == mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | armed_flag
    assert sim_hil.MODE_ARMED == ap_hil.MODE_ARMED == mavlink2.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.mark.parametrize("controls, expected", [
    ((1.5, -0.2, math.nan, -3.0), (1.0, 0.0, 0.0, -1.0)),  # beyond the range: clamped; NaN: 0
    ((math.inf, -math.inf, 0.5, math.inf), (0.0, 0.0, 0.5, 0.0)),  # infinite: 0, as NaN
])
def test_out_of_range_or_non_finite_actuator_controls_are_limited(controls, expected):
    # GIVEN an armed HIL_ACTUATOR_CONTROLS with controls out of range or not finite
    airframe = sim_table1()
    msg = mavlink2.MAVLink_hil_actuator_controls_message(0, [*controls] + [0.0] * 12, sim_hil.MODE_ARMED, 1)
    # WHEN the simulator decodes it
    armed, cmd = decode_actuators(msg, airframe)
    # THEN rotors are held to [0, 1] of ω_max, the tilt to [-1, 1] of its limit, and a non-finite control is 0
    assert armed
    assert cmd == (expected[0] * airframe.omega_max, expected[1] * airframe.omega_max,
                   expected[2] * airframe.omega_max, expected[3] * airframe.tilt_max)


def test_both_world_magnetic_models_agree():
    # GIVEN the simulator's Gauss-coefficient dipole and the autopilot's vector-form dipole
    for lat, lon, alt in [(47.397742, 8.545594, 488.0), (-33.9, 151.2, 10.0), (64.8, -147.7, 150.0), (0.0, 0.0, 0.0)]:
        # THEN they give the same field to 1e-9 gauss, so the declination the autopilot uses is the simulator's
        assert field_ned_gauss(lat, lon, alt) == pytest.approx(magnetic_field_ned_gauss(lat, lon, alt), abs=1e-9)


@pytest.mark.parametrize("field,value,reason", [
    ("xacc", math.nan, "imu_not_finite"), ("zgyro", math.inf, "imu_not_finite"), ("yacc", 200.0, "imu_out_of_range"),
])
def test_invalid_sensor_messages_are_dropped_and_counted(field, value, reason):
    core = SimCore(seed=1)
    data = _encoder().encode(core.step(core.command, 4000))
    msg = mavlink2.MAVLink(None).parse_buffer(data)[0]
    setattr(msg, field, value)  # re-packed by pymavlink: what a faulty simulator would send
    dec = HilDecoder()
    status, imu, _, _ = dec.sensor(_wire(msg.pack(mavlink2.MAVLink(None, srcSystem=1, srcComponent=200))))
    assert status == "dropped" and imu is None and dec.drops[reason] == 1 and dec.first_drops == [reason]


def test_time_going_backwards_is_dropped_and_a_repeat_is_a_duplicate():
    core = SimCore(seed=1)
    enc = _encoder()
    m1 = _wire(enc.encode(core.step(core.command, 4000)))
    m2 = _wire(enc.encode(core.step(core.command, 4000)))
    dec = HilDecoder()
    assert dec.sensor(m2)[0] == "ok"
    assert dec.sensor(m2)[0] == "duplicate"
    assert dec.sensor(m1)[0] == "dropped" and dec.drops["time_backwards"] == 1


def test_reset_bit_reaches_the_autopilot_and_is_sent_once():
    # GIVEN a simulator reset marked on the encoder
    core = SimCore(seed=1)
    enc = _encoder()
    enc.encode(core.step(core.command, 4000))
    enc.mark_reset()
    first, second = enc.encode(core.step(core.command, 4000)), enc.encode(core.step(core.command, 4000))
    # THEN the next HIL_SENSOR carries bit 31 and the autopilot decodes it as a reset, the one after does not
    dec = HilDecoder()
    assert dec.sensor(_wire(first))[0] == "reset" and dec.sensor(_wire(second))[0] == "ok"
