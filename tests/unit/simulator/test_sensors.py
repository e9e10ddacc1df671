"""Sensor models: noise statistics, geometry, timing and reproducibility (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from simulator.environment import isa_pressure_pa, magnetic_field_ned_gauss
from simulator.normals import NormalStream
from simulator.rotation import quat_from_euler
from simulator.sensors import (Barometer, BaroNoise, Gps, GpsNoise, Imu, ImuNoise, Magnetometer, MagNoise)
from simulator.sensors.noise import gauss_markov_step, stationary_gm_coeffs

LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0
FIELD = magnetic_field_ned_gauss(LAT0, LON0, ALT0)
DT = 0.004  # [s] 250 Hz IMU
NO_BIAS = dict(accel_random_walk=0.0, gyro_random_walk=0.0, accel_turn_on_sigma=0.0, gyro_turn_on_sigma=0.0)


def _geo_to_ned(lat: float, lon: float, alt: float) -> tuple[float, float, float]:
    """Independent inverse map: WGS84 metres per degree series (latitude/longitude arc lengths at home)."""
    p = math.radians(LAT0)
    m_lat = 111132.92 - 559.82 * math.cos(2 * p) + 1.175 * math.cos(4 * p) - 0.0023 * math.cos(6 * p)
    m_lon = 111412.84 * math.cos(p) - 93.5 * math.cos(3 * p) + 0.118 * math.cos(5 * p)
    return (lat - LAT0) * m_lat, (lon - LON0) * m_lon, ALT0 - alt


def _gps_fixes(gps: Gps, pos, vel, n_fixes: int, step_us: int = 40_000) -> list:
    """Step the receiver on a grid that hits every sample and delivery instant; collect n_fixes fixes."""
    fixes, t = [], 0
    while len(fixes) < n_fixes:
        fix = gps.update(t, pos, vel)
        if fix is not None:
            fixes.append(fix)
        t += step_us
    return fixes


def test_imu_white_noise_matches_noise_density():
    # GIVEN an IMU with white noise only and a constant true input
    noise = ImuNoise(**NO_BIAS)
    imu = Imu(noise, np.random.default_rng(1))
    sf, om, n = (0.3, -0.2, -9.8), (0.01, -0.02, 0.5), 20000
    # WHEN it is sampled N times at dt = 4 ms
    s = [imu.measure(i * 4000, sf, om, DT) for i in range(n)]
    acc, gyr = np.array([x.accel_frd for x in s]), np.array([x.gyro_frd for x in s])
    # THEN per axis the std is ND/√dt within 10 % and the mean is the input within 4σ/√N
    for data, truth, nd in ((acc, sf, noise.accel_noise_density), (gyr, om, noise.gyro_noise_density)):
        sigma = nd / math.sqrt(DT)
        for i in range(3):
            assert data[:, i].std() == pytest.approx(sigma, rel=0.10)
            assert abs(data[:, i].mean() - truth[i]) < 4 * sigma / math.sqrt(n)


@pytest.mark.parametrize("sigma_rw, tau", [(3.8785e-05, 1000.0), (0.006, 300.0)])
def test_gauss_markov_ensemble_variance_matches_analytic(sigma_rw, tau):
    # GIVEN an ensemble of zero biases with the default gyro / accel walk
    m, k = 10000, 2500
    bias, rng = np.zeros(m), np.random.default_rng(2)
    # WHEN each is stepped k times at dt (10 s)
    for _ in range(k):
        bias = gauss_markov_step(bias, sigma_rw, tau, DT, rng.standard_normal(m))
    # THEN Var = σ_rw² τ/2 (1 − exp(−2T/τ)) within 10 %
    expected = sigma_rw ** 2 * tau / 2 * (1 - math.exp(-2 * k * DT / tau))
    assert bias.var() == pytest.approx(expected, rel=0.10)


def test_imu_bias_walk_reaches_stationary_variance():
    # GIVEN an IMU with the default random walks but a short correlation time (20 ms), no turn-on bias
    tau = 0.02
    noise = ImuNoise(accel_bias_tau=tau, gyro_bias_tau=tau, accel_turn_on_sigma=0.0, gyro_turn_on_sigma=0.0)
    imu = Imu(noise, np.random.default_rng(3))
    # WHEN it runs for 40000 samples (8000 τ), after a burn-in of 50 τ
    biases = []
    for i in range(40250):
        imu.measure(i * 4000, (0.0, 0.0, -9.8), (0.0, 0.0, 0.0), DT)
        if i >= 250:
            biases.append((*imu.accel_bias_frd, *imu.gyro_bias_frd))
    b = np.array(biases)
    # THEN each axis's bias variance is the stationary σ_rw² τ / 2 within 10 %
    for i in range(6):
        rw = noise.accel_random_walk if i < 3 else noise.gyro_random_walk
        assert b[:, i].var() == pytest.approx(rw ** 2 * tau / 2, rel=0.10)


def test_turn_on_bias_spread_matches_sigma():
    # GIVEN many IMUs with turn-on biases only, each with its own stream spawned from one seed
    noise = ImuNoise(accel_random_walk=0.0, gyro_random_walk=0.0, accel_turn_on_sigma=0.196)
    imus = [Imu(noise, np.random.default_rng(s)) for s in np.random.SeedSequence(4).spawn(2000)]
    # WHEN their biases are read before and after a sample
    acc, gyr = np.array([m.accel_bias_frd for m in imus]), np.array([m.gyro_bias_frd for m in imus])
    imus[0].measure(0, (0.0, 0.0, -9.8), (0.0, 0.0, 0.0), DT)
    # THEN the spread is the configured σ within 10 % and the bias is constant
    for i in range(3):
        assert acc[:, i].std() == pytest.approx(noise.accel_turn_on_sigma, rel=0.10)
        assert gyr[:, i].std() == pytest.approx(noise.gyro_turn_on_sigma, rel=0.10)
    assert imus[0].accel_bias_frd == tuple(acc[0]) and imus[0].gyro_bias_frd == tuple(gyr[0])
    # AND the default IMU has no accel turn-on bias
    assert Imu(ImuNoise(), np.random.default_rng(0)).accel_bias_frd == (0.0, 0.0, 0.0)


def test_zero_noise_reproduces_truth_and_draws_nothing():
    # GIVEN every sensor with zero noise
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    imu, mag = Imu(ImuNoise.zero(), rng), Magnetometer(MagNoise.zero(), FIELD, rng)
    baro, gps = Barometer(BaroNoise.zero(), ALT0, rng), Gps(GpsNoise.zero(), LAT0, LON0, ALT0, rng)
    sf, om = (0.1, -0.3, -9.7), (0.2, 0.1, -0.4)
    # WHEN they are sampled
    s = [imu.measure(i * 4000, sf, om, DT) for i in range(10)]
    m = mag.measure(0, (1.0, 0.0, 0.0, 0.0), 0.01)
    b = baro.measure(0, -12.5, 0.02)
    fix = _gps_fixes(gps, (3.0, 4.0, -5.0), (1.0, -2.0, 0.5), 1)[0]
    # THEN they read the truth exactly and the generator was never touched
    assert all(x.accel_frd == sf and x.gyro_frd == om for x in s)
    assert m.field_frd_gauss == FIELD
    assert b.pressure_hpa * 100.0 == pytest.approx(isa_pressure_pa(ALT0 + 12.5), abs=1e-9)
    assert fix.vel_ned == (1.0, -2.0, 0.5)
    assert rng.bit_generator.state == state


def _run_all(seed: int) -> list:
    rng = np.random.default_rng(seed)
    imu, mag = Imu(ImuNoise(), rng), Magnetometer(MagNoise(), FIELD, rng)
    baro, gps = Barometer(BaroNoise(), ALT0, rng), Gps(GpsNoise(), LAT0, LON0, ALT0, rng)
    out = [imu.measure(i * 4000, (0.0, 0.0, -9.8), (0.0, 0.0, 0.0), DT) for i in range(20)]
    out += [mag.measure(i * 10000, (1.0, 0.0, 0.0, 0.0), 0.01) for i in range(5)]
    out += [baro.measure(i * 20000, -3.0, 0.02) for i in range(5)]
    return out + _gps_fixes(gps, (1.0, 2.0, -3.0), (0.0, 0.0, 0.0), 3)


def test_same_seed_is_bit_identical_and_another_seed_differs():
    # GIVEN / WHEN all four sensors built twice from the same seed and once from another
    a, b, c = _run_all(11), _run_all(11), _run_all(12)
    # THEN the same seed gives identical samples (dataclass equality compares every float exactly)
    assert a == b
    # AND another seed changes every noisy sample
    assert all(x != z for x, z in zip(a, c))


def test_mag_reads_field_rotated_into_body_with_configured_noise():
    # GIVEN a noise-free magnetometer
    mag = Magnetometer(MagNoise.zero(), FIELD, np.random.default_rng(6))
    fn, fe, fd = FIELD
    # WHEN the vehicle is level facing north, then yawed 90° right (nose east)
    north = mag.measure(0, (1.0, 0.0, 0.0, 0.0), 0.01).field_frd_gauss
    east = mag.measure(10000, quat_from_euler(0.0, 0.0, math.pi / 2), 0.01).field_frd_gauss
    # THEN it reads the NED field, then (east, −north, down) on (forward, right, down)
    assert north == pytest.approx(FIELD, abs=1e-15)
    assert east == pytest.approx((fe, -fn, fd), abs=1e-12)
    # AND with white noise only at 100 Hz the std is ND/√dt within 10 %
    noisy = Magnetometer(MagNoise(random_walk=0.0), FIELD, np.random.default_rng(7))
    level = (1.0, 0.0, 0.0, 0.0)
    data = np.array([noisy.measure(i * 10000, level, 0.01).field_frd_gauss for i in range(20000)])
    sigma = MagNoise().noise_density / math.sqrt(0.01)
    for i in range(3):
        assert data[:, i].std() == pytest.approx(sigma, rel=0.10)
        assert abs(data[:, i].mean() - FIELD[i]) < 4 * sigma / math.sqrt(len(data))


def test_baro_pressure_gradient_altitude_inverse_and_noise():
    # GIVEN a noise-free barometer at home 488 m AMSL
    baro = Barometer(BaroNoise.zero(), ALT0, np.random.default_rng(8))
    # WHEN it reads at the ground and 100 m up
    g0, g100 = baro.measure(0, 0.0, 0.02), baro.measure(20000, -100.0, 0.02)
    # THEN the pressure falls by ρ g 100 within 2 % (ρ = p / (R T) at the mid altitude)
    rho = isa_pressure_pa(ALT0 + 50.0) / (287.053 * (288.15 - 0.0065 * (ALT0 + 50.0)))
    assert (g0.pressure_hpa - g100.pressure_hpa) * 100.0 == pytest.approx(rho * 9.80665 * 100.0, rel=0.02)
    # AND the pressure altitude recovers the true altitude, the temperature follows the lapse rate
    for down in (0.0, -100.0, -1500.0, 30.0):
        s = baro.measure(0, down, 0.02)
        assert s.pressure_alt_m == pytest.approx(ALT0 - down, abs=1e-6)
        assert s.temperature_degc == pytest.approx(15.0 - 0.0065 * (ALT0 - down), abs=1e-9)
    # AND with noise the pressure std is the configured σ within 10 %
    noise = BaroNoise()
    noisy = Barometer(noise, ALT0, np.random.default_rng(9))
    p = np.array([noisy.measure(i * 20000, -10.0, 0.02).pressure_hpa for i in range(20000)]) * 100.0
    assert p.std() == pytest.approx(noise.pressure_sigma_pa, rel=0.10)
    assert abs(p.mean() - isa_pressure_pa(ALT0 + 10.0)) < 4 * noise.pressure_sigma_pa / math.sqrt(len(p))
    # AND a drift accumulates as rate × time
    drifting = Barometer(BaroNoise(pressure_sigma_pa=0.0, drift_pa_per_s=0.5), ALT0, np.random.default_rng(0))
    last = [drifting.measure(i * 20000, 0.0, 0.02) for i in range(500)][-1]
    assert last.pressure_hpa * 100.0 - isa_pressure_pa(ALT0) == pytest.approx(0.5 * 10.0, rel=1e-9)


def test_gps_timing_rate_and_latency_are_exact():
    # GIVEN a noise-free GPS stepped at 1 kHz for 2 s
    noise = GpsNoise.zero()
    gps = Gps(noise, LAT0, LON0, ALT0, np.random.default_rng(10))
    fixes = [f for t in range(0, 2_000_001, 1000) if (f := gps.update(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))]
    # THEN fixes are sampled every 1/rate from t = 0 and each is delivered exactly latency later
    period_us, latency_us = round(1e6 / noise.rate_hz), round(noise.latency_s * 1e6)
    assert [f.sample_time_us for f in fixes] == [k * period_us for k in range(10)]
    assert all(f.time_us - f.sample_time_us == latency_us for f in fixes)
    assert all(f.fix_type == 3 and f.satellites == noise.satellites for f in fixes)


def test_gps_position_maps_back_to_ned():
    # GIVEN a noise-free GPS
    gps = Gps(GpsNoise.zero(), LAT0, LON0, ALT0, np.random.default_rng(10))
    # WHEN the vehicle is 100 m north, then at another offset
    north = _gps_fixes(gps, (100.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1)[0]
    other = _gps_fixes(Gps(GpsNoise.zero(), LAT0, LON0, ALT0, np.random.default_rng(0)),
                       (-37.5, 82.25, -20.0), (0.0, 0.0, 0.0), 1)[0]
    # THEN 100 m north is ~100/111132 deg of latitude, and both map back to NED within 1 mm
    assert north.lat_deg - LAT0 == pytest.approx(100.0 / 111132.0, rel=1e-3)
    assert north.lon_deg == LON0
    for fix, pos in ((north, (100.0, 0.0, 0.0)), (other, (-37.5, 82.25, -20.0))):
        assert _geo_to_ned(fix.lat_deg, fix.lon_deg, fix.alt_m) == pytest.approx(pos, abs=1e-3)


def test_gps_noise_matches_white_and_bias_sigma():
    pos, vel = (10.0, -5.0, -30.0), (2.0, -1.0, 0.5)
    # GIVEN a GPS with white noise only, and an ensemble of GPS with the full default model
    white = GpsNoise(bias_sigma_xy=0.0, bias_sigma_z=0.0)
    full = GpsNoise()
    # WHEN many fixes are collected
    f1 = _gps_fixes(Gps(white, LAT0, LON0, ALT0, np.random.default_rng(13)), pos, vel, 2000)
    seeds = np.random.SeedSequence(14).spawn(400)
    ens = [Gps(full, LAT0, LON0, ALT0, np.random.default_rng(s)) for s in seeds]
    f2 = [f for g in ens for f in _gps_fixes(g, pos, vel, 5)]
    # THEN the white position and velocity errors have the configured σ within 15 %
    e1 = np.array([_geo_to_ned(f.lat_deg, f.lon_deg, f.alt_m) for f in f1]) - pos
    v1 = np.array([f.vel_ned for f in f1]) - vel
    for i, (sp, sv) in enumerate(((white.pos_sigma_xy, white.vel_sigma_xy),) * 2 +
                                 ((white.pos_sigma_z, white.vel_sigma_z),)):
        assert e1[:, i].std() == pytest.approx(sp, rel=0.15)
        assert v1[:, i].std() == pytest.approx(sv, rel=0.15)
    # AND over the ensemble the error is white + bias: σ = sqrt(σ_w² + σ_b²) within 15 %, zero mean
    e2 = np.array([_geo_to_ned(f.lat_deg, f.lon_deg, f.alt_m) for f in f2]) - pos
    bias = np.array([g.pos_bias_ned for g in ens])
    for i, (sw, sb) in enumerate(((full.pos_sigma_xy, full.bias_sigma_xy),) * 2 +
                                 ((full.pos_sigma_z, full.bias_sigma_z),)):
        assert e2[:, i].std() == pytest.approx(math.hypot(sw, sb), rel=0.15)
        assert abs(e2[:, i].mean()) < 4 * sb / math.sqrt(len(ens))
        assert bias[:, i].std() == pytest.approx(sb, rel=0.15)


def test_stationary_gauss_markov_keeps_variance_and_decorrelates():
    # GIVEN an ensemble started in the stationary distribution of the GPS bias (σ 0.3 m, τ 60 s)
    sigma, tau, dt, m = 0.3, 60.0, 0.2, 20000
    rng = np.random.default_rng(15)
    x0 = sigma * rng.standard_normal(m)
    phi, q = stationary_gm_coeffs(sigma, tau, dt)
    # WHEN it is propagated for 60 s of 5 Hz steps
    x = x0
    for _ in range(300):
        x = phi * x + q * rng.standard_normal(m)
    # THEN the variance stays σ² and the correlation with the start is exp(−T/τ), both within 10 %
    assert x.var() == pytest.approx(sigma ** 2, rel=0.10)
    assert np.corrcoef(x0, x)[0, 1] == pytest.approx(math.exp(-300 * dt / tau), rel=0.10)


@pytest.mark.parametrize("block", [1, 7, 4096])
def test_normal_stream_hands_out_exactly_the_sequence_of_single_draws(block):
    # GIVEN two generators with one seed: one read in blocks through NormalStream, one a call at a time
    stream, direct = NormalStream(np.random.default_rng(11), block=block), np.random.default_rng(11)
    # WHEN both give out groups of 12, 3 and 10000 normals (crossing block boundaries, one larger than a block)
    for k in [12, 3, 12, 10000, 3] * 3:
        values, i = stream.take(k)
        # THEN each group is exactly what one call per group would have drawn
        assert values[i:i + k] == direct.standard_normal(k).tolist()
