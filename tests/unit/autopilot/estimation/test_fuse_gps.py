"""GPS fusion on its own: quality checks, the origin, the delayed innovation, the gains, gating, resets, outages and
the GPS-derived acceleration, on synthetic fixes (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.topics import GpsSample
from autopilot.estimation.fuse_gps import GpsFusion
from autopilot.core.geo import FlatEarth
from tests.unit.autopilot.estimation.support import G, IMU_DT_US, make_core

ORIGIN = FlatEarth(47.0, 8.0)
GPS_DT_US = 200_000  # 5 Hz


def fix(t_us: int, north: float = 0.0, east: float = 0.0, vel=(0.0, 0.0, 0.0), alt: float = 500.0,
        **kw) -> GpsSample:
    """A 3D fix with 10 satellites and eph 1 m at local (north, east) [m] of ORIGIN."""
    lat, lon = ORIGIN.to_geodetic(north, east)
    s = GpsSample(time_us=t_us, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned=vel, eph_m=1.0, epv_m=1.5, fix_type=3,
                  satellites=10)
    return s._replace(**kw)


def test_poor_fixes_are_not_used():
    # GIVEN no origin / WHEN fixes come without a 3D fix, with 5 satellites, or with eph 6 m
    core = make_core()
    gps = GpsFusion(core)
    for k, kw in enumerate(({"fix_type": 2}, {"satellites": 5}, {"eph_m": 6.0})):
        gps.fuse(fix(GPS_DT_US * (k + 1), **kw))
    # THEN each is counted, there is no origin and nothing is valid
    assert core.rejected["gps_fix"] == 3 and gps.origin is None and math.isnan(gps.origin_alt_m)
    assert not gps.ok(3 * GPS_DT_US) and not gps.position_valid(3 * GPS_DT_US)


def test_first_fix_sets_the_origin_at_the_measurement_time():
    # GIVEN a filter at rest at (5, −2, −1.5) m
    core = make_core()
    for i, v in enumerate((5.0, -2.0, -1.5)):
        core.pos.reset_axis(i, v, 0.0)
    gps = GpsFusion(core)
    # WHEN the first good fix arrives, at 500 m AMSL, moving (1, 2, 0) m/s
    gps.fuse(fix(1_000_000, 3.0, 4.0, vel=(1.0, 2.0, 0.0), alt=500.0))
    # THEN local N, E = 0 there, the velocity is the fix's, the origin is the fix and its altitude that of z = 0
    assert gps.origin.lat0_deg == pytest.approx(ORIGIN.to_geodetic(3.0, 4.0)[0], abs=1e-12)
    assert gps.origin_alt_m == pytest.approx(498.5, abs=1e-12)
    assert core.pos.p[:2] == [0.0, 0.0] and core.pos.v[:2] == [1.0, 2.0] and core.pos.p[2] == -1.5
    assert core.resets["gps_origin"] == 1 and gps.ok(1_000_000) and gps.position_valid(1_000_000)
    assert core.gps_vel_us == 1_000_000


def test_the_innovation_is_taken_at_the_measurement_time():
    # GIVEN a filter moving north at 2 m/s (origin at 1 s, predicted every 4 ms since) and gps_delay_s = 0.12
    core = make_core(gps_delay_s=0.12)
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000, vel=(2.0, 0.0, 0.0)))
    t = 1_000_000
    while t < 2_000_000:
        t += IMU_DT_US
        core.pos.propagate(t, 0.0, 0.0, 0.0, IMU_DT_US * 1e-6)
    p_now = core.pos.p[0]
    # WHEN a fix arrives at 2 s reporting where the vehicle was 0.12 s earlier (p_now − 2 m/s · 0.12 s)
    gps.fuse(fix(t, p_now - 0.24, vel=(2.0, 0.0, 0.0)))
    # THEN there is nothing to correct: the estimate is compared with itself at the measurement time
    assert core.pos.p[0] == pytest.approx(p_now, abs=1e-9) and core.pos.v[0] == pytest.approx(2.0, abs=1e-9)
    assert gps.ok(t)


def test_position_and_vertical_velocity_innovations_apply_the_gains():
    # GIVEN an origin at 1 s on a filter at rest (no history: the delayed estimate is the current one), τ_xy = 3 s
    core = make_core(tau_xy=3.0)
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000))
    # WHEN the next fix, 0.2 s later, is 1 m north and descends at 0.5 m/s, before any height reference
    gps.fuse(fix(1_200_000, 1.0, vel=(0.0, 0.0, 0.5)))
    # THEN p_n += k1 e dt, v_n += k2 e dt, b_n += k3 e dt (k1 = 3/τ, k2 = 3/τ², k3 = 1/τ³, e = 1 m, dt = 0.2 s);
    # tolerance: a float64 latitude near 47° resolves 7e-15° ≈ 1 nm, so e is known to ~1e-9 m
    assert core.pos.p[0] == pytest.approx(0.2, abs=1e-9) and core.pos.v[0] == pytest.approx(0.2 / 3, abs=1e-9)
    assert core.pos.b[0] == pytest.approx(0.2 / 27, abs=1e-9)
    # AND the vertical velocity is not fused without the barometer's reference; with it, v_z += kv_z e dt
    assert core.pos.v[2] == 0.0
    core.height_ref_m = 488.0
    gps.fuse(fix(1_400_000, core.pos.p[0], vel=(core.pos.v[0], 0.0, 0.5)))
    assert core.pos.v[2] == pytest.approx(core.params.kv_z * 0.5 * 0.2, abs=1e-12)


def test_a_jump_is_gated_then_adopted_after_the_reset_time():
    # GIVEN an origin at rest, gate 5 σ = 5 m (eph 1 m), reject_reset_s = 1 s
    core = make_core(reject_reset_s=1.0)
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000))
    # WHEN every later fix is 50 m north
    t = 1_000_000
    for k in range(6):
        t += GPS_DT_US
        gps.fuse(fix(t, 50.0))
        if k == 0:  # THEN the first is rejected: not ok, but the position is still valid, and did not move
            assert not gps.ok(t) and gps.position_valid(t) and core.pos.p[0] == 0.0
    # AND the fix 1 s after the first rejection resets the position to the measurement, once
    assert core.rejected["gps_pos_gate"] == 6 and core.resets["gps_pos"] == 1
    assert core.pos.p[0] == pytest.approx(50.0, abs=1e-6)


def test_after_an_outage_position_and_velocity_jump_to_the_fix():
    # GIVEN an origin at 1 s, then no usable fix for 1.5 s (> gps_timeout 1 s)
    core = make_core()
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000))
    assert not gps.position_valid(2_500_000)
    # WHEN fixes resume 3 m north moving 1 m/s north
    gps.fuse(fix(2_500_000, 3.0, vel=(1.0, 0.0, 0.0)))
    # THEN both jump to the fix (resets, not corrections) and everything is valid again
    assert core.pos.p[0] == pytest.approx(3.0, abs=1e-9) and core.pos.v[0] == pytest.approx(1.0, abs=1e-12)
    assert core.resets["gps_pos"] == 1 and core.resets["gps_vel"] == 1 and gps.ok(2_500_000)


def _imu_history(core, t_end_us: int, sf_ned) -> None:
    """IMU steps (4 ms) after the last one in the history, up to t_end_us, whose R̂ f is sf_ned(t_s)."""
    t0 = core.sf_hist[-1][0] if core.sf_hist else 0
    for t_us in range(t0 + 4000, t_end_us + 1, 4000):
        core.add_specific_force(t_us, sf_ned(t_us * 1e-6), 0.004)


def test_an_attitude_that_agrees_with_the_gps_has_no_tilt_error():
    # GIVEN a vehicle accelerating 1 m/s² north whose IMU history (R̂ f = a − g e3) agrees with the GPS
    core = make_core(accel_comp_tau_s=0.25)
    gps = GpsFusion(core)
    for j in range(10):
        t = 1_000_000 + j * GPS_DT_US
        _imu_history(core, t, lambda t: (1.0, 0.0, -G))
        gps.fuse(fix(t, core.pos.p[0], vel=(1.0 * (t - core.params.gps_delay_s * 1e6) * 1e-6, 0.0, 0.0)))
    # THEN the tilt error is zero to rounding
    e = core.gps_tilt_err_ned
    assert e is not None and max(abs(x) for x in e) < 1e-9, e


def test_a_tilted_estimate_under_acceleration_gives_the_tilt_as_error():
    # GIVEN the GPS says 2 m/s² north while the IMU history, from an estimate tilted 0.05 rad about east, says
    # R̂ f is a − g e3 rotated by that angle
    core = make_core(accel_comp_tau_s=0.25)
    gps = GpsFusion(core)
    th = 0.05
    f_true = (2.0, 0.0, -G)
    c, s_ = math.cos(th), math.sin(th)
    f_est = (c * f_true[0] + s_ * f_true[2], 0.0, -s_ * f_true[0] + c * f_true[2])  # rotation about +E by th
    for j in range(10):
        t = 1_000_000 + j * GPS_DT_US
        _imu_history(core, t, lambda t: f_est)
        gps.fuse(fix(t, core.pos.p[0], vel=(2.0 * (t - core.params.gps_delay_s * 1e6) * 1e-6, 0.0, 0.0)))
    # THEN the error is f̂_imu × f̂_gps: sin(th) about east (the direction that rotates the estimate back)
    e = core.gps_tilt_err_ned
    assert e[1] == pytest.approx(-math.sin(th), abs=1e-9) and abs(e[0]) < 1e-12 and abs(e[2]) < 1e-12


def test_the_tilt_aid_restarts_after_a_gap_and_needs_imu_history():
    core = make_core()
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000))
    gps.fuse(fix(1_000_000 + GPS_DT_US))
    assert core.gps_tilt_err_ned is None  # no IMU history covers the interval
    _imu_history(core, 1_600_000, lambda t: (0.0, 0.0, -G))
    gps.fuse(fix(1_000_000 + 2 * GPS_DT_US))
    gps.fuse(fix(1_000_000 + 3 * GPS_DT_US))
    assert core.gps_tilt_err_ned is not None
    gps.fuse(fix(1_000_000 + 3 * GPS_DT_US + 600_000))  # a gap > 0.5 s between velocities
    assert core.gps_tilt_err_ned is None


def test_bad_samples_are_ignored_and_counted():
    # GIVEN an origin / WHEN a fix repeats its time or carries a NaN / THEN ignored and counted, nothing changes
    core = make_core()
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000))
    gps.fuse(fix(1_000_000, 10.0))
    gps.fuse(fix(1_200_000, 10.0, vel=(math.nan, 0.0, 0.0)))
    assert core.rejected["gps_time"] == 1 and core.rejected["gps_nan"] == 1 and core.pos.p[0] == 0.0


def _with_origin(**kw):
    """A core with a height reference and an origin at 1 s (500 m AMSL at z = 0), and its GPS model."""
    core = make_core(**kw)
    core.height_ref_m = 500.0
    gps = GpsFusion(core)
    gps.fuse(fix(1_000_000))
    return core, gps


def test_a_vertical_velocity_beyond_its_gate_is_reset_to_the_fix_after_the_reset_time():
    # GIVEN an origin at rest, the velocity gate 5 σ = 2.5 m/s, reject_reset_s = 1 s, and a vertical velocity
    # estimate that has run away to 8 m/s down (an accelerometer-bias correction at its limit with no height fused:
    # the failsafe case of issue 22, where it reached 78 m/s while the vehicle climbed)
    core, gps = _with_origin(reject_reset_s=1.0)
    core.pos.v[2] = 8.0
    # WHEN the fixes keep saying the vehicle is not moving
    t = 1_000_000
    for k in range(6):
        t += GPS_DT_US
        gps.fuse(fix(t))
        if k == 0:  # THEN the first is rejected
            assert core.rejected["gps_vd_gate"] == 1 and core.pos.v[2] == 8.0
    # AND the fix 1 s after the first rejection resets the vertical velocity to the fix (before: never; only the
    # horizontal velocity was reset)
    assert core.resets["gps_vel"] == 1 and core.pos.v[2] == pytest.approx(0.0, abs=1e-9)
    gps.fuse(fix(t + GPS_DT_US))  # and the next fix passes every gate
    assert gps.ok(t + GPS_DT_US)


def test_the_gps_height_as_the_only_height_source_is_reset_to_after_the_reset_time():
    # GIVEN GPS as the height reference (EKF2_HGT_REF 1), gate 5 σ = 7.5 m (epv 1.5 m), reject_reset_s = 1 s, and a
    # height estimate 20 m off (a barometer that had reset it to a wrong height before it was found at fault)
    core, gps = _with_origin(reject_reset_s=1.0, hgt_ref=1)
    core.pos.p[2] = -20.0
    # WHEN the fixes keep reporting the vehicle at z = 0
    t = 1_000_000
    for k in range(6):
        t += GPS_DT_US
        gps.fuse(fix(t, alt=500.0))
        if k == 0:  # THEN the first is rejected and the height is not valid for long
            assert core.rejected["gps_hgt_gate"] == 1 and core.pos.p[2] == -20.0
    # AND 1 s after the first rejection the height jumps to the GPS height (before: rejected forever, the height
    # invalid for the rest of the flight, and the failsafe landing flew on it)
    assert core.resets["gps_hgt"] == 1 and core.pos.p[2] == pytest.approx(0.0, abs=1e-6) and gps.height_valid(t)


def test_a_barometer_found_at_fault_hands_the_height_to_the_gps_height_at_once():
    # GIVEN the barometer as the reference, fresh, and the estimate following it 4 m above where the GPS puts the
    # vehicle (a drifting barometer); hgt_disagree 1 m for 1 s
    core, gps = _with_origin()
    core.pos.p[2] = -4.0
    # WHEN the GPS keeps disagreeing by more than 1 m for 1 s, the barometer staying fresh meanwhile
    t = 1_000_000
    for _ in range(7):
        t += GPS_DT_US
        core.baro_hgt_us = t
        gps.fuse(fix(t, alt=500.0))
    # THEN the barometer is at fault and the height is reset to the GPS height (before: only corrected towards it,
    # and a GPS height already outside its gate was never used)
    assert core.baro_fault and core.resets["gps_hgt"] == 1
    assert core.pos.p[2] == pytest.approx(0.0, abs=1e-6) and gps.height_valid(t)
