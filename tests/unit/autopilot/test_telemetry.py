"""Telemetry builders read only the vehicle's snapshot; every one of them builds a packable message (GIVEN / WHEN /
THEN)."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.mavlink import telemetry
from trirotor_sitl.inprocess import InProcessSitl

IDENT = telemetry.LinkIdentity(px4=True, battery_min=0.2)


@pytest.fixture(scope="module")
def snapshots():
    """A snapshot before any sample, one of a healthy vehicle on the ground and one in flight."""
    sitl = InProcessSitl(seed=2)
    first = sitl.vehicle.snapshot()
    assert sitl.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    ground = sitl.vehicle.snapshot()
    assert sitl.vehicle.requests.arm(False).result == 0 and sitl.vehicle.requests.takeoff(1.0).result == 0
    sitl.run(3.0)
    return first, ground, sitl.vehicle.snapshot()


@pytest.mark.parametrize("msg_id", sorted(set(telemetry.DEFAULT_RATES_HZ) | set(telemetry.BUILDERS)))
def test_every_stream_builds_or_says_nothing_yet(snapshots, msg_id):
    parser = m.MAVLink(None)
    for snap in snapshots:
        # WHEN the message is built from a snapshot
        msg = telemetry.build(msg_id, snap, IDENT)
        # THEN it is None (nothing to say yet) or a message of that id that packs and parses back
        if msg is None:
            continue
        assert msg.get_msgId() == msg_id
        back = parser.parse_buffer(msg.pack(m.MAVLink(None, srcSystem=1, srcComponent=1)))
        assert back and back[0].get_msgId() == msg_id


def test_a_healthy_vehicle_reports_position_and_health(snapshots):
    _, ground, flying = snapshots
    ss = telemetry.build(m.MAVLINK_MSG_ID_SYS_STATUS, ground, IDENT)
    assert ss.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK
    hb = telemetry.build(m.MAVLINK_MSG_ID_HEARTBEAT, flying, IDENT)
    assert hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED and hb.autopilot == m.MAV_AUTOPILOT_PX4
    gp = telemetry.build(m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, flying, IDENT)
    assert 700 < gp.relative_alt < 1300  # [mm] 3 s after a takeoff to 1 m


def test_sensor_and_actuator_streams_carry_plausible_values_in_flight(snapshots):
    # GIVEN a vehicle hovering near 1 m, 3 s after takeoff
    _, _, s = snapshots
    b = lambda mid: telemetry.build(mid, s, IDENT)  # noqa: E731
    # THEN HIGHRES_IMU reads about −g on z (FRD, hovering) with every field flagged, pressure in hPa
    imu = b(m.MAVLINK_MSG_ID_HIGHRES_IMU)
    assert -10.5 < imu.zacc < -9.0 and imu.fields_updated & 0x1FFF == 0b1101111111111 and 900 < imu.abs_pressure < 1100
    # AND the heights agree: ALTITUDE local ≈ relative ≈ 1 m, VFR_HUD and ALTITUDE AMSL equal
    alt = b(m.MAVLINK_MSG_ID_ALTITUDE)
    assert 0.7 < alt.altitude_local < 1.3 and abs(alt.altitude_relative - alt.altitude_local) < 0.05
    hud = b(m.MAVLINK_MSG_ID_VFR_HUD)
    assert abs(hud.alt - alt.altitude_amsl) < 1e-3 and 0 <= hud.heading < 360 and 30 <= hud.throttle <= 70
    # AND ODOMETRY's pose is LOCAL_NED with z = −1 m, velocity in the body frame
    od = b(m.MAVLINK_MSG_ID_ODOMETRY)
    assert od.frame_id == m.MAV_FRAME_LOCAL_NED and od.child_frame_id == m.MAV_FRAME_BODY_FRD and -1.3 < od.z < -0.7
    # AND the actuators: three rotors spinning (PWM inside 1000..2000), the servo near centre
    so = b(m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW)
    assert all(1100 < x < 1900 for x in (so.servo1_raw, so.servo2_raw, so.servo3_raw)) and 1300 < so.servo4_raw < 1700
    # AND the attitude target's collective thrust is near the hover fraction 0.5
    at = b(m.MAVLINK_MSG_ID_ATTITUDE_TARGET)
    assert 0.35 < at.thrust < 0.65
    # AND the estimator says attitude, velocity and position are good; vibration is small and nothing clipped
    es = b(m.MAVLINK_MSG_ID_ESTIMATOR_STATUS)
    assert es.flags & m.ESTIMATOR_ATTITUDE and es.flags & m.ESTIMATOR_POS_HORIZ_ABS and es.flags & m.ESTIMATOR_POS_VERT_ABS
    vib = b(m.MAVLINK_MSG_ID_VIBRATION)
    assert max(vib.vibration_x, vib.vibration_y, vib.vibration_z) < 5.0 and vib.clipping_2 == 0
    # AND a wind estimate exists in flight (light default wind: under 3 m/s)
    w = b(m.MAVLINK_MSG_ID_WIND_COV)
    assert w is not None and abs(w.wind_x) < 3.0 and abs(w.wind_y) < 3.0


def test_disarmed_outputs_are_the_disarmed_pwm_and_profiles_follow_px4(snapshots):
    _, ground, _ = snapshots
    so = telemetry.build(m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, ground, IDENT)
    assert (so.servo1_raw, so.servo2_raw, so.servo3_raw, so.servo4_raw) == (900, 900, 900, 1500)
    assert telemetry.build(m.MAVLINK_MSG_ID_WIND_COV, ground, IDENT) is None  # landed: no estimate
    normal, onboard = telemetry.StreamScheduler("normal"), telemetry.StreamScheduler("onboard")
    assert onboard.interval_s[m.MAVLINK_MSG_ID_ATTITUDE] == pytest.approx(0.01)  # PX4 onboard: 100 Hz
    assert normal.interval_s[m.MAVLINK_MSG_ID_HIGHRES_IMU] == 0.0  # normal: on request only
    normal.set_interval_us(m.MAVLINK_MSG_ID_HIGHRES_IMU, 20_000)  # SET_MESSAGE_INTERVAL on one link
    assert normal.interval_s[m.MAVLINK_MSG_ID_HIGHRES_IMU] == pytest.approx(0.02)
    assert onboard.interval_s[m.MAVLINK_MSG_ID_HIGHRES_IMU] == pytest.approx(0.02)  # (its own default: 50 Hz)
    with pytest.raises(ValueError):
        telemetry.StreamScheduler("fast")


def test_gps_raw_int_carries_the_ellipsoid_altitude_and_accuracies(snapshots):
    # GIVEN a vehicle hovering near 1 m
    _, ground, air = snapshots
    g0, g1 = (telemetry.build(m.MAVLINK_MSG_ID_GPS_RAW_INT, s, IDENT) for s in (ground, air))
    # THEN alt_ellipsoid is the altitude (no geoid separation in the simulated world, as in PX4 SITL), so a climb
    # judged on it registers like one judged on alt; h_acc / v_acc are eph / epv in mm
    for gps, snap in ((g0, ground), (g1, air)):
        assert gps.alt_ellipsoid == gps.alt != 0
        assert gps.h_acc == round(snap.gps.eph_m * 1000) > 0 and gps.v_acc == round(snap.gps.epv_m * 1000) > 0
    assert g1.alt_ellipsoid - g0.alt_ellipsoid > 300  # [mm] the climb to about 1 m, through GPS noise
