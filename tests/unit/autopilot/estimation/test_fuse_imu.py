"""IMU fusion on its own: the accelerometer error, the tilt loop, gyro propagation, position prediction, gaps,
gates and the end of alignment, on synthetic samples (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.cycle import ImuSample
from autopilot.core.rotation import euler_from_quat, quat_from_euler
from autopilot.estimation.fuse_imu import ImuFusion, accel_error_frd
from tests.unit.autopilot.estimation.support import G, IMU_DT_US, initialised_core, make_core

LEVEL_F = (0.0, 0.0, -G)  # [m/s²] what a still, level accelerometer reads


def run(imu: ImuFusion, seconds: float, accel=LEVEL_F, gyro=(0.0, 0.0, 0.0), t0_us: int = 0) -> int:
    """Fuse constant samples every 4 ms for `seconds` after t0_us (a first sample at t0_us starts the clock if none
    came yet); returns the last time."""
    t = t0_us
    if imu.imu_us is None:
        imu.fuse(ImuSample(t, accel, gyro))
    for _ in range(round(seconds * 1e6 / IMU_DT_US)):
        t += IMU_DT_US
        imu.fuse(ImuSample(t, accel, gyro))
    return t


def test_accel_error_is_the_rotation_from_predicted_to_measured_specific_force():
    # GIVEN an estimate rolled φ = 0.1 rad while the still vehicle is level
    phi = 0.1
    q = quat_from_euler(phi, 0.0, 0.0)
    # WHEN the measured (level) and predicted specific forces are compared
    e = accel_error_frd(q, LEVEL_F, (0.0, 0.0, 0.0), G)
    # THEN the error is −sin φ about body x (it rolls the estimate back) and nothing else
    assert e == pytest.approx((-math.sin(phi), 0.0, 0.0), abs=1e-15)
    # AND it vanishes when the known acceleration explains the measurement (level, accelerating 2 m/s² north)
    assert accel_error_frd((1.0, 0.0, 0.0, 0.0), (2.0, 0.0, -G), (2.0, 0.0, 0.0), G) == (0.0, 0.0, 0.0)
    # AND there is none in free fall (nothing predicted)
    assert accel_error_frd(q, LEVEL_F, (0.0, 0.0, G), G) is None


def test_before_initialisation_samples_only_feed_the_still_averages():
    # GIVEN an uninitialised core / WHEN 10 IMU samples arrive
    core = make_core()
    imu = ImuFusion(core)
    dts = [imu.fuse(ImuSample(4000 * (k + 1), (0.1, 0.0, -G), (0.01, 0.0, 0.0))) for k in range(10)]
    # THEN nothing is propagated, the sums grow, and the IMU counts as fresh
    assert dts == [None] * 10 and core.pos.time_us == 0 and core.att.q == (1.0, 0.0, 0.0, 0.0)
    assert core.still.acc[3] == 10 and core.still.gyro[0] == pytest.approx(0.1, abs=1e-15)
    assert imu.ok(40_000) and not imu.ok(40_000 + core.params.imu_timeout_us + 1)


def test_tilt_error_decays_as_the_critically_damped_alignment_loop():
    # GIVEN a still, level vehicle whose estimate starts rolled δ0 = 0.05 rad, on the alignment gains
    # k_p = 1 rad/s, k_i = 0.25 rad/s²: per axis δ̈ + k_p δ̇ + k_i δ = 0, a double pole at −0.5 rad/s, so with
    # δ(0) = δ0 and δ̇(0) = −k_p δ0 (zero bias): δ(t) = δ0 (1 − t/2) e^(−t/2) and the bias b(t) = δ0 (t/4) e^(−t/2)
    d0 = 0.05
    core = initialised_core(quat_from_euler(d0, 0.0, 0.0))
    imu = ImuFusion(core)
    t_us = 0
    for t in (1.0, 2.0, 4.0):
        # WHEN it runs to t on exact level samples
        t_us = run(imu, t - t_us * 1e-6, t0_us=t_us)
        roll = euler_from_quat(core.att.q)[0]
        # THEN the roll error and the x bias follow the linear loop; tolerance 0.5 % of δ0 (4 ms steps: k_p dt =
        # 0.4 %; the error is sin δ, not δ: δ0²/6 ≈ 0.04 %)
        assert roll == pytest.approx(d0 * (1.0 - t / 2.0) * math.exp(-t / 2.0), abs=0.005 * d0), t
        assert core.att.bias[0] == pytest.approx(d0 * t / 4.0 * math.exp(-t / 2.0), abs=0.005 * d0), t
    assert imu.acc_used and core.aligning
    assert 0.0 < imu.acc_residual < 0.2 * d0  # the low-passed residual of an error decayed to ~14 % of δ0


def test_yaw_rate_integrates_exactly_and_leaves_the_tilt_alone():
    # GIVEN a level vehicle / WHEN the gyro reads 0.1 rad/s about z for 2 s (bias 0)
    core = initialised_core()
    imu = ImuFusion(core)
    run(imu, 2.0, gyro=(0.0, 0.0, 0.1))
    # THEN yaw is 0.2 rad (exact exponential), roll and pitch stay 0 and no bias is learnt (the error is 0)
    roll, pitch, yaw = euler_from_quat(core.att.q)
    assert yaw == pytest.approx(0.2, abs=1e-12) and roll == 0.0 and pitch == 0.0
    assert core.att.bias == (0.0, 0.0, 0.0) and imu.omega_frd == (0.0, 0.0, 0.1)


def test_position_prediction_integrates_the_kinematic_acceleration():
    # GIVEN a level vehicle in flight accelerating 1 m/s² north, whose attitude the GPS model finds right
    core = initialised_core(aligning=False)
    core.gps_vel_us, core.gps_tilt_err_ned = 0, (0.0, 0.0, 0.0)
    imu = ImuFusion(core)
    # WHEN the accelerometer reads Rᵀ (a − g e3) = (1, 0, −g) for 1 s
    run(imu, 1.0, accel=(1.0, 0.0, -G))
    # THEN v = a t and p = ½ a t² (the trapezoidal step is exact for a constant acceleration), the attitude
    # stays level (the prediction explains the measurement)
    assert core.pos.v[0] == pytest.approx(1.0, abs=1e-12) and core.pos.p[0] == pytest.approx(0.5, abs=1e-12)
    assert core.pos.v[2] == pytest.approx(0.0, abs=1e-12) and core.pos.accel_ned == pytest.approx((1.0, 0.0, 0.0))
    assert core.att.q == (1.0, 0.0, 0.0, 0.0)


def test_in_flight_the_gps_tilt_error_is_the_correction_in_body_axes():
    # GIVEN a vehicle in flight yawed 90° (body x = east) with fresh GPS velocity and a tilt error about north
    h = math.sqrt(0.5)
    core = initialised_core(q=(h, 0.0, 0.0, h), aligning=False)
    core.gps_vel_us, core.gps_tilt_err_ned = 0, (0.01, 0.0, 0.0)
    imu = ImuFusion(core)
    # WHEN an IMU step with a zero rate and any accelerometer reading (0.5 g: outside the gravity gate) runs
    run(imu, 0.008, accel=(0.0, 0.0, -0.5 * G))
    # THEN the correction was applied (the gate is for gravity-only comparisons) about body −y (north), and the
    # bias learnt the opposite
    assert imu.acc_used
    b = core.att.bias
    assert b[1] > 0.0 and abs(b[0]) < 1e-12 and abs(b[2]) < 1e-12, b


def test_a_gap_is_integrated_over_the_timeout_only_and_counted():
    # GIVEN an initialised core with one sample at 4 ms
    core = initialised_core()
    imu = ImuFusion(core)
    imu.fuse(ImuSample(4000, LEVEL_F, (0.0, 0.0, 0.0)))
    # WHEN the next sample comes 200 ms later (imu_timeout 50 ms)
    dt = imu.fuse(ImuSample(204_000, LEVEL_F, (0.0, 0.0, 0.0)))
    # THEN it propagates 50 ms only and the gap is counted
    assert dt == pytest.approx(0.05) and core.rejected["imu_gap"] == 1


def test_accelerometer_gate_skips_the_correction_and_counts():
    # GIVEN an estimate rolled 0.05 rad
    core = initialised_core(quat_from_euler(0.05, 0.0, 0.0))
    imu = ImuFusion(core)
    # WHEN the accelerometer reads 1.5 g (beyond accel_gate = 0.2 g)
    run(imu, 0.1, accel=(0.0, 0.0, -1.5 * G))
    # THEN no correction: the roll and the bias are untouched, every sample counted
    assert euler_from_quat(core.att.q)[0] == pytest.approx(0.05, abs=1e-15)
    assert core.att.bias == (0.0, 0.0, 0.0) and not imu.acc_used and core.rejected["accel_gate"] == 25


@pytest.mark.parametrize("accel, gyro", [(LEVEL_F, (0.25, 0.0, 0.0)), ((0.0, 0.0, -G - 1.5), (0.0, 0.0, 0.0))])
def test_alignment_ends_when_the_vehicle_moves(accel, gyro):
    # GIVEN an aligning core that stays aligned on still samples
    core = initialised_core()
    imu = ImuFusion(core)
    t = run(imu, 0.5)
    assert core.aligning
    # WHEN one sample shows a rate above align_max_rate (0.2 rad/s) or |f| − g above align_max_accel (1 m/s²)
    imu.fuse(ImuSample(t + IMU_DT_US, accel, gyro))
    # THEN the alignment is over
    assert not core.aligning


def test_bad_samples_are_ignored_and_counted():
    # GIVEN an initialised core with one sample at 8 ms
    core = initialised_core()
    imu = ImuFusion(core)
    imu.fuse(ImuSample(8000, LEVEL_F, (0.0, 0.0, 0.0)))
    q = core.att.q
    # WHEN samples repeat or go back in time, or carry NaN / inf
    results = [imu.fuse(ImuSample(8000, LEVEL_F, (1.0, 0.0, 0.0))), imu.fuse(ImuSample(4000, LEVEL_F, (1.0, 0, 0))),
               imu.fuse(ImuSample(12_000, (math.nan, 0.0, -G), (0.0, 0.0, 0.0))),
               imu.fuse(ImuSample(12_000, LEVEL_F, (0.0, math.inf, 0.0)))]
    # THEN none is used, each is counted by reason
    assert results == [None] * 4 and core.att.q == q and imu.imu_us == 8000
    assert core.rejected["imu_time"] == 2 and core.rejected["imu_nan"] == 2
