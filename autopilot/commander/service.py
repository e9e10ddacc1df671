"""Ground service while disarmed (pure): motor test, actuator test and the gyro / level calibrations, as PX4 does
them from MAV_CMD_DO_MOTOR_TEST, MAV_CMD_ACTUATOR_TEST, MAV_CMD_DO_SET_ACTUATOR and MAV_CMD_PREFLIGHT_CALIBRATION.

* **Motor test**: one rotor spins at a fraction of its range for a timeout (PX4 clamps it to 3 s) while the vehicle
  stays disarmed; arming or a new test ends it. A fraction above MAX_TEST_FRACTION is refused: one rotor of this
  airframe at full speed makes 95 % of the vehicle's weight and would tip it over.
* **Actuator test** (MAV_CMD_ACTUATOR_TEST, QGroundControl's Actuators page): a rotor at a value 0..1 of its range
  (at most MAX_TEST_FRACTION) or the tail servo at −1..1 of its travel, for a timeout (PX4's limit, 3 s; a
  timeout is required here: a test never ends by itself otherwise); NaN releases that actuator at once.
* **Servo hold** (MAV_CMD_DO_SET_ACTUATOR set 1): the tail servo held at a value −1..1 of its travel until the
  disarmed service ends (arming, or a NaN value).
* **Gyro calibration**: the mean gyro over CAL_SAMPLES IMU samples with the vehicle still (every sample's rate
  below CAL_STILL_RAD_S once the mean is taken out) becomes the gyro bias; motion restarts the average, and after
  CAL_TIMEOUT_S of motion the calibration fails.
* **Level calibration**: the mean accelerometer over the same window gives the board's roll and pitch offsets
  [rad] (the attitude the mounting adds); the vehicle stores them as SENS_BOARD_X_OFF / SENS_BOARD_Y_OFF.

Events use PX4's "[cal] …" wording, which QGroundControl parses. No I/O, no clock: times come from the samples.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final, NamedTuple

from autopilot.core.cycle import ImuSample
from autopilot.core.events import EventQueue
from autopilot.core.params import ParamDef
from autopilot.core.rotation import Vec3
from autopilot.core.types import Severity

PARAMS = [
    ParamDef("SENS_BOARD_X_OFF", 0.0, -45.0, 45.0, "deg", "Board roll offset: the roll the sensors are mounted at, "
             "taken out of every IMU and magnetometer sample (set by the level calibration)"),
    ParamDef("SENS_BOARD_Y_OFF", 0.0, -45.0, 45.0, "deg", "Board pitch offset (set by the level calibration)"),
]

MAX_TEST_S: Final = 3.0  # [s] PX4's motor-test timeout limit
MAX_TEST_FRACTION: Final = 0.5  # [-] of the rotor's speed range
CAL_SAMPLES: Final = 250  # 1 s at 250 Hz
CAL_STILL_RAD_S: Final = 0.05  # [rad/s] per-sample deviation from the mean that counts as motion
CAL_TIMEOUT_S: Final = 10.0  # [s]


class ServiceOutput(NamedTuple):
    """Actuator values to send while disarmed: rotor fractions 0..1 (NaN = off) and the servo −1..1."""

    rotor_fraction: Vec3
    servo: float


class CalibrationResult(NamedTuple):
    kind: str  # "gyro" or "level"
    gyro_bias_frd: Vec3  # [rad/s] (gyro)
    board_roll_pitch: tuple[float, float]  # [rad] (level)


@dataclass
class _Calibration:
    kind: str
    started_us: int
    n: int = 0
    gyro: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    accel: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    samples: list[Vec3] = field(default_factory=list)


class GroundService:
    """The disarmed-only tests and calibrations (module doc); what it has to say goes to the vehicle's event
    queue."""

    def __init__(self, events: EventQueue | None = None) -> None:
        self._motor: tuple[int, float, int] | None = None  # (rotor index 0..2, fraction, end time µs)
        self._servo = math.nan
        self._servo_end_us: int | None = None  # [µs] an actuator test's end (None: held until released)
        self._cal: _Calibration | None = None
        self._result: CalibrationResult | None = None  # the last finished calibration, until the vehicle takes it
        self.events = events if events is not None else EventQueue()

    def take_result(self) -> CalibrationResult | None:
        """The calibration finished since the last call (None: none); the vehicle applies it."""
        r, self._result = self._result, None
        return r

    @property
    def busy(self) -> str:
        """What is running ("" = nothing): arming is refused meanwhile, as PX4 refuses it during a calibration."""
        if self._cal is not None:
            return f"{self._cal.kind} calibration"
        return "motor test" if self._motor is not None else ""

    def motor_test(self, rotor: int, fraction: float, timeout_s: float, now_us: int) -> str:
        """Spin rotor (1-based, 1 = tail) at fraction of its range for timeout_s; '' or why refused."""
        if rotor not in (1, 2, 3):
            return f"motor test: motor {rotor} does not exist (1 tail, 2 front left, 3 front right)"
        if not (math.isfinite(fraction) and 0.0 <= fraction <= MAX_TEST_FRACTION):
            return f"motor test: throttle {fraction * 100:g} % outside 0..{MAX_TEST_FRACTION * 100:g} %"
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            return f"motor test: timeout {timeout_s:g} s must be > 0"
        t = min(timeout_s, MAX_TEST_S)
        self._motor = (rotor - 1, fraction, now_us + round(t * 1e6))
        self.events.say(f"motor test: motor {rotor} at {fraction * 100:.0f} % for {t:g} s", Severity.INFO)
        return ""

    def actuator_test(self, actuator: int, value: float, timeout_s: float, now_us: int) -> str:
        """MAV_CMD_ACTUATOR_TEST: ``actuator`` 1..3 a rotor (value 0..1 of its range), 4 the tail servo (−1..1);
        NaN releases it; '' or why refused."""
        if math.isnan(value):
            if actuator == 4:
                self._servo, self._servo_end_us = math.nan, None
            elif self._motor is not None and self._motor[0] == actuator - 1:
                self._motor = None
                self.events.say(f"motor test: motor {actuator} stopped", Severity.INFO)
            return ""
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            return f"actuator test: timeout {timeout_s:g} s must be > 0 (at most {MAX_TEST_S:g} s)"
        t = min(timeout_s, MAX_TEST_S)
        if actuator == 4:
            if not (math.isfinite(value) and -1.0 <= value <= 1.0):
                return f"actuator test: servo value {value:g} outside -1..1"
            self._servo, self._servo_end_us = value, now_us + round(t * 1e6)
            self.events.say(f"actuator test: tail servo at {value:+.2f} for {t:g} s", Severity.INFO)
            return ""
        return self.motor_test(actuator, value, t, now_us)

    def set_servo(self, value: float) -> str:
        """Hold the tail servo at value (−1..1 of its travel; NaN releases it); '' or why refused."""
        if math.isnan(value):
            self._servo, self._servo_end_us = math.nan, None
            return ""
        if not (math.isfinite(value) and -1.0 <= value <= 1.0):
            return f"actuator set: value {value:g} outside -1..1"
        self._servo, self._servo_end_us = value, None
        return ""

    def start_calibration(self, kind: str, now_us: int) -> str:
        if kind not in ("gyro", "level"):
            return f"calibration {kind!r} not supported"
        self._cal = _Calibration(kind, now_us)
        self.events.say(f"[cal] calibration started: 2 {kind}", Severity.INFO)
        return ""

    def stop_outputs(self) -> None:
        """The kill switch: motor and servo tests end; a calibration goes on (it moves nothing)."""
        self._motor, self._servo, self._servo_end_us = None, math.nan, None

    def cancel(self) -> None:
        """Arming (or a reset) ends every test; a calibration in progress fails."""
        if self._cal is not None:
            self.events.say(f"[cal] calibration failed: {self._cal.kind} (cancelled)", Severity.ERROR)
        self._cal, self._motor, self._servo, self._servo_end_us = None, None, math.nan, None

    def on_imu(self, s: ImuSample) -> None:
        c = self._cal
        if c is None:
            return
        if s.time_us - c.started_us > CAL_TIMEOUT_S * 1e6:
            self.events.say(f"[cal] calibration failed: {c.kind} (the vehicle kept moving)", Severity.ERROR)
            self._cal = None
            return
        c.samples.append(s.gyro_frd)
        for k in range(3):
            c.gyro[k] += s.gyro_frd[k]
            c.accel[k] += s.accel_frd[k]
        c.n += 1
        if c.n < CAL_SAMPLES:
            return
        mean = [g / c.n for g in c.gyro]
        if any(max(abs(w[k] - mean[k]) for k in range(3)) > CAL_STILL_RAD_S for w in c.samples):
            self._cal = _Calibration(c.kind, c.started_us)  # it moved: average again
            return
        a = [x / c.n for x in c.accel]
        roll, pitch = math.atan2(-a[1], -a[2]), math.atan2(a[0], math.hypot(a[1], a[2]))
        self._result = CalibrationResult(c.kind, (mean[0], mean[1], mean[2]), (roll, pitch))
        self.events.say(f"[cal] calibration done: {c.kind}", Severity.INFO)
        self._cal = None

    def output(self, now_us: int) -> ServiceOutput | None:
        """The actuator values to send now, or None when nothing is being tested."""
        m = self._motor
        if m is not None and now_us >= m[2]:
            self.events.say(f"motor test: motor {m[0] + 1} stopped", Severity.INFO)
            self._motor = m = None
        end = self._servo_end_us
        if end is not None and now_us >= end:
            self.events.say("actuator test: tail servo released", Severity.INFO)
            self._servo, self._servo_end_us = math.nan, None
        if m is None and math.isnan(self._servo):
            return None
        rot = [math.nan, math.nan, math.nan]
        if m is not None:
            rot[m[0]] = m[1]
        return ServiceOutput((rot[0], rot[1], rot[2]), 0.0 if math.isnan(self._servo) else self._servo)
