"""The two processes keep their own copies of the rotation and geodetic formulas (they share only the wire):
both copies must agree (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core import rotation as ap
from autopilot.core.geo import FlatEarth
from simulator import rotation as sim
from simulator.environment import ned_to_geodetic


def test_euler_quaternion_round_trips_agree(rng):
    # GIVEN random ZYX Euler angles away from gimbal lock
    for _ in range(500):
        e = (rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1))
        # WHEN both sides build the quaternion and read the angles back THEN they agree to rounding
        qa, qs = ap.quat_from_euler(*e), sim.quat_from_euler(*e)
        assert qa == pytest.approx(qs, abs=1e-15)
        assert ap.euler_from_quat(qa) == pytest.approx(sim.euler_from_quat(qs), abs=1e-12)
        assert ap.yaw_from_quat(qa) == pytest.approx(ap.euler_from_quat(qa)[2], abs=1e-15)


def test_body_to_ned_rotation_agrees(rng):
    for _ in range(200):
        q = sim.quat_normalize(tuple(rng.normal(size=4)))
        v = tuple(rng.normal(size=3))
        assert ap.rotate_frd_to_ned(q, v) == pytest.approx(sim.rotate(sim.dcm_from_quat(q), v), abs=1e-12)


@pytest.mark.parametrize("lat0,lon0", [(47.397742, 8.545594), (-33.9, 151.2), (64.8, -147.7), (0.0, 0.0)])
def test_flat_earth_maps_agree_and_invert(lat0, lon0):
    # GIVEN a home and offsets up to 5 km
    fe = FlatEarth(lat0, lon0)
    for n, e in [(0.0, 0.0), (190.0, -40.0), (-5000.0, 3000.0)]:
        # WHEN the simulator maps an offset to WGS84 and the autopilot maps it back
        lat, lon, _ = ned_to_geodetic((n, e, 0.0), lat0, lon0, 400.0)
        # THEN the autopilot's map gives the same point, and its inverse the same offset (to 1 mm)
        assert fe.to_geodetic(n, e) == pytest.approx((lat, lon), abs=1e-11)
        assert fe.to_ne(lat, lon) == pytest.approx((n, e), abs=1e-3)


def test_wrap_pi_is_the_principal_value():
    for a in np.linspace(-20.0, 20.0, 401):
        w = ap.wrap_pi(float(a))
        assert -math.pi < w <= math.pi and math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
