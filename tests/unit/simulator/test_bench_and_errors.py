"""The bench (simulator/bench.py) and the uncalibrated board's errors (simulator/sensors/errors.py), GIVEN / WHEN /
THEN: a held side reads ±g on its axis, a spin reads its rate, the errors are drawn per seed and are off by
default."""
from __future__ import annotations

import math

import numpy as np
import pytest

from simulator.core import SimCore
from simulator.sensors.errors import SensorErrors, board_rotation

G = 9.80665


def mean_imu(core: SimCore, seconds: float):
    frames = [core.step(core.command, 4000) for _ in range(round(seconds / 0.004))]
    return (np.mean([f.imu.accel_frd for f in frames], axis=0), np.mean([f.imu.gyro_frd for f in frames], axis=0))


def test_a_held_side_reads_g_on_its_axis_and_a_spin_reads_its_rate():
    # GIVEN the vehicle held on its left side
    core = SimCore(seed=1)
    b = core.start_bench()
    b.hold_side("left")
    mean_imu(core, 1.5)  # turning there
    a, w = mean_imu(core, 1.0)
    # THEN the accelerometer reads +g on y (PX4's "left") and the gyro nothing but its turn-on bias (σ 0.0087
    # rad/s: 4σ) and the 1 s mean of its noise (0.001 rad/s)
    assert tuple(a) == pytest.approx((0.0, G, 0.0), abs=0.05) and np.abs(w).max() < 0.036
    # WHEN it is turned about the vertical (body y) at 90°/s / THEN the gyro reads that, the accelerometer still g
    b.spin((0.0, math.radians(90.0), 0.0))
    a, w = mean_imu(core, 1.0)
    assert abs(w[1] - math.radians(90.0)) < 0.036 and abs(a[1] - G) < 0.05
    # AND released it is back on the ground, level, and the physics holds it there
    core.release_bench()
    a, _ = mean_imu(core, 1.0)
    assert tuple(a) == pytest.approx((0.0, 0.0, -G), abs=0.05)


def test_the_errors_are_drawn_per_seed_within_their_ranges_and_off_by_default():
    e1 = SensorErrors.draw(np.random.default_rng([1, 0xCA1]))
    assert e1 == SensorErrors.draw(np.random.default_rng([1, 0xCA1]))
    assert e1 != SensorErrors.draw(np.random.default_rng([2, 0xCA1]))
    assert max(abs(x) for x in e1.accel_offset) <= 0.4 and max(abs(s - 1) for s in e1.accel_scale) <= 0.02
    assert SimCore(seed=1).errors is None and SimCore(seed=1, sensor_errors=True).errors is not None
    # AND turning them on changes no other random number: the barometer (no errors) reads the same
    plain, errs = SimCore(seed=4), SimCore(seed=4, sensor_errors=True)
    for _ in range(50):
        fp, fe = plain.step(plain.command, 4000), errs.step(errs.command, 4000)
    assert fp.baro is None or fp.baro.pressure_hpa == fe.baro.pressure_hpa
    assert fp.imu.accel_frd != fe.imu.accel_frd


def test_the_board_rotation_is_a_rotation():
    r = np.array(board_rotation(0.03, -0.02))
    assert np.allclose(r @ r.T, np.eye(3)) and math.isclose(np.linalg.det(r), 1.0)
