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
* **Level calibration**: the mean (calibrated) accelerometer over the same window gives the board's roll and pitch
  offsets [rad] (the attitude the mounting adds); the vehicle stores them as SENS_BOARD_X_OFF / SENS_BOARD_Y_OFF.
* **Accelerometer and magnetometer calibrations**: PX4's six sides (commander/calibration.py): the vehicle held
  still on each side (accelerometer), or turned about the vertical on each (magnetometer); the fit becomes the
  CAL_ACC0_* / CAL_MAG0_* values. A person has SIX_SIDE_TIMEOUT_S for all six.

Events use PX4's "[cal] …" wording, which QGroundControl parses. No I/O, no clock: times come from the samples.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final, NamedTuple

from autopilot.commander.calibration import AccelFit, MagFit, SixSide, fit_accel, fit_mag
from autopilot.commander.esc_calibration import EscCalibration
from autopilot.core.cycle import ImuSample, MagSample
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
SIX_SIDE_TIMEOUT_S: Final = 180.0  # [s] for all six sides


class ServiceOutput(NamedTuple):
    """Actuator values to send while disarmed: rotor fractions 0..1 (NaN = off) and the servo −1..1."""

    rotor_fraction: Vec3
    servo: float


class CalibrationResult(NamedTuple):
    kind: str  # "gyro", "level", "accel" or "mag"
    gyro_bias_frd: Vec3  # [rad/s] (gyro)
    board_roll_pitch: tuple[float, float]  # [rad] (level)
    accel: AccelFit | None = None
    mag: MagFit | None = None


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
        self._six: SixSide | None = None
        self._esc: EscCalibration | None = None
        self._six_started_us = 0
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
        if self._six is not None:
            return ("accelerometer" if self._six.kind == "accel" else "magnetometer") + " calibration"
        if self._esc is not None:
            return "ESC calibration"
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
        if kind not in ("gyro", "level", "accel", "mag"):
            return f"calibration {kind!r} not supported"
        if self.busy:
            return f"calibration refused: {self.busy} in progress"
        self.events.say(f"[cal] calibration started: 2 {kind}", Severity.INFO)
        if kind in ("accel", "mag"):
            self._six, self._six_started_us = SixSide(kind), now_us
            self.events.say(self._six.pending(), Severity.INFO)
            self.events.say("[cal] hold vehicle still on a pending side", Severity.INFO)
        else:
            self._cal = _Calibration(kind, now_us)
        return ""

    def start_esc_calibration(self, now_us: int, battery_connected: bool) -> str:
        """PX4's ESC calibration (commander/esc_calibration.py): '' or why refused."""
        if self.busy:
            return f"calibration refused: {self.busy} in progress"
        self._esc = EscCalibration(now_us, battery_connected)
        self.on_battery(now_us, battery_connected)
        return ""

    def on_battery(self, now_us: int, connected: bool) -> None:
        """Once a cycle: whether a battery is connected (the ESC calibration waits for it)."""
        e = self._esc
        if e is None:
            return
        for text in e.update(now_us, connected):
            self.events.say(text, Severity.ERROR if "failed" in text else Severity.INFO)
        if e.finished:
            self._esc = None

    def stop_outputs(self) -> None:
        """The kill switch: motor and servo tests end, an ESC calibration fails; a sensor calibration goes on
        (it moves nothing)."""
        self._motor, self._servo, self._servo_end_us = None, math.nan, None
        if self._esc is not None:
            self._esc = None
            self.events.say("[cal] calibration failed: esc (kill switch)", Severity.ERROR)

    def cancel(self) -> None:
        """Arming (or a reset) ends every test; a calibration in progress fails."""
        if self._cal is not None:
            self.events.say(f"[cal] calibration failed: {self._cal.kind} (cancelled)", Severity.ERROR)
        if self._six is not None:
            self.events.say(f"[cal] calibration failed: {self._six.kind} (cancelled)", Severity.ERROR)
        if self._esc is not None:
            self.events.say("[cal] calibration failed: esc (cancelled)", Severity.ERROR)
        self._esc = None
        self._cal, self._six, self._motor, self._servo, self._servo_end_us = None, None, None, math.nan, None

    def cancel_calibration(self) -> bool:
        """A person cancelled (an all-zero PREFLIGHT_CALIBRATION, MAVSDK's cancel): the running calibration ends,
        nothing is stored. True when one was running."""
        if self._cal is None and self._six is None and self._esc is None:
            return False
        self._cal = self._six = self._esc = None
        self.events.say("[cal] calibration cancelled", Severity.INFO)
        return True

    def on_six_side(self, raw: ImuSample, mag: MagSample | None, dt_s: float) -> None:
        """A raw IMU sample (and the raw magnetometer's, when one came) for a six-side calibration."""
        six = self._six
        if six is None:
            return
        if raw.time_us - self._six_started_us > SIX_SIDE_TIMEOUT_S * 1e6:
            self.events.say(f"[cal] calibration failed: {six.kind} (timed out: "
                            f"{len(six.side_data)} of 6 sides in {SIX_SIDE_TIMEOUT_S:g} s)", Severity.ERROR)
            self._six = None
            return
        for text in six.update(raw.accel_frd, raw.gyro_frd, mag.field_frd_gauss if mag is not None else None,
                               dt_s):
            self.events.say(text, Severity.INFO)
        if not six.done:
            return
        self._six = None
        try:
            if six.kind == "accel":
                self._result = CalibrationResult("accel", (0.0, 0.0, 0.0), (0.0, 0.0), accel=fit_accel(six.side_data))
            else:
                self._result = CalibrationResult("mag", (0.0, 0.0, 0.0), (0.0, 0.0),
                                                 mag=fit_mag([m for v in six.side_data.values() for m in v]))
        except (ValueError, ArithmeticError) as e:
            self.events.say(f"[cal] calibration failed: {six.kind} ({e})", Severity.ERROR)
            return
        self.events.say(f"[cal] calibration done: {six.kind}", Severity.INFO)

    def on_imu(self, s: ImuSample, corrected_accel: Vec3 | None = None) -> None:
        """A raw IMU sample for the gyro calibration; the level calibration averages ``corrected_accel`` (the
        accelerometer after its own calibration; the raw one when None)."""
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
            c.accel[k] += (corrected_accel if corrected_accel is not None else s.accel_frd)[k]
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
        if self._esc is not None:  # every motor at the calibration's maximum or minimum, the servo centred
            f = self._esc.output(now_us)
            return ServiceOutput((f, f, f), 0.0)
        if m is None and math.isnan(self._servo):
            return None
        rot = [math.nan, math.nan, math.nan]
        if m is not None:
            rot[m[0]] = m[1]
        return ServiceOutput((rot[0], rot[1], rot[2]), 0.0 if math.isnan(self._servo) else self._servo)
