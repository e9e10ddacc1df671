"""State estimator: accuracy against the simulator's truth, GPS latency compensation, bad input (GIVEN / WHEN / THEN).

The simulator only generates sensor data here; the estimator sees the samples, never the truth.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.messages import BaroSample, GpsSample, ImuSample, MagSample, StateEstimate
from autopilot.estimation import Estimator, EstimatorParams
from simulator.core import SensorFrame, SimCore
from simulator.environment import Environment, isa_pressure_pa, magnetic_field_ned_gauss, ned_to_geodetic
from simulator.rotation import quat_multiply

IMU_DT_US = 4000  # 250 Hz, as in lockstep
G = 9.8


# ---------------------------------------------------------------------------------------------------- helpers
def params_for(env: Environment, **kw) -> EstimatorParams:
    """Estimator parameters with the declination of the simulator's Earth field at home."""
    b = magnetic_field_ned_gauss(env.home_lat_deg, env.home_lon_deg, env.home_alt_m)
    return EstimatorParams(gravity=env.gravity, mag_declination_deg=math.degrees(math.atan2(b[1], b[0])), **kw)


def feed(est: Estimator, frame: SensorFrame) -> None:
    """Convert one simulator frame into autopilot samples and push them (IMU first, as the autopilot does)."""
    i = frame.imu
    est.push_imu(ImuSample(time_us=i.time_us, accel_frd=i.accel_frd, gyro_frd=i.gyro_frd))
    if frame.mag is not None:
        est.push_mag(MagSample(time_us=frame.mag.time_us, field_frd_gauss=frame.mag.field_frd_gauss))
    if frame.baro is not None:
        b = frame.baro
        est.push_baro(BaroSample(time_us=b.time_us, pressure_pa=b.pressure_hpa * 100.0,
                                 temperature_degc=b.temperature_degc))
    if frame.gps is not None:
        g = frame.gps
        est.push_gps(GpsSample(time_us=g.time_us, lat_deg=g.lat_deg, lon_deg=g.lon_deg, alt_m=g.alt_m,
                               vel_ned=g.vel_ned, eph_m=g.eph_m, epv_m=g.epv_m, fix_type=g.fix_type,
                               satellites=g.satellites))


def attitude_error(q_est, q_true) -> tuple[float, float, float]:
    """Small-angle error vector [rad] of q_est relative to q_true, body FRD (≈ roll, pitch, yaw errors)."""
    d = quat_multiply((q_true[0], -q_true[1], -q_true[2], -q_true[3]), q_est)
    s = 2.0 if d[0] >= 0.0 else -2.0
    return (s * d[1], s * d[2], s * d[3])


def is_finite(st: StateEstimate) -> bool:
    vals = (*st.pos_ned, *st.vel_ned, *st.q_ned_frd, *st.omega_frd, *st.gyro_bias_frd, *st.accel_ned)
    return all(math.isfinite(v) for v in vals)


class Synthetic:
    """Analytic sensor data for constant-velocity, level, north-facing flight at a fixed altitude.

    IMU at 250 Hz reads f = (0, 0, −g), ω = 0; magnetometer 100 Hz; barometer 50 Hz; GPS fixes measured on a
    5 Hz grid and delivered latency_s later (exact, noise-free). The estimator's local origin is the first fix,
    so the local truth is p(t) − p(t_first_measurement).
    """

    FIELD = (0.2, 0.0, 0.44)  # [gauss] NED, declination 0

    def __init__(self, vel_ne: tuple[float, float], latency_s: float = 0.12) -> None:
        self.vel = (vel_ne[0], vel_ne[1], 0.0)
        self.latency_us = round(latency_s * 1e6)
        self.home = (47.0, 8.0, 500.0)
        self.t_us = 0
        self.next_fix_us = 0
        self.queue: list[int] = []  # measurement times waiting for delivery
        self.first_meas_us: int | None = None

    def pos(self, t_us: int) -> tuple[float, float, float]:
        t = t_us * 1e-6
        return (self.vel[0] * t, self.vel[1] * t, 0.0)

    def local_truth(self, t_us: int) -> tuple[float, float, float]:
        p, p0 = self.pos(t_us), self.pos(self.first_meas_us or 0)
        return (p[0] - p0[0], p[1] - p0[1], p[2] - p0[2])

    def step(self, est: Estimator, gps_override=None) -> None:
        """Advance 4 ms and push the samples due; gps_override(sample) may replace a fix."""
        self.t_us += IMU_DT_US
        t = self.t_us
        est.push_imu(ImuSample(time_us=t, accel_frd=(0.0, 0.0, -G), gyro_frd=(0.0, 0.0, 0.0)))
        if t % 10_000 == 0:
            est.push_mag(MagSample(time_us=t, field_frd_gauss=self.FIELD))
        if t % 20_000 == 0:
            est.push_baro(BaroSample(time_us=t, pressure_pa=isa_pressure_pa(self.home[2]), temperature_degc=11.0))
        if t >= self.next_fix_us:
            self.queue.append(t)
            self.next_fix_us += 200_000
        if self.queue and t >= self.queue[0] + self.latency_us:
            tm = self.queue.pop(0)
            if self.first_meas_us is None:
                self.first_meas_us = tm
            lat, lon, alt = ned_to_geodetic(self.pos(tm), *self.home)
            s = GpsSample(time_us=t, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned=self.vel, eph_m=1.0, epv_m=1.5,
                          fix_type=3, satellites=10)
            if gps_override is not None:
                s = gps_override(s)
            if s is not None:
                est.push_gps(s)


def run_synthetic(est: Estimator, syn: Synthetic, seconds: float, gps_override=None) -> None:
    for _ in range(round(seconds * 1e6 / IMU_DT_US)):
        syn.step(est, gps_override)


# ---------------------------------------------------------------------------------------------------- accuracy
def test_resting_on_ground_attitude_bias_health_position_height():
    # GIVEN the default vehicle resting on the ground, motors off, default sensor noise, and an estimator that
    # knows only the local declination
    core = SimCore(seed=3)
    est = Estimator(params_for(core.env))
    att_err, pos_err, vel_err, h_err = [], [], [], []
    health_ok_from_5s = True
    # WHEN it runs 20 s at 250 Hz on the simulated sensor data
    for _ in range(20 * 250):
        feed(est, core.step((0.0, 0.0, 0.0, 0.0), IMU_DT_US))
        st, tr = est.estimate(core.time_us), core.truth()
        t = core.time_us * 1e-6
        if t >= 5.0:
            att_err.append(attitude_error(st.q_ned_frd, tr.q_ned_frd))
            pos_err.append([st.pos_ned[i] - tr.pos_ned[i] for i in (0, 1)])
            vel_err.append([st.vel_ned[i] - tr.vel_ned[i] for i in (0, 1, 2)])
            h_err.append(st.pos_ned[2] - tr.pos_ned[2])
            health_ok_from_5s &= st.health.all_ok
    # THEN after 5 s the attitude error is < 1° RMS on every axis
    rms = np.degrees(np.sqrt(np.mean(np.square(att_err), axis=0)))
    assert np.all(rms < 1.0), rms
    # AND the gyro bias estimate is within 0.003 rad/s of the simulator's true bias on every axis
    bias_err = np.subtract(st.gyro_bias_frd, core.imu.gyro_bias_frd)
    assert np.all(np.abs(bias_err) < 0.003), bias_err
    # AND the health is all_ok from 5 s on
    assert health_ok_from_5s
    # AND the horizontal position error stays < 0.5 m (its floor is the GPS bias wander since the origin fix:
    # σ ≈ 0.23 m per axis after 20 s with the default 0.3 m / 60 s Gauss–Markov bias) and the velocity error
    # < 0.15 m/s
    assert np.max(np.hypot(*np.transpose(pos_err))) < 0.5
    assert np.max(np.linalg.norm(vel_err, axis=1)) < 0.15
    # AND the height error stays < 0.1 m
    assert np.max(np.abs(h_err)) < 0.1
    assert all(v == 0 for v in est.rejected.values()), est.rejected


def test_hover_at_trim_attitude_and_vertical_velocity():
    # GIVEN the trirotor started in hover at 1 m at its trim (roll φ* ≈ −0.124 rad from the tail side force),
    # actuators held at trim, no controller (the trim is an exact equilibrium of the model: it barely moves),
    # and an estimator started in the air
    core = SimCore(seed=1)
    core.reset_hover(1.0)
    assert core.trim.roll == pytest.approx(-0.124, abs=0.002)
    est = Estimator(params_for(core.env))
    z0 = core.truth().pos_ned[2]
    att_err, vz_err, z_err = [], [], []
    # WHEN it runs 10 s
    for _ in range(10 * 250):
        feed(est, core.step(core.command, IMU_DT_US))
        st, tr = est.estimate(core.time_us), core.truth()
        t = core.time_us * 1e-6
        if t >= 1.0:
            att_err.append(attitude_error(st.q_ned_frd, tr.q_ned_frd))
        if t >= 2.0:
            vz_err.append(st.vel_ned[2] - tr.vel_ned[2])
            z_err.append(st.pos_ned[2] - (tr.pos_ned[2] - z0))  # local z = 0 is where the estimator started
    # THEN the attitude error (from 1 s on) is < 1° RMS per axis, the vertical velocity error < 0.1 m/s, and
    # the relative height error < 0.1 m
    rms = np.degrees(np.sqrt(np.mean(np.square(att_err), axis=0)))
    assert np.all(rms < 1.0), rms
    assert np.max(np.abs(vz_err)) < 0.1
    assert np.max(np.abs(z_err)) < 0.1
    assert st.health.attitude_ok and st.health.height_ok and st.health.position_ok


# ---------------------------------------------------------------------------------------------------- GPS latency
def steady_position_error(gps_delay_s: float, vel_ne: tuple[float, float]) -> float:
    est = Estimator(EstimatorParams(gravity=G, gps_delay_s=gps_delay_s))
    syn = Synthetic(vel_ne, latency_s=0.12)
    run_synthetic(est, syn, 20.0)
    st = est.estimate(syn.t_us)
    truth = syn.local_truth(syn.t_us)
    assert st.health.position_ok
    return math.hypot(st.pos_ned[0] - truth[0], st.pos_ned[1] - truth[1])


def test_gps_latency_is_compensated_by_the_delayed_innovation():
    # GIVEN level flight at a constant 2.24 m/s with exact sensors and GPS fixes delivered 120 ms late
    vel = (2.0, 1.0)
    lag = math.hypot(*vel) * 0.12
    # WHEN the estimator knows the delay (default gps_delay_s = 0.12) / ignores it (gps_delay_s = 0)
    err_comp = steady_position_error(0.12, vel)
    err_naive = steady_position_error(0.0, vel)
    # THEN with compensation the steady position error is < 0.05 m; without, it is the distance flown in the
    # latency, v · 0.12 s ≈ 0.27 m
    assert err_comp < 0.05
    assert err_naive == pytest.approx(lag, rel=0.1)
    assert err_naive > 5.0 * err_comp


# ---------------------------------------------------------------------------------------------------- bad input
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
    assert est.aligning and est.estimate(syn.t_us).health.height_ok
    # AND impossible parameters are refused by name
    with pytest.raises(ValueError, match="gps_delay_s"):
        EstimatorParams(gps_delay_s=0.6).validate()
    with pytest.raises(ValueError, match="tau_xy"):
        Estimator(EstimatorParams(tau_xy=0.0))
