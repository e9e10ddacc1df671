"""Magnetometer fusion on its own: initial attitude from accelerometer and field, the heading error, the heading
loop, initialisation bookkeeping, norm and vertical-field rejection, on synthetic samples (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.cycle import MagSample
from autopilot.core.rotation import euler_from_quat, quat_from_euler
from autopilot.estimation.fuse_mag import MagFusion, attitude_from_accel_mag, heading_error_rad
from tests.unit.autopilot.estimation.support import (G, initialised_core, make_core, rotate_ned_to_frd,
                                                     same_rotation, specific_force_frd)

H, Z = 0.2, 0.44  # [gauss] horizontal and vertical field (inclination ≈ 65°, as at mid latitudes)


def field_ned(declination_rad: float) -> tuple[float, float, float]:
    return (H * math.cos(declination_rad), H * math.sin(declination_rad), Z)


def test_initial_attitude_from_accelerometer_and_field_is_exact_at_rest():
    # GIVEN a still vehicle at roll 0.2, pitch −0.1, yaw 1.0 rad where the declination is 0.05 rad
    q = quat_from_euler(0.2, -0.1, 1.0)
    dec = 0.05
    f, m = specific_force_frd(q), rotate_ned_to_frd(q, field_ned(dec))
    # WHEN the attitude is computed from one noise-free sample of each
    q0 = attitude_from_accel_mag(f, m, dec)
    # THEN it is the true attitude (tilt compensation is exact, not a small-angle approximation)
    assert q0 is not None and same_rotation(q0, q, 1e-12)
    # AND degenerate inputs give None: no specific force, a vertical field
    assert attitude_from_accel_mag((0.0, 0.0, 0.0), m, dec) is None
    assert attitude_from_accel_mag((0.0, 0.0, -G), (0.0, 0.0, Z), dec) is None


def test_heading_error_is_the_yaw_error():
    # GIVEN a level estimate at yaw 0.3 rad of a vehicle that faces magnetic north + declination 0.1 (yaw 0.1)
    q_est = quat_from_euler(0.0, 0.0, 0.3)
    m = rotate_ned_to_frd(quat_from_euler(0.0, 0.0, 0.1), field_ned(0.1))
    # WHEN the heading error is computed / THEN it is ψ_true − ψ_est = −0.2 rad
    assert heading_error_rad(q_est, m, 0.1) == pytest.approx(-0.2, abs=1e-14)
    # AND it is wrapped to (−π, π]: an estimate at yaw 3.0 of a vehicle at −3.0 is 0.283 rad off, not −6
    m = rotate_ned_to_frd(quat_from_euler(0.0, 0.0, -3.0), field_ned(0.0))
    assert heading_error_rad(quat_from_euler(0.0, 0.0, 3.0), m, 0.0) == pytest.approx(2 * math.pi - 6.0, abs=1e-12)
    # AND a vertical field has no heading
    assert heading_error_rad(q_est, (0.0, 0.0, Z), 0.0) is None


def still_core(q, gyro=(0.0, 0.0, 0.0), n: int = 100, dec: float = 0.0):
    """A core with n still IMU samples of attitude q averaged (no IMU model needed), declination dec [rad]."""
    core = make_core(mag_declination_deg=math.degrees(dec))
    for _ in range(n):
        core.still.add_imu(specific_force_frd(q), gyro)
    return core


def test_initialisation_waits_for_the_imu_samples_then_uses_the_means():
    # GIVEN a still vehicle at roll 0.1, yaw 0.7 with a gyro bias, and 99 of the 100 IMU samples averaged
    q = quat_from_euler(0.1, 0.0, 0.7)
    bias = (0.01, -0.02, 0.005)
    core = still_core(q, bias, n=99)
    mag = MagFusion(core)
    m = rotate_ned_to_frd(q, field_ned(0.0))
    # WHEN a magnetometer sample arrives / THEN it is only averaged
    mag.fuse(MagSample(10_000, m))
    assert not core.att.initialised and core.still.mag[3] == 1
    # WHEN the 100th IMU sample is in and the next magnetometer sample arrives
    core.still.add_imu(specific_force_frd(q), bias)
    mag.fuse(MagSample(20_000, m))
    # THEN the attitude is the true one, the bias the mean gyro, and the field norm becomes the reference
    assert core.att.initialised and core.aligning and same_rotation(core.att.q, q, 1e-12)
    assert core.att.bias == pytest.approx(bias, abs=1e-15)
    assert mag.norm_ref == pytest.approx(math.hypot(H, Z), rel=1e-12)
    assert mag.ok(20_000) and not mag.ok(20_000 + core.params.mag_timeout_us + 1)


def test_initialisation_is_refused_when_the_vehicle_is_not_still():
    # GIVEN averages whose specific force is 1.5 g (the vehicle was accelerating)
    core = make_core()
    for _ in range(100):
        core.still.add_imu((0.0, 0.0, -1.5 * G), (0.0, 0.0, 0.0))
    mag = MagFusion(core)
    # WHEN the magnetometer sample comes / THEN no attitude, and averaging starts again
    mag.fuse(MagSample(10_000, field_ned(0.0)))
    assert not core.att.initialised and core.still.acc[3] == 0 and core.still.mag[3] == 0
    # AND a mean gyro beyond the bias limit (the vehicle was turning) initialises with zero bias
    core = still_core((1.0, 0.0, 0.0, 0.0), gyro=(0.3, 0.0, 0.0))
    MagFusion(core).fuse(MagSample(10_000, field_ned(0.0)))
    assert core.att.initialised and core.att.bias == (0.0, 0.0, 0.0)


def test_heading_loop_alone_decays_geometrically_and_never_tilts():
    # GIVEN an estimate at roll 0.1, pitch −0.05 and yaw 0.2 rad of a vehicle at yaw 0 (declination 0), on the
    # flight gains (k_p,mag = 0.5 rad/s, k_i,mag = 0.05 rad/s²), no IMU propagation
    core = initialised_core(quat_from_euler(0.1, -0.05, 0.2), aligning=False)
    p = core.params
    mag = MagFusion(core)
    mag.norm_ref = math.hypot(H, Z)
    m = rotate_ned_to_frd(quat_from_euler(0.1, -0.05, 0.0), field_ned(0.0))
    # WHEN n = 101 samples arrive 10 ms apart (the first covers no time: nothing to correct over)
    n, dt = 101, 0.01
    for k in range(n):
        mag.fuse(MagSample(10_000 * (k + 1), m))
    # THEN each sample removes k_p dt of the remaining error (the error is the exact yaw error, the correction an
    # exact rotation): δ = δ0 (1 − k_p dt)^(n−1); roll and pitch are untouched
    r = 1.0 - p.kp_mag * dt
    roll, pitch, yaw = euler_from_quat(core.att.q)
    assert yaw == pytest.approx(0.2 * r ** (n - 1), abs=1e-12)
    assert roll == pytest.approx(0.1, abs=1e-14) and pitch == pytest.approx(-0.05, abs=1e-14)
    # AND the bias integrated k_i Σ δ dt along the body image of NED down, Rᵀ e3 = (−sin θ, sin φ cos θ, cos φ cos θ)
    s = p.ki_mag * dt * 0.2 * (1.0 - r ** (n - 1)) / (1.0 - r)
    down_b = (-math.sin(-0.05), math.sin(0.1) * math.cos(-0.05), math.cos(0.1) * math.cos(-0.05))
    assert core.att.bias == pytest.approx(tuple(s * c for c in down_b), rel=1e-9)
    assert mag.heading_residual < 0.0 and mag.consistent and core.rejected["mag_heading"] == 0


def test_disturbed_or_vertical_fields_are_rejected_and_counted():
    # GIVEN an initialised heading with its norm reference
    core = initialised_core(aligning=False)
    mag = MagFusion(core)
    mag.norm_ref = math.hypot(H, Z)
    mag.fuse(MagSample(10_000, field_ned(0.0)))
    q = core.att.q
    # WHEN the field doubles (a magnetic disturbance beyond ±50 %) / THEN rejected on the norm, not consistent
    mag.fuse(MagSample(20_000, tuple(2.0 * c for c in field_ned(0.0))))
    assert core.rejected["mag_norm"] == 1 and not mag.consistent and not mag.ok(20_000)
    # WHEN the field is vertical with the same norm / THEN rejected as headingless
    mag.fuse(MagSample(30_000, (0.0, 0.0, math.hypot(H, Z))))
    assert core.rejected["mag_heading"] == 1 and core.att.q == q
    # WHEN samples repeat, go back, or are not finite / THEN ignored and counted
    mag.fuse(MagSample(30_000, field_ned(0.0)))
    mag.fuse(MagSample(40_000, (math.nan, 0.0, Z)))
    assert core.rejected["mag_time"] == 1 and core.rejected["mag_nan"] == 1
    # AND a good sample restores consistency
    mag.fuse(MagSample(50_000, field_ned(0.0)))
    assert mag.ok(50_000)


def test_a_field_frozen_while_the_vehicle_turns_is_rejected_as_stuck_and_a_still_one_is_not():
    # GIVEN an initialised heading fed the same bit-identical field (a vehicle at rest, or noise-free)
    core = initialised_core(aligning=False)
    mag = MagFusion(core)
    mag.norm_ref = math.hypot(H, Z)
    m = field_ned(0.0)
    for k in range(50):
        mag.fuse(MagSample(10_000 * (k + 1), m))
    # THEN it is used: nothing turned, a repeat is no evidence of a fault
    assert core.rejected["mag_stuck"] == 0 and mag.consistent
    # WHEN the attitude turns by 20° (the gyro's doing) while the field stays bit-identical
    core.att.rotate_heading(math.radians(20.0))
    mag.fuse(MagSample(600_000, m))
    # THEN the magnetometer is stuck: rejected, not consistent, the heading untouched by it
    q = core.att.q
    assert core.rejected["mag_stuck"] == 1 and not mag.consistent and core.att.q == q
    # AND once the field moves again it is used again
    mag.fuse(MagSample(610_000, rotate_ned_to_frd(q, field_ned(0.0))))
    assert mag.consistent and core.rejected["mag_stuck"] == 1
