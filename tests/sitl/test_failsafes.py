"""Failsafes in the real two-process SITL (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import time

import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
LAND_MODE = 4 << 16 | 6 << 24


def test_gcs_loss_lands_at_the_threshold(sitl_factory):
    # GIVEN a hovering vehicle, a GCS sending heartbeats at 1 Hz, and NAV_DLL_ACT = land after 5 s (PX4's minimum)
    sitl = sitl_factory("--auto-takeoff", "1.0", "--param", "NAV_DLL_ACT=3", "--param", "COM_DL_LOSS_T=5")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0) is not None
        end = time.monotonic() + 30.0
        hovering = False
        while time.monotonic() < end and not hovering:
            gcs.heartbeat()
            hovering = gcs.wait(lambda x: x.get_type() == "STATUSTEXT" and "takeoff complete" in x.text, 1.0) is not None
        assert hovering
        for _ in range(3):
            gcs.heartbeat()
            gcs.recv(1.0)
        # WHEN the heartbeats stop
        gcs.heartbeat()
        t_last = time.monotonic()
        land = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and x.custom_mode == LAND_MODE, 10.0)
        t_act = time.monotonic()
        # THEN the vehicle switches to LAND 5 s later (± 0.2 s), says why, and lands and disarms
        assert land is not None
        assert 4.8 <= t_act - t_last <= 5.2 + 0.05, t_act - t_last  # + one 20 Hz receive period
        assert gcs.wait_text("GCS link lost") is not None
        disarmed = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and not x.base_mode & 128, 15.0)
        assert disarmed is not None
    finally:
        gcs.close()


def _run(tmp_path, duration: float, *extra: str, speed: float = 0.0):
    """Fly the scripted mission (auto takeoff to 1 m at ~3.5 s) with both processes; return (truth, flight, events)."""
    import subprocess
    import sys
    from trirotor_sitl.logs import read_csv
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher",
           "--speed-factor", str(speed), "--duration", str(duration),
           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path), "--auto-ports",
           "--seed", "3", "--quiet", *extra]
    assert subprocess.run(cmd, timeout=300).returncode == 0
    truth, sim_events = read_csv(tmp_path / "truth.csv")
    flight, events = read_csv(tmp_path / "flight.csv")
    return truth, flight, events, sim_events


def _first(events, needle):
    return next((t for t, text in events if needle in text), None)


def test_sensor_stream_stop_cuts_the_motors_within_0_6_s(tmp_path):
    # GIVEN a hovering vehicle in real time WHEN the IMU stream stops at 12 s (HIL_SENSOR no longer sent)
    truth, flight, events, sim_events = _run(tmp_path, 15.0, "--fault", "accel:off@12", speed=1.0)
    t_fault = _first(sim_events, "fault 1:1")
    assert t_fault is not None
    # THEN the simulator sees disarmed actuator commands within 0.6 s of the fault (armed column of the truth log,
    # sim time runs at real time while the IMU is failed) and nothing after the fault was computed from a sample
    armed = truth["armed"].astype(int)
    after = truth["time_us"] > t_fault
    t_disarm = truth["time_us"][after & (armed == 0)][0]
    assert t_disarm - t_fault <= 600_000, (t_fault, t_disarm)
    assert any("sensor stream lost" in text for _, text in events)
    assert flight["time_us"].max() <= t_fault


def test_gps_loss_at_hover_lands(tmp_path):
    # GIVEN a hovering vehicle WHEN GPS is lost at 12 s THEN it lands (COM_POS_FS_ACT) and disarms
    truth, flight, events, _ = _run(tmp_path, 30.0, "--fault", "gps:off@12")
    assert _first(events, "failsafe: position lost") is not None
    t_land = _first(events, "failsafe action: land")
    assert t_land is not None and 12_000_000 <= t_land <= 14_000_000  # GPS timeout 1 s + one cycle
    assert _first(events, "auto-disarmed after landing") is not None
    assert not truth["crashed"].astype(int).any()


def test_battery_critical_lands_and_a_later_gcs_loss_does_not_override(sitl_factory):
    # GIVEN a GCS with NAV_DLL_ACT = hold (1) and a pack at 22 % that degrades (+0.5 Ω, 20x drain) in flight: its
    # voltage collapses, the onboard estimate goes critical (PX4: 7 %), the vehicle lands from 5 m
    # (a landing that at MPC_LAND_SPEED takes longer than the 5 s GCS-loss time)
    sitl = sitl_factory("--auto-takeoff", "5.0", "--battery-soc", "0.22", "--fault", "battery:wrong@6",
                        "--param", "NAV_DLL_ACT=1", "--param", "COM_DL_LOSS_T=5")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0) is not None
        end = time.monotonic() + 40.0
        critical = None
        while time.monotonic() < end and critical is None:
            gcs.heartbeat()
            gcs.recv(0.5)
            critical = gcs.wait_text("failsafe action: land", 0.5)
        assert critical is not None and "battery" in critical
        # WHEN the GCS goes silent during the battery landing
        gcs.recv(4.0)
        # THEN the GCS loss is noticed but does not replace the landing with a hold; it lands and disarms
        assert gcs.wait_text("failsafe: GCS link lost", 3.0) is not None
        assert gcs.wait_text("auto-disarmed after landing", 20.0) is not None
        assert not [t for t in gcs.texts if "failsafe action: hold" in t]
    finally:
        gcs.close()


def test_inject_failure_is_gated_and_forwarded_to_the_simulator(sitl_factory):
    # GIVEN a hovering vehicle and a GCS
    sitl = sitl_factory("--auto-takeoff", "1.0")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "STATUSTEXT" and "takeoff complete" in x.text, 30.0) is not None
        # WHEN a failure is injected with SYS_FAILURE_EN = 0 THEN it is refused with a reason
        acks, _ = gcs.command(m.MAV_CMD_INJECT_FAILURE, m.FAILURE_UNIT_SENSOR_GPS, m.FAILURE_TYPE_OFF, 0)
        assert [a.result for a in acks] == [m.MAV_RESULT_DENIED] and gcs.wait_text("SYS_FAILURE_EN") is not None
        # WHEN it is enabled and GPS is switched off THEN the simulator stops GPS and the vehicle lands on it
        assert gcs.set_param("SYS_FAILURE_EN", 1.0, m.MAV_PARAM_TYPE_INT32).param_value == 1.0
        # AND a stuck barometer and magnetometer (PX4's "continue on baro / mag stuck" cases) are accepted, and
        # cleared again with FAILURE_TYPE_OK
        for unit in (m.FAILURE_UNIT_SENSOR_BARO, m.FAILURE_UNIT_SENSOR_MAG):
            for ftype in (m.FAILURE_TYPE_STUCK, m.FAILURE_TYPE_OK):
                acks, _ = gcs.command(m.MAV_CMD_INJECT_FAILURE, unit, ftype, 0)
                assert [a.result for a in acks] == [m.MAV_RESULT_IN_PROGRESS, m.MAV_RESULT_ACCEPTED], (unit, acks)
        acks, _ = gcs.command(m.MAV_CMD_INJECT_FAILURE, m.FAILURE_UNIT_SENSOR_GPS, m.FAILURE_TYPE_OFF, 0)
        # THEN IN_PROGRESS at once, ACCEPTED once the simulator has applied it (not before)
        assert [a.result for a in acks] == [m.MAV_RESULT_IN_PROGRESS, m.MAV_RESULT_ACCEPTED], acks
        assert gcs.wait_text("failure injected: unit 4 type 1", 2.0) is not None
        assert gcs.wait_text("failsafe: position lost", 5.0) is not None
        assert gcs.wait_text("failsafe action: land", 3.0) is not None
        # AND a fault the simulator refuses (an instance that does not exist) comes back DENIED, not applied
        acks, _ = gcs.command(m.MAV_CMD_INJECT_FAILURE, m.FAILURE_UNIT_SYSTEM_MOTOR, m.FAILURE_TYPE_OFF, 9)
        assert [a.result for a in acks] == [m.MAV_RESULT_IN_PROGRESS, m.MAV_RESULT_DENIED], acks
        assert gcs.wait_text("refused by the simulator", 2.0) is not None
    finally:
        gcs.close()


def test_one_motor_out_terminates_within_0_4_s_of_loss_of_control(tmp_path):
    # GIVEN a hovering vehicle WHEN the tail rotor stops at 12 s
    truth, flight, events, _ = _run(tmp_path, 16.0, "--fault", "motor:off:1@12")
    t_term = _first(events, "flight terminated")
    assert t_term is not None
    # THEN the flight is terminated within 0.4 s of the loss of control: the true attitude beyond 60° or the true
    # body rate beyond 8 rad/s (the tail-rotor-out yaw spin), whichever comes first
    import numpy as np
    from trirotor_sitl.logs import euler
    r, p, _ = euler(truth["q_w"], truth["q_x"], truth["q_y"], truth["q_z"])
    rate = np.sqrt(truth["omega_x"] ** 2 + truth["omega_y"] ** 2 + truth["omega_z"] ** 2)
    lost = (np.maximum(np.abs(r), np.abs(p)) > np.radians(60)) | (rate > 8.0)
    beyond = truth["time_us"][lost & (truth["time_us"] > 12e6)]
    assert len(beyond) and 0 <= t_term - beyond[0] <= 400_000, (beyond[0], t_term)
    assert (truth["armed"][truth["time_us"] > t_term + 50_000] == 0).all()
