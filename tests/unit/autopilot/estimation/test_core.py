"""Estimator core: shared state, still-vehicle averages, the specific-force history and GPS tilt aid, reset (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest

from autopilot.estimation.params import REJECT_REASONS, RESET_REASONS
from tests.unit.autopilot.estimation.support import initialised_core, make_core


def test_gps_tilt_error_is_used_only_while_the_gps_velocity_is_fresh():
    # GIVEN a core whose GPS model accepted a velocity at 1 s and found a tilt error from it
    core = make_core(gps_timeout_us=1_000_000)
    assert core.gps_tilt_error_ned(0) is None  # no GPS velocity yet
    core.gps_vel_us = 1_000_000
    core.gps_tilt_err_ned = (0.01, -0.02, 0.0)
    # WHEN the IMU model asks for it / THEN it gets it up to gps_timeout_us later, nothing after
    assert core.gps_tilt_error_ned(2_000_000) == (0.01, -0.02, 0.0)
    assert core.gps_tilt_error_ned(2_000_001) is None


def test_mean_specific_force_integrates_the_history_exactly():
    # GIVEN 1 s of IMU steps (4 ms) with R f = (t, 0, −g): a ramp in north
    core = make_core()
    for k in range(1, 251):
        t_us = k * 4000
        core.add_specific_force(t_us, (t_us * 1e-6, 0.0, -9.8), 0.004)
    # WHEN the mean over [0.4 s, 0.6 s] is asked / THEN it is the mean of the (rectangle-rule) samples
    m = core.mean_specific_force_ned(400_000, 600_000)
    assert m[0] == pytest.approx(0.502, abs=1e-9) and m[2] == pytest.approx(-9.8, abs=1e-9)
    # AND outside the kept history (1 s) or for an empty interval there is no answer
    assert core.mean_specific_force_ned(-1, 500_000) is None
    assert core.mean_specific_force_ned(500_000, 500_000) is None


def test_aligning_needs_an_initialised_attitude():
    # GIVEN a fresh core (the attitude clock is at 0 < align_s, but nothing is initialised) / THEN not aligning
    assert not make_core().aligning
    # WHEN the attitude is initialised / THEN aligning, until the alignment ends
    core = initialised_core()
    assert core.aligning
    core.att.end_alignment()
    assert not core.aligning


def test_still_averages_sum_and_clear():
    # GIVEN a core / WHEN two IMU samples and one magnetometer sample are added
    core = make_core()
    core.still.add_imu((0.1, 0.2, -9.8), (0.01, 0.0, -0.01))
    core.still.add_imu((0.3, 0.0, -9.6), (0.03, 0.0, 0.01))
    core.still.add_mag((0.2, 0.0, 0.4))
    # THEN the sums and counts are kept per sensor; clear starts over
    acc, gyro, mag = core.still.acc, core.still.gyro, core.still.mag
    assert acc[3] == 2 and mag[3] == 1
    assert abs(acc[0] - 0.4) < 1e-15 and abs(acc[2] + 19.4) < 1e-12 and abs(gyro[0] - 0.04) < 1e-15
    core.still.clear()
    assert core.still.acc == [0.0, 0.0, 0.0, 0] and core.still.mag == [0.0, 0.0, 0.0, 0]


def test_reset_forgets_states_facts_and_counters():
    # GIVEN a core with an initialised attitude, a moved position, counts and shared facts
    core = initialised_core()
    core.pos.reset_axis(0, 5.0, 1.0)
    core.rejected["gps_fix"] += 3
    core.resets["baro"] += 1
    core.height_ref_m, core.gps_vel_us, core.gps_tilt_err_ned = 488.0, 10, (0.1, 0.0, 0.0)
    core.add_specific_force(10, (0.0, 0.0, -9.8), 0.004)
    core.still.add_mag((0.2, 0.0, 0.4))
    # WHEN it is reset
    core.reset()
    # THEN it is as new: every counter key present and zero, no facts, nothing initialised
    assert core.rejected == dict.fromkeys(REJECT_REASONS, 0) and core.resets == dict.fromkeys(RESET_REASONS, 0)
    assert core.height_ref_m is None and core.gps_vel_us is None and core.gps_tilt_err_ned is None
    assert not core.sf_hist
    assert not core.att.initialised and core.pos.p == [0.0, 0.0, 0.0] and core.still.mag[3] == 0
