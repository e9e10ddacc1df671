"""Maintenance commands (pure): reboot and shutdown, calibrations, motor and actuator tests, as PX4 answers them
(docs/mavlink.md §6). Each returns (MAV_RESULT, reason, action): ``action`` is what the I/O shell must do once the
ACK is out ("reboot", "shutdown" or "")."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import CommandResult
from autopilot.core.types import Result

FORCE_MAGIC = 21196  # the force value MAVLink uses for ARM_DISARM; here also param6 of a forced reboot


def reboot(v, p: tuple[float, ...]) -> tuple[CommandResult | int, str, str]:
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: param1 0 nothing, 1 reboot the autopilot (the simulator keeps running),
    2 shut it down, 3 bootloader (none in SITL); refused while armed unless param6 = 21196."""
    what = p[0]
    if what == 0.0 or (math.isnan(what)):
        return Result.ACCEPTED, "", ""
    if what not in (1.0, 2.0, 3.0):
        return Result.DENIED, f"reboot: param1 = {what:g} must be 0, 1 (reboot), 2 (shutdown) or 3", ""
    if what == 3.0:
        return Result.UNSUPPORTED, "reboot to bootloader: there is no bootloader in SITL", ""
    why = v.requests.reboot_refusal(p[5] == FORCE_MAGIC)
    if why:
        return Result.DENIED, why, ""
    return Result.ACCEPTED, "rebooting" if what == 1.0 else "shutting down", "reboot" if what == 1.0 else "shutdown"


def calibration(v, p: tuple[float, ...]) -> tuple[CommandResult | int, str, str]:
    """MAV_CMD_PREFLIGHT_CALIBRATION: param1 1 = gyro, param2 1 = magnetometer, param5 1 = accelerometer (six
    sides), param5 2 = level horizon, param4 1 = RC (until an all-zero command ends it, as PX4), param7 1 = ESC;
    the others (ground pressure, airspeed, compass-motor) are UNSUPPORTED with the reason: the barometer needs no
    calibration here and the vehicle has no airspeed sensor."""
    vals = [0.0 if math.isnan(x) else x for x in p]
    if vals[0] == 1.0 and not any(vals[1:]):
        return v.requests.calibrate("gyro"), "", ""
    if vals[4] == 2.0 and not any(vals[:4]) and not any(vals[5:]):
        return v.requests.calibrate("level"), "", ""
    if vals[4] == 1.0 and not any(vals[:4]) and not any(vals[5:]):
        return v.requests.calibrate("accel"), "", ""
    if vals[1] == 1.0 and vals[0] == 0.0 and not any(vals[2:]):
        return v.requests.calibrate("mag"), "", ""
    if vals[6] == 1.0 and not any(vals[:6]):
        return v.requests.esc_calibration(), "", ""
    if vals[3] == 1.0 and not any(vals[:3]) and not any(vals[4:]):
        return v.requests.rc_calibration(True), "", ""
    if not any(vals):  # all zero: cancels a sensor calibration, ends an RC calibration (PX4)
        v.requests.cancel_calibration()
        return v.requests.rc_calibration(False), "", ""
    names = ("gyro", "magnetometer", "ground pressure", "RC", "accelerometer", "compass-motor / airspeed",
             "ESC / barometer")
    asked = [f"{names[i]} ({vals[i]:g})" for i in range(7) if vals[i]]
    return Result.UNSUPPORTED, ("calibration not supported: " + ", ".join(asked) +
                                " (gyro: param1 = 1, magnetometer: param2 = 1, RC: param4 = 1, accelerometer: param5 = 1, "
                                "level horizon: param5 = 2, ESC: param7 = 1)"), ""


def motor_test(v, p: tuple[float, ...]) -> tuple[CommandResult | int, str, str]:
    """MAV_CMD_DO_MOTOR_TEST: param1 motor (1-based), param2 throttle type (0 percent, 1 PWM), param3 value,
    param4 timeout [s]; param5 motor count > 1 (a sequence) is not supported."""
    motor, kind, value, timeout, count = p[0], p[1], p[2], p[3], p[4]
    if not all(math.isfinite(x) for x in (motor, kind, value, timeout)):
        return Result.DENIED, "motor test: motor, throttle type, value and timeout must be numbers", ""
    if math.isfinite(count) and count > 1:
        return Result.UNSUPPORTED, "motor test: sequences (param5 > 1) not supported: test one motor at a time", ""
    if kind == m.MOTOR_TEST_THROTTLE_PERCENT:
        frac = value / 100.0
    elif kind == m.MOTOR_TEST_THROTTLE_PWM:
        frac = (value - 1000.0) / 1000.0
    else:
        return Result.UNSUPPORTED, f"motor test: throttle type {kind:g} not supported (0 percent, 1 PWM)", ""
    return v.requests.motor_test(int(motor), frac, timeout), "", ""


# MAVLink ACTUATOR_OUTPUT_FUNCTION → this vehicle's actuators: MOTOR1..3 (1..3) the rotors (1 tail, 2 front left,
# 3 front right), SERVO1 (33) the tail servo (the service's actuator 4)
ACTUATOR_FUNCTIONS = {m.ACTUATOR_OUTPUT_FUNCTION_MOTOR1: 1, m.ACTUATOR_OUTPUT_FUNCTION_MOTOR2: 2,
                      m.ACTUATOR_OUTPUT_FUNCTION_MOTOR3: 3, m.ACTUATOR_OUTPUT_FUNCTION_SERVO1: 4}


def actuator_test(v, p: tuple[float, ...]) -> tuple[CommandResult | int, str, str]:
    """MAV_CMD_ACTUATOR_TEST (PX4's handleCommandActuatorTest): param1 value (motors 0..1, servo −1..1, NaN
    release), param2 timeout [s] (clamped to 3 s), param5 the output function (MOTOR1..3 = 1..3, SERVO1 = 33; PX4
    also takes its own functions + 1000: 1101..1103 the motors, 1201 the servo)."""
    value, timeout, function = p[0], p[1], p[4]
    if not math.isfinite(function):
        return Result.DENIED, "actuator test: param5 (the output function) must be a number", ""
    f = int(function + 0.5)
    if f >= 1000:  # PX4's own output functions: Motor1 = 101, Servo1 = 201
        f = {1101: 1, 1102: 2, 1103: 3, 1201: 33}.get(f, -1)
    actuator = ACTUATOR_FUNCTIONS.get(f)
    if actuator is None:
        return Result.UNSUPPORTED, (f"actuator test: no output function {function:g} on this vehicle (motors 1..3, "
                                    "the tail servo 33)"), ""
    return v.requests.actuator_test(actuator, value, timeout), "", ""


def set_actuator(v, p: tuple[float, ...]) -> tuple[CommandResult | int, str, str]:
    """MAV_CMD_DO_SET_ACTUATOR: param1 = actuator set 1 = the tail servo (−1..1, NaN no change); the other sets
    drive nothing on this vehicle and must be NaN or 0."""
    if any(math.isfinite(x) and x != 0.0 for x in p[1:6]):
        return Result.UNSUPPORTED, "actuator set: only set 1 (the tail servo) exists on this vehicle", ""
    return v.requests.set_actuator(p[0]), "", ""
