"""Estimator end to end on bad input: time going backwards, non-finite values, no fix, timeouts, GPS jumps and
relocations, alignment end, reset (GIVEN / WHEN / THEN), on the exact synthetic stream of scenarios.py.
"""
from __future__ import annotations

import math

import pytest

from autopilot.core.cycle import BaroSample, ImuSample, MagSample
from autopilot.core.topics import GpsSample
from autopilot.estimation import Estimator, EstimatorParams
from tests.unit.autopilot.estimation.scenarios import G, IMU_DT_US, Synthetic, is_finite, run_synthetic


def test_time_going_backwards_and_non_finite_samples_are_ignored_and_counted():
    # GIVEN a converged estimator on exact stationary data
    est = Estimator(EstimatorParams(gravity=G))
    syn = Synthetic((0.0, 0.0))
    run_synthetic(est, syn, 5.0)
    before = est.estimate(syn.t_us)
    t = syn.t_us
    # WHEN samples arrive with times going backwards (or repeated) and with NaN / inf values
    est.push_imu(ImuSample(time_us=t - 100_000, accel_frd=(50.0, 0.0, 0.0), gyro_frd=(3.0, 0.0, 0.0)))
    est.push_imu(ImuSample(time_us=t, accel_frd=(0.0, 0.0, -G), gyro_frd=(0.0, 0.0, 0.0)))
    est.push_imu(ImuSample(time_us=t + 4000, accel_frd=(math.nan, 0.0, -G), gyro_frd=(0.0, 0.0, 0.0)))
    est.push_mag(MagSample(time_us=t - 1_000_000, field_frd_gauss=(0.0, 0.5, 0.0)))
    est.push_mag(MagSample(time_us=t + 4000, field_frd_gauss=(math.inf, 0.0, 0.0)))
    est.push_baro(BaroSample(time_us=0, pressure_pa=90_000.0, temperature_degc=15.0))
    est.push_baro(BaroSample(time_us=t + 4000, pressure_pa=math.nan, temperature_degc=15.0))
    est.push_gps(GpsSample(time_us=1, lat_deg=0.0, lon_deg=0.0, alt_m=0.0, vel_ned=(9.0, 9.0, 9.0), eph_m=1.0,
                           epv_m=1.0, fix_type=3, satellites=10))
    after = est.estimate(t)
    # THEN each is ignored and counted by reason, and the estimate is unchanged and finite
    r = est.rejected
    assert r["imu_time"] == 2 and r["imu_nan"] == 1
    assert r["mag_time"] == 1 and r["mag_nan"] == 1
    assert r["baro_time"] == 1 and r["baro_nan"] == 1
    assert r["gps_time"] == 1
    assert is_finite(after)
    assert after.q_ned_frd == before.q_ned_frd and after.pos_ned == before.pos_ned
    assert after.health.all_ok


def test_gps_without_3d_fix_never_gives_position_ok():
    # GIVEN exact sensor data whose GPS reports fix_type 0 (no fix), otherwise plausible
    est = Estimator(EstimatorParams(gravity=G))
    syn = Synthetic((0.0, 0.0))
    # WHEN it runs 5 s
    run_synthetic(est, syn, 5.0, gps_override=lambda s: s._replace(fix_type=0))
    st = est.estimate(syn.t_us)
    # THEN there is no origin and no position, every fix is counted as rejected, and the rest is healthy
    assert not st.health.position_ok and not st.health.gps_ok
    assert math.isnan(st.origin_lat_deg) and math.isnan(st.origin_alt_m)
    assert est.rejected["gps_fix"] == 25  # measured at 0, 0.2, … 4.8 s, each delivered 0.12 s later
    assert st.health.attitude_ok and st.health.height_ok and st.health.mag_ok and st.health.baro_ok
    assert is_finite(st)


def test_magnetometer_timeout_clears_mag_ok():
    # GIVEN a converged, healthy estimator
    est = Estimator(EstimatorParams(gravity=G))
    syn = Synthetic((0.0, 0.0))
    run_synthetic(est, syn, 3.0)
    assert est.estimate(syn.t_us).health.mag_ok
    t_last_mag = syn.t_us - syn.t_us % 10_000
    # WHEN the magnetometer stops while the IMU keeps running
    t = syn.t_us
    while t < t_last_mag + 600_000:
        t += IMU_DT_US
        est.push_imu(ImuSample(time_us=t, accel_frd=(0.0, 0.0, -G), gyro_frd=(0.0, 0.0, 0.0)))
        st = est.estimate(t)
        # THEN mag_ok holds until the 0.5 s timeout and is False after it
        assert st.health.mag_ok == (t - t_last_mag <= 500_000)
    assert st.health.imu_ok and is_finite(st)


def test_gps_jump_of_50_m_is_rejected_by_the_gate_and_counted():
    # GIVEN a converged estimator on exact stationary data
    est = Estimator(EstimatorParams(gravity=G))
    syn = Synthetic((0.0, 0.0))
    run_synthetic(est, syn, 5.0)
    before = est.estimate(syn.t_us)
    # WHEN one fix jumps 50 m north
    jumped = []

    def jump(s: GpsSample) -> GpsSample:
        if not jumped:
            jumped.append(s.time_us)
            return s._replace(lat_deg=s.lat_deg + math.degrees(50.0 / 6_367_000.0))
        return s

    run_synthetic(est, syn, 0.25, gps_override=jump)
    during = est.estimate(syn.t_us)
    run_synthetic(est, syn, 1.0)
    after = est.estimate(syn.t_us)
    # THEN it is rejected by the position gate and counted, the position does not move, and the next fixes
    # restore gps_ok while position_ok never drops
    assert jumped and est.rejected["gps_pos_gate"] == 1
    assert abs(during.pos_ned[0] - before.pos_ned[0]) < 0.01
    assert not during.health.gps_ok and during.health.position_ok
    assert after.health.all_ok and abs(after.pos_ned[0]) < 0.01
    assert est.resets["gps_pos"] == 0


def test_persistent_gps_offset_is_adopted_after_the_reset_time():
    # GIVEN a converged estimator on exact stationary data
    est = Estimator(EstimatorParams(gravity=G, reject_reset_s=2.0))
    syn = Synthetic((0.0, 0.0))
    run_synthetic(est, syn, 3.0)
    shift = math.degrees(50.0 / 6_367_000.0)
    # WHEN every later fix is 50 m north (a real relocation, not an outlier)
    run_synthetic(est, syn, 4.0, gps_override=lambda s: s._replace(lat_deg=s.lat_deg + shift))
    st = est.estimate(syn.t_us)
    # THEN after ~2 s of rejections the horizontal position is reset to the GPS once, and then tracks it
    assert est.resets["gps_pos"] == 1
    assert 8 <= est.rejected["gps_pos_gate"] <= 12
    assert st.pos_ned[0] == pytest.approx(50.0, abs=0.5)
    assert st.health.all_ok


def test_alignment_gains_end_when_the_vehicle_moves():
    # GIVEN an estimator aligning on a still vehicle
    est = Estimator(EstimatorParams(gravity=G))
    syn = Synthetic((0.0, 0.0))
    run_synthetic(est, syn, 2.0)
    assert est.aligning
    # WHEN the gyro reports a 0.5 rad/s turn (take-off, or being carried)
    t = syn.t_us + IMU_DT_US
    est.push_imu(ImuSample(time_us=t, accel_frd=(0.0, 0.0, -G), gyro_frd=(0.0, 0.0, 0.5)))
    # THEN the filter switches to its flight gains for good
    assert not est.aligning
    syn.t_us = t
    run_synthetic(est, syn, 1.0)
    assert not est.aligning and is_finite(est.estimate(syn.t_us))


def test_reset_forgets_everything_and_params_are_validated():
    # GIVEN a converged estimator
    est = Estimator(EstimatorParams(gravity=G))
    syn = Synthetic((1.0, 0.0))
    run_synthetic(est, syn, 2.0)
    # WHEN it is reset
    est.reset()
    st = est.estimate(syn.t_us)
    # THEN nothing is initialised, nothing is healthy, and the output is the finite default
    assert not any(st.health)
    assert st.q_ned_frd == (1.0, 0.0, 0.0, 0.0) and st.pos_ned == (0.0, 0.0, 0.0)
    assert math.isnan(st.origin_lat_deg)
    assert all(v == 0 for v in est.rejected.values())
    # AND it starts over from the next samples, alignment included
    run_synthetic(est, syn, 1.0)
    assert est.aligning and not est.estimate(syn.t_us).health.height_ok  # no height before the alignment
    run_synthetic(est, syn, 4.0)
    h = est.estimate(syn.t_us).health
    assert h.attitude_ok and h.height_ok
    # AND impossible parameters are refused by name
    with pytest.raises(ValueError, match="gps_delay_s"):
        EstimatorParams(gps_delay_s=0.6).validate()
    with pytest.raises(ValueError, match="tau_xy"):
        Estimator(EstimatorParams(tau_xy=0.0))
