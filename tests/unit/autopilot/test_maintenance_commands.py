"""Reboot, calibrations, motor and actuator tests through the command protocol, on the in-process vehicle (GIVEN /
WHEN / THEN)."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as m

from autopilot.mavlink.commands import Command, CommandHandler
from autopilot.mavlink.telemetry import StreamScheduler
from trirotor_sitl.inprocess import InProcessSitl

NAN = math.nan


def cmd(c: int, *p: float) -> Command:
    return Command(c, tuple(p) + (NAN,) * (7 - len(p)), (245, 190))


@pytest.fixture
def ground():
    s = InProcessSitl(seed=4)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    return s, CommandHandler(s.vehicle, StreamScheduler())


def texts(out) -> list[str]:
    return [e.text for e in out.events]


def test_reboot_is_refused_while_armed_unless_forced(ground):
    s, h = ground
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and out.action == "reboot"  # disarmed: fine
    assert h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 5.0).result == m.MAV_RESULT_ACCEPTED
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, 0, 0, 0, 0), 10.0)
    assert out.result == m.MAV_RESULT_DENIED and out.action == "" and "armed" in out.reason
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, 0, 0, 0, 21196), 20.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and out.action == "reboot"
    assert h.handle(cmd(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 3), 30.0).result == m.MAV_RESULT_UNSUPPORTED
    assert h.handle(cmd(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 7), 40.0).result == m.MAV_RESULT_DENIED


def test_gyro_calibration_sets_the_bias_from_a_still_second(ground):
    # GIVEN a vehicle still on the ground
    s, h = ground
    v = s.vehicle
    # WHEN a gyro calibration is asked
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_CALIBRATION, 1, 0, 0, 0, 0, 0, 0), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and any("[cal] calibration started: 2 gyro" in t for t in texts(out))
    # THEN arming waits for it, and after a second of samples it is done: CAL_GYRO0_*OFF hold the true gyro bias
    # and the estimator's own bias estimate starts again from zero
    assert "calibration in progress" in v.requests.arm(False).reason
    assert s.run_until(lambda s: any("[cal] calibration done: gyro" in e.text for e in s.events), 10.0)
    # (250 samples of 0.014 rad/s white noise average to 0.001 rad/s; the simulated turn-on bias is ~0.009 rad/s)
    cal_b = [v.params[f"CAL_GYRO0_{a}OFF"] for a in "XYZ"]
    true_b = s.core.imu.gyro_bias_frd
    assert max(abs(a - b) for a, b in zip(cal_b, true_b)) < 0.003, (cal_b, true_b)
    assert max(abs(b) for b in v.snapshot().estimate.gyro_bias_frd) < 0.003
    assert any("[cal] gyro bias" in e.text for e in s.events)


def test_level_calibration_stores_board_offsets_near_zero_on_a_level_vehicle(ground):
    s, h = ground
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2, 0, 0), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED
    s.run(1.5)
    assert any("[cal] calibration done: level" in e.text for e in s.events)
    p = s.vehicle.params
    assert abs(p["SENS_BOARD_X_OFF"]) < 0.5 and abs(p["SENS_BOARD_Y_OFF"]) < 0.5  # [deg] sitting level


def test_the_other_calibrations_are_unsupported_with_a_reason(ground):
    _, h = ground
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 1, 0, 0, 0, 0), 0.0)
    assert out.result == m.MAV_RESULT_UNSUPPORTED and "ground pressure" in out.reason and "param1 = 1" in out.reason
    out = h.handle(cmd(m.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 0, 1, 0), 0.0)
    assert out.result == m.MAV_RESULT_UNSUPPORTED and "compass-motor" in out.reason


def test_motor_test_spins_one_rotor_for_its_timeout_then_stops(ground):
    # GIVEN a disarmed vehicle WHEN motor 2 is tested at 20 % for 0.5 s
    s, h = ground
    out = h.handle(cmd(m.MAV_CMD_DO_MOTOR_TEST, 2, 0, 20, 0.5, 0, 0), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED
    s.run(0.25)
    r = s.step()
    # THEN only rotor 2 is commanded (0.2 of its range) while the vehicle stays disarmed, and it stops after 0.5 s
    assert r.actuators.rotor_speed_cmd[1] == pytest.approx(0.2 * s.vehicle.model.omega_max)
    assert r.actuators.rotor_speed_cmd[0] == 0.0 and r.actuators.rotor_speed_cmd[2] == 0.0
    assert not s.vehicle.snapshot().armed
    s.run(0.5)
    assert s.step().actuators.rotor_speed_cmd == (0.0, 0.0, 0.0)
    assert any("motor test: motor 2 stopped" in e.text for e in s.events)


@pytest.mark.parametrize("params,result,needle", [
    ((4, 0, 20, 1), m.MAV_RESULT_DENIED, "does not exist"),
    ((1, 0, 80, 1), m.MAV_RESULT_DENIED, "outside"),
    ((1, 0, 20, 1, 3), m.MAV_RESULT_UNSUPPORTED, "one motor at a time"),
    ((1, 2, 20, 1), m.MAV_RESULT_UNSUPPORTED, "throttle type"),
    ((1, 0, NAN, 1), m.MAV_RESULT_DENIED, "numbers"),
])
def test_bad_motor_tests_are_refused(ground, params, result, needle):
    _, h = ground
    out = h.handle(cmd(m.MAV_CMD_DO_MOTOR_TEST, *params), 0.0)
    assert out.result == result and needle in out.reason, out


def test_servo_test_holds_the_tail_servo_and_is_refused_when_armed(ground):
    s, h = ground
    assert h.handle(cmd(m.MAV_CMD_DO_SET_ACTUATOR, 0.5, NAN, NAN, NAN, NAN, NAN, 0), 0.0).result == 0
    r = s.step()
    assert r.actuators.tilt_cmd == pytest.approx(0.5 * s.vehicle.model.tilt_max)
    assert h.handle(cmd(m.MAV_CMD_DO_SET_ACTUATOR, 1.5), 1.0).result == m.MAV_RESULT_DENIED
    assert h.handle(cmd(m.MAV_CMD_DO_SET_ACTUATOR, NAN, 0.3), 2.0).result == m.MAV_RESULT_UNSUPPORTED
    h.handle(cmd(m.MAV_CMD_DO_SET_ACTUATOR, NAN), 3.0)  # released
    assert s.step().actuators.armed is False
    assert s.vehicle.requests.arm(False).result == 0
    out = h.handle(cmd(m.MAV_CMD_DO_SET_ACTUATOR, 0.2), 4.0)
    assert out.result == m.MAV_RESULT_TEMPORARILY_REJECTED and "armed" in out.reason


def test_actuator_test_spins_a_motor_or_moves_the_servo_for_its_timeout_as_qgroundcontrol_asks(ground):
    # GIVEN a disarmed vehicle WHEN QGroundControl's Actuators page tests MOTOR3 (function 3) at 0.15 for 1 s
    s, h = ground
    w_max, tilt_max = s.vehicle.model.omega_max, s.vehicle.model.tilt_max
    out = h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, 0.15, 1.0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_MOTOR3), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED, out
    s.run(0.5)
    # THEN rotor 3 alone runs at 0.15 of its range, the vehicle stays disarmed, and it stops after the timeout
    assert s.step().actuators.rotor_speed_cmd == (0.0, 0.0, pytest.approx(0.15 * w_max))
    assert not s.vehicle.snapshot().armed
    s.run(0.6)
    assert s.step().actuators.rotor_speed_cmd == (0.0, 0.0, 0.0)
    # WHEN the tail servo (SERVO1, 33) is tested at −0.5 for 10 s THEN it moves, for PX4's 3 s at most
    assert h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, -0.5, 10.0, 0, 0, 33), 1.0).result == m.MAV_RESULT_ACCEPTED
    s.run(2.9)
    assert s.step().actuators.tilt_cmd == pytest.approx(-0.5 * tilt_max)
    s.run(0.2)
    assert s.step().actuators.armed is False
    # AND NaN releases a motor at once (PX4's ACTION_RELEASE_CONTROL); PX4's own function numbers work too
    assert h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, 0.2, 2.0, 0, 0, 1101), 2.0).result == m.MAV_RESULT_ACCEPTED
    assert s.step().actuators.rotor_speed_cmd[0] == pytest.approx(0.2 * w_max)
    assert h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, NAN, 0.0, 0, 0, 1), 3.0).result == m.MAV_RESULT_ACCEPTED
    assert s.step().actuators.rotor_speed_cmd == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("params,result,needle", [
    ((0.2, 1.0, 0, 0, 4), m.MAV_RESULT_UNSUPPORTED, "no output function"),  # MOTOR4: a trirotor has three
    ((0.2, 1.0, 0, 0, 34), m.MAV_RESULT_UNSUPPORTED, "no output function"),
    ((0.9, 1.0, 0, 0, 1), m.MAV_RESULT_DENIED, "outside"),  # one rotor at 90 % would tip the vehicle over
    ((1.5, 1.0, 0, 0, 33), m.MAV_RESULT_DENIED, "outside"),
    ((0.2, 0.0, 0, 0, 1), m.MAV_RESULT_DENIED, "timeout"),  # a test that never ends is refused
    ((0.2, NAN, 0, 0, 1), m.MAV_RESULT_DENIED, "timeout"),
    ((0.2, 1.0, 0, 0, NAN), m.MAV_RESULT_DENIED, "param5"),
])
def test_bad_actuator_tests_are_refused_with_the_reason(ground, params, result, needle):
    s, h = ground
    out = h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, *params), 0.0)
    assert out.result == result and needle in out.reason, out
    assert s.step().actuators.armed is False  # nothing moved


def test_actuator_and_motor_tests_are_denied_while_armed_or_disabled(ground):
    s, h = ground
    # GIVEN COM_MOT_TEST_EN 0 THEN both tests are DENIED with the reason (PX4)
    s.vehicle.params.set("COM_MOT_TEST_EN", 0)
    out = h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, 0.2, 1.0, 0, 0, 1), 0.0)
    assert out.result == m.MAV_RESULT_DENIED and "COM_MOT_TEST_EN" in out.reason
    assert h.handle(cmd(m.MAV_CMD_DO_MOTOR_TEST, 1, 0, 20, 1), 1.0).result == m.MAV_RESULT_DENIED
    s.vehicle.params.set("COM_MOT_TEST_EN", 1)
    # GIVEN an armed vehicle THEN an actuator test is DENIED, as PX4's commander answers it
    assert s.vehicle.requests.arm(False).result == 0
    out = h.handle(cmd(m.MAV_CMD_ACTUATOR_TEST, 0.2, 1.0, 0, 0, 1), 2.0)
    assert out.result == m.MAV_RESULT_DENIED and "armed" in out.reason


def test_a_reboot_binds_the_free_port_it_got_again():
    # GIVEN an autopilot started on a free HIL port (udpin:...:0) that got port 40123
    from autopilot.app.cli import _same_port
    argv = ["--sim", "udpin:127.0.0.1:0", "--gcs", "none"]
    # THEN its reboot asks for that port, and a fixed port or another argument is left alone
    assert _same_port(argv, "udpin:127.0.0.1:0", ("127.0.0.1", 40123)) == ["--sim", "udpin:127.0.0.1:40123",
                                                                              "--gcs", "none"]
    assert _same_port(["--sim=udpin:127.0.0.1:0"], "udpin:127.0.0.1:0", ("127.0.0.1", 5)) == ["--sim=udpin:127.0.0.1:5"]
    assert _same_port(["--sim", "udpin:127.0.0.1:14560"], "udpin:127.0.0.1:14560", ("127.0.0.1", 14560)) == \
        ["--sim", "udpin:127.0.0.1:14560"]
