"""Sensor calibration as PX4 does it, the whole stack in one process (issue 24), judged on the simulator's injected
errors and on truth (GIVEN / WHEN / THEN): a board with gyro offsets, accelerometer offsets, scale errors and
misalignment, magnetometer hard and soft iron and a tilted mounting (simulator/sensors/errors.py) is refused
arming, then calibrated the way a person does it with QGroundControl — gyro, accelerometer on six sides held
still, magnetometer turned on six sides, level horizon — by a test holding the vehicle (simulator/bench.py)."""
from __future__ import annotations

import math

import pytest

from autopilot.commander.calibration import SIDE_AXIS, SIDES
from autopilot.core.rotation import euler_from_quat
from trirotor_sitl.inprocess import InProcessSitl

UNCALIBRATED = {"CAL_GYRO0_ID": 0, "CAL_ACC0_ID": 0, "CAL_MAG0_ID": 0}


class Holder:
    """A person holding the vehicle and reading the ground station's "[cal]" messages."""

    def __init__(self, s: InProcessSitl) -> None:
        self.s = s
        self.bench = s.core.start_bench()
        self.mark = len(s.events)

    def texts(self) -> list[str]:
        return [e.text for e in self.s.events[self.mark:]]

    def wait_for(self, text: str, timeout_s: float) -> bool:
        """Run until a message with ``text`` comes after the last one waited for (then the next wait reads on
        from just after it)."""
        def hit(s: InProcessSitl) -> int | None:
            return next((i for i in range(self.mark, len(s.events)) if text in s.events[i].text), None)
        ok = hit(self.s) is not None or self.s.run_until(lambda s: hit(s) is not None, timeout_s)
        if ok:
            self.mark = hit(self.s) + 1
        return ok

    def six_sides(self, kind: str) -> None:
        for side in SIDES:
            self.bench.hold_side(side)
            if kind == "mag":  # on the side until it is seen, then turned about the vertical (90°/s)
                assert self.wait_for(f"[cal] {side} orientation detected", 5.0), side
                rate = [0.0, 0.0, 0.0]
                rate[SIDE_AXIS[side][0]] = math.radians(90.0)
                self.bench.spin((rate[0], rate[1], rate[2]))
            assert self.wait_for(f"[cal] {side} side done, rotate to a different side", 12.0), side
        assert self.wait_for(f"[cal] calibration done: {kind}", 1.0)
        self.bench.hold_side("down", yaw=0.4)  # put back down
        self.s.run(2.0)


def attitude_error_deg(s: InProcessSitl) -> tuple[float, float, float]:
    e = euler_from_quat(s.vehicle.snapshot().estimate.q_ned_frd)
    t = euler_from_quat(s.core.truth().q_ned_frd)
    d = [math.degrees(a - b) for a, b in zip(e, t)]
    d[2] = (d[2] + 180.0) % 360.0 - 180.0
    return (d[0], d[1], d[2])


def settled(seed: int, **params) -> InProcessSitl:
    s = InProcessSitl(seed=seed, params=params, sensor_errors=True)
    s.run(5.0)
    return s


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 8])
def test_an_uncalibrated_board_is_refused_then_calibrated_to_stated_residuals(seed, record_property):
    # GIVEN a board with sensor errors and no calibration
    s = settled(seed, **UNCALIBRATED)
    v = s.vehicle
    why = v.requests.arm(False).reason
    for name in ("gyro 0 uncalibrated", "accelerometer 0 uncalibrated", "magnetometer 0 uncalibrated"):
        assert name in why, why
    err, p = s.core.errors, v.params
    # WHEN a person calibrates the gyro (still), the accelerometer (six sides), the magnetometer (six sides, turned)
    # and the level horizon (level)
    assert v.requests.calibrate("gyro").result == 0 and s.run_until(
        lambda s: any("calibration done: gyro" in e.text for e in s.events), 5.0)
    true_gyro = [a + b for a, b in zip(err.gyro_offset, s.core.imu.gyro_bias_frd)]
    h = Holder(s)
    assert v.requests.calibrate("accel").result == 0
    h.six_sides("accel")
    assert v.requests.calibrate("mag").result == 0
    h.six_sides("mag")
    assert v.requests.calibrate("level").result == 0 and h.wait_for("calibration done: level", 5.0)
    s.core.bench = None  # on the ground again
    s.run(20.0)
    # THEN every sensor is calibrated and arming is allowed
    assert all(int(p[k]) != 0 for k in UNCALIBRATED) and v.prearm_failures() == [], v.prearm_failures()
    # AND the residuals against the injected errors are within the stated bounds (docs/calibration.md):
    # gyro 0.003 rad/s (1 s of 0.014 rad/s noise plus the bias walk); accelerometer offsets 0.1 m/s² (the bias
    # walk over the procedure, ~0.02, and the 1 % misalignment a per-axis fit cannot take out) and scale 0.5 %;
    # hard iron 0.01 gauss (2 % of the field); the estimate's roll and pitch 0.5° and heading 3° of truth
    gyro_res = max(abs(p[f"CAL_GYRO0_{a}OFF"] - true_gyro[i]) for i, a in enumerate("XYZ"))
    acc_off_res = max(abs(p[f"CAL_ACC0_{a}OFF"] - err.accel_offset[i]) for i, a in enumerate("XYZ"))
    acc_scale_res = max(abs(p[f"CAL_ACC0_{a}SCALE"] * err.accel_scale[i] - 1.0) for i, a in enumerate("XYZ"))
    hard_res = max(abs(p[f"CAL_MAG0_{a}OFF"] - err.mag_hard_iron[i]) for i, a in enumerate("XYZ"))
    att = attitude_error_deg(s)
    assert gyro_res < 0.003 and acc_off_res < 0.1 and acc_scale_res < 0.005 and hard_res < 0.01, \
        (gyro_res, acc_off_res, acc_scale_res, hard_res)
    assert abs(att[0]) < 0.5 and abs(att[1]) < 0.5 and abs(att[2]) < 3.0, att
    record_property("figure", f"gyro {gyro_res:.4f} rad/s, accel offset {acc_off_res:.3f} m/s2 scale "
                              f"{100 * acc_scale_res:.2f} %, hard iron {hard_res:.4f} G, attitude "
                              f"{att[0]:+.2f}/{att[1]:+.2f}/{att[2]:+.2f} deg")


@pytest.mark.slow
def test_without_calibration_the_same_errors_tilt_and_turn_the_estimate():
    # GIVEN the same board (seed 3) taken as calibrated as it came (CAL_* ids set, offsets zero)
    s = settled(3)
    s.run(20.0)
    # THEN the estimate is off by what the errors make it (the reason calibration exists; compare the test above)
    att = attitude_error_deg(s)
    assert max(abs(att[0]), abs(att[1])) > 1.0 or abs(att[2]) > 5.0, att


@pytest.mark.slow
def test_bad_calibration_requests_keep_the_old_calibration():
    s = settled(3, **UNCALIBRATED)
    v = s.vehicle
    h = Holder(s)
    # WHEN an accelerometer calibration is cancelled after two sides / THEN "[cal] calibration cancelled" and
    # nothing is stored
    assert v.requests.calibrate("accel").result == 0
    for side in ("down", "up"):
        h.bench.hold_side(side)
        assert h.wait_for(f"{side} side done", 12.0)
    v.requests.cancel_calibration()
    s.run(0.01)  # (said in the next cycle)
    assert any(e.text == "[cal] calibration cancelled" for e in s.events)
    assert int(v.params["CAL_ACC0_ID"]) == 0 and v.params["CAL_ACC0_XOFF"] == 0.0
    # AND a second calibration cannot start over a running one; a side held while moving is not taken
    assert v.requests.calibrate("accel").result == 0
    assert "in progress" in v.requests.calibrate("mag").reason
    h.bench.spin((0.0, 0.0, math.radians(30.0)))  # level but turning: the "down" side is never measured
    h.s.run(5.0)
    assert not any("down side done" in t for t in h.texts())
    # AND a calibration while armed is refused (a board already calibrated, armed)
    s2 = InProcessSitl(seed=3)
    assert s2.run_until(lambda s: not s.vehicle.prearm_failures(), 30.0)
    assert s2.vehicle.requests.arm(False).result == 0
    r = s2.vehicle.requests.calibrate("accel")
    assert r.result != 0 and "armed" in r.reason


@pytest.mark.slow
def test_esc_calibration_holds_maximum_until_the_battery_is_connected_then_minimum():
    # GIVEN a calibrated vehicle on the bench (props off)
    s = InProcessSitl(seed=2)
    assert s.run_until(lambda s: not s.vehicle.prearm_failures(), 30.0)
    v, h = s.vehicle, Holder(s)
    w_max = s.model.omega_max
    def ask() -> None:  # as a ground station gets it: the answer, and what the vehicle said with it
        r = v.requests.esc_calibration()
        assert r.result == 0, r.reason
        s.events.extend(r.events)
    # WHEN an ESC calibration is asked with the battery connected / THEN PX4's refusal
    ask()
    assert h.wait_for("[cal] calibration failed: Disconnect battery and try again", 0.1)
    # WHEN the battery is unplugged and the calibration asked again / THEN every motor at its maximum, asking for it
    s.core.battery_connected = False
    s.run(2.0)
    ask()
    assert h.wait_for("[cal] Connect battery now", 0.1)
    s.run(2.0)
    assert s.last.actuators.armed and s.last.actuators.rotor_speed_cmd == (w_max, w_max, w_max)
    assert "ESC calibration in progress" in v.requests.arm(False).reason
    # WHEN it is plugged in / THEN maximum for 3 s more, then minimum, then done; outputs off after
    s.core.battery_connected = True
    assert h.wait_for("[cal] Battery connected", 1.0)
    t_on = s.time_us
    s.run(2.5)
    assert s.last.actuators.rotor_speed_cmd == (w_max, w_max, w_max)
    s.run(1.0)
    assert s.last.actuators.rotor_speed_cmd == (0.0, 0.0, 0.0)
    assert h.wait_for("[cal] calibration done: esc", 4.0)
    assert 5.9 < (s.time_us - t_on) * 1e-6 < 6.6
    s.run(0.1)
    assert not s.last.actuators.armed
    # AND without a battery within 20 s it fails with PX4's message
    s.core.battery_connected = False
    s.run(2.0)
    ask()
    assert h.wait_for("[cal] calibration failed: Timeout waiting for battery", 21.0)
