"""Offboard setpoint decoding: every MAVSDK Offboard form, the frames, the attitude target and the refusals
(GIVEN / WHEN / THEN). Messages go through the wire (pack, parse) so the values are what the vehicle receives."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.core.geo import FlatEarth
from autopilot.core.rotation import euler_from_quat, quat_from_euler
from autopilot.mavlink import offboard
from autopilot.mavlink.offboard import FrameContext, decode

NAN = math.nan
SYS, COMP = 1, 1
ORIGIN = FlatEarth(47.397742, 8.545594)
CTX = FrameContext(time_us=12_000_000, pos_ned=(10.0, -5.0, -20.0), yaw=math.radians(90.0), origin=ORIGIN,
                   origin_alt_m=488.0, home_alt_m=490.0)
# MAVSDK's type masks (offboard_impl.cpp)
POS_NED, VEL_NED, VEL_BODY, POS_VEL, POS_VEL_ACC, ACC = 0x09F8, 0x09C7, 0x05C7, 0x09C0, 0x0800, 0x0C3F


def wire(msg):
    """The message as the vehicle parses it (float32 fields, MAVSDK's ground ids 245/190)."""
    buf = msg.pack(m.MAVLink(None, srcSystem=245, srcComponent=190))
    return m.MAVLink(None).parse_buffer(buf)[0]


def local(frame: int, mask: int, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), yaw=0.0,
          yaw_rate=0.0):
    return wire(m.MAVLink_set_position_target_local_ned_message(1000, SYS, COMP, frame, mask, *pos, *vel, *acc,
                                                                yaw, yaw_rate))


def global_int(frame: int, lat_deg: float, lon_deg: float, alt_m: float, yaw=0.0, mask=POS_NED):
    # MAVSDK: lat/lon = int32(deg · 1e7), truncated
    return wire(m.MAVLink_set_position_target_global_int_message(1000, SYS, COMP, frame, mask, int(lat_deg * 1e7),
                                                                 int(lon_deg * 1e7), alt_m, 0, 0, 0, 0, 0, 0, yaw, 0))


def attitude(mask: int, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=0.5):
    return wire(m.MAVLink_set_attitude_target_message(1000, SYS, COMP, mask, q, *rates, thrust))


def close(a, b, tol=1e-5) -> bool:
    return all((math.isnan(x) and math.isnan(y)) or abs(x - y) <= tol for x, y in zip(a, b))


def nan3(v) -> bool:
    return all(math.isnan(x) for x in v)


# ---------------------------------------------------------------------------------------------- MAVSDK's forms
def test_set_position_ned_is_a_position_with_yaw():
    # GIVEN MAVSDK set_position_ned(5, -3, -10, yaw 30°)
    d = decode(local(m.MAV_FRAME_LOCAL_NED, POS_NED, pos=(5.0, -3.0, -10.0), yaw=math.radians(30.0)), CTX)
    # THEN position and yaw are controlled, the rest NaN, stamped with the arrival time
    sp = d.setpoint
    assert d.reason == "" and sp.time_us == CTX.time_us
    assert close(sp.pos_ned, (5.0, -3.0, -10.0)) and nan3(sp.vel_ned) and nan3(sp.accel_ned)
    assert sp.yaw == pytest.approx(math.radians(30.0), abs=1e-6) and math.isnan(sp.yaw_rate)
    assert sp.q_ned_frd is None and sp.body_rates_frd is None and math.isnan(sp.thrust)


def test_set_velocity_ned_is_a_velocity_with_absolute_yaw():
    d = decode(local(m.MAV_FRAME_LOCAL_NED, VEL_NED, vel=(1.0, 2.0, -0.5), yaw=math.radians(-170.0)), CTX)
    sp = d.setpoint
    assert nan3(sp.pos_ned) and close(sp.vel_ned, (1.0, 2.0, -0.5)) and nan3(sp.accel_ned)
    assert sp.yaw == pytest.approx(math.radians(-170.0), abs=1e-6) and math.isnan(sp.yaw_rate)


def test_set_velocity_body_forward_at_yaw_90_is_east_with_a_yaw_rate():
    # GIVEN the vehicle heading east (yaw 90°) and MAVSDK set_velocity_body(2 fwd, 1 right, 0.5 down, 20 °/s)
    d = decode(local(m.MAV_FRAME_BODY_NED, VEL_BODY, vel=(2.0, 1.0, 0.5), yaw_rate=math.radians(20.0)), CTX)
    sp = d.setpoint
    # THEN forward is east, right is south, down stays down; the yaw rate is kept and yaw is free
    assert d.reason == "" and close(sp.vel_ned, (-1.0, 2.0, 0.5))
    assert nan3(sp.pos_ned) and math.isnan(sp.yaw) and sp.yaw_rate == pytest.approx(math.radians(20.0))


def test_set_position_velocity_ned_keeps_velocity_as_feed_forward():
    d = decode(local(m.MAV_FRAME_LOCAL_NED, POS_VEL, pos=(1.0, 2.0, -3.0), vel=(0.5, 0.0, 0.0), yaw=0.5), CTX)
    sp = d.setpoint
    assert close(sp.pos_ned, (1.0, 2.0, -3.0)) and close(sp.vel_ned, (0.5, 0.0, 0.0)) and nan3(sp.accel_ned)
    assert sp.yaw == pytest.approx(0.5)


def test_set_position_velocity_acceleration_ned_uses_all_three():
    d = decode(local(m.MAV_FRAME_LOCAL_NED, POS_VEL_ACC, pos=(1.0, 2.0, -3.0), vel=(0.5, 0.1, 0.0),
                     acc=(0.2, 0.0, -0.1), yaw=1.0), CTX)
    sp = d.setpoint
    assert close(sp.pos_ned, (1.0, 2.0, -3.0)) and close(sp.vel_ned, (0.5, 0.1, 0.0))
    assert close(sp.accel_ned, (0.2, 0.0, -0.1)) and sp.yaw == pytest.approx(1.0)


def test_set_acceleration_ned_is_acceleration_only_without_yaw():
    d = decode(local(m.MAV_FRAME_LOCAL_NED, ACC, acc=(0.0, 1.0, -0.5)), CTX)
    sp = d.setpoint
    assert nan3(sp.pos_ned) and nan3(sp.vel_ned) and close(sp.accel_ned, (0.0, 1.0, -0.5))
    assert math.isnan(sp.yaw) and math.isnan(sp.yaw_rate)


@pytest.mark.parametrize("yaw_bits,has_yaw,has_rate", [(0, True, True), (1024, False, True), (2048, True, False),
                                                       (3072, False, False)])
def test_yaw_and_yaw_rate_are_each_optional(yaw_bits, has_yaw, has_rate):
    d = decode(local(m.MAV_FRAME_LOCAL_NED, 0x1F8 | yaw_bits, pos=(1.0, 1.0, -1.0), yaw=0.3, yaw_rate=0.2), CTX)
    assert d.reason == ""
    assert math.isfinite(d.setpoint.yaw) is has_yaw and math.isfinite(d.setpoint.yaw_rate) is has_rate


def test_set_position_global_amsl_matches_the_flat_earth_map_within_a_centimetre():
    # GIVEN a target 120 m north and 80 m east of the origin, 30 m above it, as MAVSDK sends it (frame 5, AMSL)
    lat, lon = ORIGIN.to_geodetic(120.0, 80.0)
    msg = global_int(m.MAV_FRAME_GLOBAL_INT, lat, lon, CTX.origin_alt_m + 30.0, yaw=math.radians(45.0))
    d = decode(msg, CTX)
    # THEN it is the flat-earth point of the wire's degE7 values (and of the intended point, up to the truncation)
    n, e = ORIGIN.to_ne(msg.lat_int * 1e-7, msg.lon_int * 1e-7)
    sp = d.setpoint
    assert d.reason == "" and abs(sp.pos_ned[0] - n) < 0.01 and abs(sp.pos_ned[1] - e) < 0.01
    assert abs(sp.pos_ned[0] - 120.0) < 0.02 and abs(sp.pos_ned[1] - 80.0) < 0.02
    assert sp.pos_ned[2] == pytest.approx(-30.0, abs=0.01) and sp.yaw == pytest.approx(math.radians(45.0))


def test_set_position_global_relative_to_home_adds_the_home_altitude():
    # GIVEN home 2 m above the origin and a target 10 m above home (frame 6)
    lat, lon = ORIGIN.to_geodetic(-40.0, 15.0)
    d = decode(global_int(m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, lat, lon, 10.0), CTX)
    # THEN it is 12 m above the origin
    assert d.setpoint.pos_ned[2] == pytest.approx(-12.0, abs=0.01)
    assert abs(d.setpoint.pos_ned[0] + 40.0) < 0.02 and abs(d.setpoint.pos_ned[1] - 15.0) < 0.02


def test_set_attitude_is_a_normalised_quaternion_with_thrust():
    # GIVEN MAVSDK set_attitude(roll 10°, pitch -5°, yaw 90°, thrust 0.6): q from Z-Y-X Euler, type mask 7
    eul = (math.radians(10.0), math.radians(-5.0), math.radians(90.0))
    d = decode(attitude(7, q=quat_from_euler(*eul), thrust=0.6), CTX)
    sp = d.setpoint
    # THEN the attitude is that quaternion (same Euler angles back), thrust 0.6, no rates, no yaw-rate feed-forward
    assert d.reason == "" and close(euler_from_quat(sp.q_ned_frd), eul, 1e-6)
    assert sp.thrust == pytest.approx(0.6) and sp.body_rates_frd is None and math.isnan(sp.yaw_rate)
    assert nan3(sp.pos_ned) and nan3(sp.vel_ned)


def test_set_attitude_rate_is_body_rates_with_thrust():
    # GIVEN MAVSDK set_attitude_rate(10, -20, 30 °/s, thrust 0.4): type mask 128, q all zeros
    rates = (math.radians(10.0), math.radians(-20.0), math.radians(30.0))
    d = decode(attitude(128, q=(0.0, 0.0, 0.0, 0.0), rates=rates, thrust=0.4), CTX)
    sp = d.setpoint
    assert d.reason == "" and close(sp.body_rates_frd, rates) and sp.q_ned_frd is None
    assert sp.thrust == pytest.approx(0.4)


def test_attitude_with_yaw_rate_feed_forward_and_a_slightly_off_norm():
    # GIVEN a quaternion of norm 1.05 and the yaw-rate bit clear (mask 3)
    q = tuple(1.05 * c for c in quat_from_euler(0.0, 0.0, 0.3))
    d = decode(attitude(3, q=q, rates=(9.0, 9.0, 0.25)), CTX)
    # THEN it is normalised, the yaw rate is a feed-forward and the roll/pitch rate fields are not used
    assert math.fsum(c * c for c in d.setpoint.q_ned_frd) == pytest.approx(1.0)
    assert d.setpoint.yaw_rate == pytest.approx(0.25) and d.setpoint.body_rates_frd is None


def test_throttle_ignored_leaves_thrust_uncontrolled():
    d = decode(attitude(7 | 64, thrust=5.0), CTX)
    assert d.reason == "" and math.isnan(d.setpoint.thrust)


# ---------------------------------------------------------------------------------------------- frames
def test_local_offset_adds_the_current_position_ned_aligned():
    d = decode(local(m.MAV_FRAME_LOCAL_OFFSET_NED, POS_VEL, pos=(1.0, 2.0, -3.0), vel=(0.5, 0.0, 0.0), yaw=0.2),
               CTX)
    assert close(d.setpoint.pos_ned, (11.0, -3.0, -23.0)) and close(d.setpoint.vel_ned, (0.5, 0.0, 0.0))
    assert d.setpoint.yaw == pytest.approx(0.2)


def test_body_offset_rotates_the_offset_velocity_and_yaw_by_the_heading():
    # GIVEN heading east: 4 m forward, 1 m right, 2 m up; 1 m/s forward; yaw +10° relative
    d = decode(local(m.MAV_FRAME_BODY_OFFSET_NED, POS_VEL, pos=(4.0, 1.0, -2.0), vel=(1.0, 0.0, 0.0),
                     yaw=math.radians(10.0)), CTX)
    sp = d.setpoint
    # THEN the target is 4 m east and 1 m south of the vehicle, 2 m higher; flying east; heading 100°
    assert close(sp.pos_ned, (9.0, -1.0, -22.0)) and close(sp.vel_ned, (0.0, 1.0, 0.0))
    assert sp.yaw == pytest.approx(math.radians(100.0), abs=1e-6)


def test_body_ned_rotates_acceleration_too():
    d = decode(local(m.MAV_FRAME_BODY_NED, ACC, acc=(1.0, 0.0, 0.0)), CTX)
    assert close(d.setpoint.accel_ned, (0.0, 1.0, 0.0))


def test_yaw_is_wrapped():
    d = decode(local(m.MAV_FRAME_LOCAL_NED, POS_NED, pos=(0.0, 0.0, -1.0), yaw=math.radians(350.0)), CTX)
    assert d.setpoint.yaw == pytest.approx(math.radians(-10.0), abs=1e-6)


def test_global_velocity_only_needs_no_origin():
    msg = wire(m.MAVLink_set_position_target_global_int_message(0, SYS, COMP, m.MAV_FRAME_GLOBAL_INT, VEL_NED, 0, 0,
                                                                0, 1.0, 0, 0, 0, 0, 0, 0, 0))
    d = decode(msg, CTX._replace(origin=None, origin_alt_m=NAN))
    assert d.reason == "" and close(d.setpoint.vel_ned, (1.0, 0.0, 0.0)) and nan3(d.setpoint.pos_ned)


# ---------------------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("msg,needle", [
    (local(m.MAV_FRAME_LOCAL_NED, 0x1FF), "no position, velocity or acceleration"),
    (local(m.MAV_FRAME_LOCAL_NED, 0xDFF), "no position, velocity or acceleration"),
    (local(m.MAV_FRAME_LOCAL_NED, ACC | 512, acc=(1.0, 0.0, 0.0)), "FORCE_SET"),
    (local(m.MAV_FRAME_LOCAL_NED, POS_NED, pos=(NAN, 0.0, -1.0)), "NaN"),
    (local(m.MAV_FRAME_LOCAL_NED, VEL_NED, vel=(math.inf, 0.0, 0.0)), "NaN or inf"),
    (local(m.MAV_FRAME_LOCAL_NED, POS_NED, pos=(0.0, 0.0, -1.0), yaw=NAN), "NaN"),
    (local(m.MAV_FRAME_LOCAL_NED, 0x1F8 | 4 | 32 | 256 | 3072), "axis z"),
    (local(m.MAV_FRAME_LOCAL_NED, 0x1C0 | 2 | 3072), "position x and y"),
    (local(m.MAV_FRAME_GLOBAL_INT, POS_NED), "frame 5 not supported"),
    (local(12, POS_NED), "frame 12 not supported"),
    (local(m.MAV_FRAME_BODY_NED, POS_VEL), "BODY_NED carries no position"),
    (global_int(m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 47.4, 8.5, 10.0), "no terrain estimate"),
    (global_int(m.MAV_FRAME_LOCAL_NED, 47.4, 8.5, 10.0), "frame 1 not supported"),
    (global_int(m.MAV_FRAME_GLOBAL_INT, 95.0, 8.5, 10.0), "out of range"),
    (attitude(7, q=(0.0, 0.0, 0.0, 0.0)), "not a unit quaternion"),
    (attitude(7, q=(0.5, 0.0, 0.0, 0.0)), "not a unit quaternion"),
    (attitude(7, q=(NAN, 0.0, 0.0, 0.0)), "not a unit quaternion"),
    (attitude(7, thrust=1.2), "thrust outside [0, 1]"),
    (attitude(7, thrust=-0.1), "thrust outside [0, 1]"),
    (attitude(7, thrust=NAN), "NaN or inf in thrust"),
    (attitude(128 | 7), "no attitude and no body rates"),
    (attitude(128 | 4), "all three rates"),
    (attitude(128, rates=(NAN, 0.0, 0.0)), "NaN or inf in a body rate"),
    (attitude(3, rates=(0.0, 0.0, NAN)), "body_yaw_rate"),
    (attitude(7 | 32), "THRUST_BODY_SET"),
])
def test_refusals_say_why(msg, needle):
    # WHEN a setpoint the vehicle cannot fly exactly as asked arrives
    d = decode(msg, CTX)
    # THEN it is refused, and the reason names the message and the problem
    assert d.setpoint is None and needle in d.reason and d.reason.startswith(msg.get_type())


@pytest.mark.parametrize("ctx,msg,needle", [
    (CTX._replace(origin=None), global_int(m.MAV_FRAME_GLOBAL_INT, 47.4, 8.5, 500.0), "no global position origin"),
    (CTX._replace(origin_alt_m=NAN), global_int(m.MAV_FRAME_GLOBAL_INT, 47.4, 8.5, 500.0), "origin altitude"),
    (CTX._replace(home_alt_m=NAN), global_int(m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 47.4, 8.5, 5.0), "home"),
    (CTX._replace(pos_ned=(NAN, NAN, NAN)), local(m.MAV_FRAME_LOCAL_OFFSET_NED, POS_NED), "no position estimate"),
    (CTX._replace(yaw=NAN), local(m.MAV_FRAME_BODY_NED, VEL_BODY), "no heading estimate"),
])
def test_frames_that_need_an_estimate_refuse_without_one(ctx, msg, needle):
    d = decode(msg, ctx)
    assert d.setpoint is None and needle in d.reason


def test_reasons_do_not_carry_values_so_a_stream_reports_once():
    a = decode(attitude(7, thrust=1.5), CTX).reason
    b = decode(attitude(7, thrust=2.5), CTX).reason
    assert a == b


def test_a_non_offboard_message_is_refused():
    hb = m.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    assert "not an offboard setpoint" in decode(hb, CTX).reason


def test_the_legacy_adapter_still_serves_the_current_shell():
    d = offboard.decode_local_ned(local(m.MAV_FRAME_LOCAL_NED, VEL_NED, vel=(1.0, 0.0, 0.0), yaw=0.1))
    assert d.velocity_only and d.setpoint.vel_ned == (1.0, 0.0, 0.0) and d.reason == ""
    assert offboard.decode_local_ned(local(m.MAV_FRAME_BODY_NED, VEL_BODY)).setpoint is None
