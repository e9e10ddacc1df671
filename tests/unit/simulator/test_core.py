"""SimCore: sensors stepped with the physics on integer-µs time; seeds reproduce runs (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import dataclasses

import pytest

from simulator.airframe import table1
from simulator.core import SensorConfig, SimCore
from simulator.environment import Disturbance, DisturbanceMode, Environment, Wind

ENV = Environment(wind=Wind(steady_ned=(2.0, -1.0, 0.0), gust_sigma=(0.5, 0.5, 0.2)),
                  disturbance=Disturbance(mode=DisturbanceMode.TORQUE))


def _fly(seed: int, steps: int = 500) -> list:
    core = SimCore(env=ENV, seed=seed)
    core.reset_hover(1.0)
    out = []
    for _ in range(steps):
        frame = core.step(core.command, 4000)
        out.append((frame, core.truth()))
    return out


def test_a_seed_reproduces_a_run_bit_for_bit():
    # GIVEN two simulators with the same seed, noise, gusts and disturbance on
    # WHEN both fly 2 s with the same commands
    a, b = _fly(7), _fly(7)
    # THEN every sensor sample and every truth state is identical, to the bit
    assert a == b
    # AND another seed gives other noise
    c = _fly(8)
    assert [f.imu for f, _ in a] != [f.imu for f, _ in c]


def test_sensor_rates_follow_their_configuration():
    # GIVEN a simulator stepped at 250 Hz for 2 s
    frames = [f for f, _ in _fly(1, steps=500)]
    # THEN the IMU comes every step, the magnetometer at 100 Hz, the barometer at 50 Hz, GPS at 5 Hz
    assert len(frames) == 500
    n_mag = sum(f.mag is not None for f in frames)
    n_baro = sum(f.baro is not None for f in frames)
    n_gps = sum(f.gps is not None for f in frames)
    assert 199 <= n_mag <= 201 and 99 <= n_baro <= 101
    # the first fix is sampled at t = 0 and delivered 120 ms later, then one every 200 ms
    assert n_gps == 10
    assert all(f.gps.time_us - f.gps.sample_time_us == 120_000 for f in frames if f.gps is not None)


def test_noise_free_sensors_read_the_truth_at_hover():
    # GIVEN ideal sensors and a vehicle at hover trim
    core = SimCore(sensors=SensorConfig.noise_free(), seed=0)
    core.reset_hover(2.0)
    # WHEN one step is taken
    frame = core.step(core.command, 4000)
    truth = core.truth()
    # THEN the IMU reads the ideal specific force and rate (interval means = instantaneous values at an equilibrium)
    assert frame.imu.accel_frd == pytest.approx(truth.specific_force_frd, abs=1e-9)
    assert frame.imu.gyro_frd == pytest.approx(truth.omega_frd, abs=1e-12)


def test_gyro_sees_the_levelling_at_a_touchdown():
    # GIVEN ideal sensors and a vehicle descending at 0.5 m/s rolled 7° (as this airframe hovers), rotors off
    import math
    from simulator.rotation import quat_from_euler
    core = SimCore(sensors=SensorConfig.noise_free(), seed=0)
    core.reset_state((0, 0, -0.01), (0, 0, 0.5), quat_from_euler(math.radians(-7.0), 0.0, 0.0), (0, 0, 0), (0, 0, 0),
                     0.0)
    # WHEN it lands (the ground levels it on its legs)
    frames = [core.step((0, 0, 0, 0), 4000) for _ in range(10)]
    # THEN the gyro's integral over the samples is the +7° of roll the levelling turned (a delta angle, not a jump
    # the gyro never saw)
    rolled = sum(f.imu.gyro_frd[0] * 0.004 for f in frames)
    assert core.truth().on_ground and rolled == pytest.approx(math.radians(7.0), abs=1e-3)


def test_accelerometer_sees_the_touchdown_impulse():
    # GIVEN ideal sensors and a vehicle falling onto the ground at ~1 m/s with rotors stopped
    core = SimCore(sensors=SensorConfig.noise_free(), seed=0)
    core.reset_state((0, 0, -0.05), (0, 0, 1.0), (1.0, 0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), 0.0)
    # WHEN it lands
    frames = [core.step((0, 0, 0, 0), 4000) for _ in range(30)]
    # THEN one IMU sample shows the stop as a large upward specific force (delta-v / dt), then −g at rest;
    # before it, free fall reads ~0
    z = [f.imu.accel_frd[2] for f in frames]
    assert core.plant.on_ground
    assert min(z) < -100.0  # ~1 m/s stopped within one 4 ms sample: ≈ −250 m/s² − g
    assert abs(z[0]) < 1e-6 and z[-1] == pytest.approx(-9.8, abs=1e-9)


def test_a_physics_step_too_long_for_the_actuator_lags_is_refused_with_the_field():
    # GIVEN an airframe with a 1 ms motor lag (RK4 at 4 ms would diverge: h/τ = 4 > 2.785)
    fast = dataclasses.replace(table1(), tau_motor_up=0.001, tau_motor_down=0.001)
    # WHEN a core is built with the default 4 ms step THEN it is refused, naming the lag and the step it needs
    with pytest.raises(ValueError, match=r"tau_motor_up = 0.001 s needs a step of at most 500 µs"):
        SimCore(fast)
    # AND a step short enough is accepted, and the rotor then follows its lag without blowing up
    core = SimCore(fast, physics_dt_us=500)
    core.reset_hover(5.0)
    for _ in range(50):
        core.advance((15.0, 15.0, 15.0, 0.0), 4000)
    assert all(abs(w - 15.0) < 1e-6 for w in core.plant.x[13:16])


@pytest.mark.parametrize("unit,attr", [("mag", "field_frd_gauss"), ("baro", "pressure_hpa")])
def test_a_stuck_magnetometer_or_barometer_keeps_reporting_its_last_value(unit, attr):
    from simulator.faults import TYPE_NAMES, TYPE_OK, UNIT_NAMES
    # GIVEN a noisy simulator climbing at 1 m/s (every sample differs)
    core = SimCore(env=ENV, seed=3)
    core.reset_hover(1.0)
    core.plant.x[5] = -1.0

    def samples(steps: int) -> list:
        out = []
        for _ in range(steps):
            s = getattr(core.step(core.command, 4000), unit)
            if s is not None:
                out.append(s)
        return out

    before = samples(50)
    # WHEN the sensor is stuck (PX4's FAILURE_TYPE_STUCK) for 0.4 s, then cleared
    core.inject_fault(UNIT_NAMES[unit], TYPE_NAMES["stuck"], 0)
    stuck = samples(100)
    core.inject_fault(UNIT_NAMES[unit], TYPE_OK, 0)
    after = samples(50)
    # THEN it kept its rate with fresh timestamps and the value of its last good sample, then moved again
    assert len(stuck) >= 10 and len({s.time_us for s in stuck}) == len(stuck)
    assert {getattr(s, attr) for s in stuck} == {getattr(before[-1], attr)}
    assert len({getattr(s, attr) for s in after}) == len(after)
