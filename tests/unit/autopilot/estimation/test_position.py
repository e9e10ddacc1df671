"""Position filters and the flat-earth map: prediction, delayed estimates, corrections (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.geo import FlatEarth
from autopilot.estimation.position import PositionFilter

DT_US = 4000


def pf() -> PositionFilter:
    return PositionFilter(tau_xy=3.0, tau_z=1.0, kv_xy=1.0, kvb_xy=0.1, kv_z=0.1, kvb_z=0.01, accel_bias_limit=1.0,
                          history_s=0.5, history_len=512)


def test_constant_acceleration_is_integrated_exactly():
    # GIVEN a filter at rest / WHEN 1 s of a = (1, −2, 0.5) m/s² in 4 ms steps
    f = pf()
    for k in range(250):
        f.propagate((k + 1) * DT_US, 1.0, -2.0, 0.5, DT_US * 1e-6)
    # THEN v = a t, p = ½ a t² (the step p += (v + ½ a dt) dt is exact for a constant a)
    assert f.v == pytest.approx([1.0, -2.0, 0.5], abs=1e-12)
    assert f.p == pytest.approx([0.5, -1.0, 0.25], abs=1e-12)


def test_delayed_estimates_interpolate_the_history_and_include_later_corrections():
    # GIVEN 0.4 s at 1 m/s north
    f = pf()
    f.reset_axis(0, 0.0, 1.0)
    for k in range(100):
        f.propagate((k + 1) * DT_US, 0.0, 0.0, 0.0, DT_US * 1e-6)
    # WHEN the estimate 0.122 s ago (between two samples) is read / THEN it is where the vehicle was then
    assert f.delayed(400_000 - 122_000)[0] == pytest.approx(0.278, abs=1e-12)
    # AND a later position correction shifts the past estimates with it (the history holds p − corrections)
    f.shift(0, 0.5)
    assert f.delayed(400_000 - 122_000)[0] == pytest.approx(0.778, abs=1e-12)
    # AND times before the history or after its end clamp to them
    assert f.delayed(0)[0] == pytest.approx(0.5 + 0.004, abs=1e-12) and f.delayed(10**9)[0] == f.p[0]


def test_position_error_with_position_aiding_only_decays_with_the_triple_pole():
    # GIVEN a vertical filter (τ = 1 s) 1 m off, corrected from an exact position fix every 20 ms, no velocity aid
    f = pf()
    f.reset_axis(2, 1.0, 0.0)
    t = 0
    for _ in range(250):  # 5 s
        t += 20_000
        for k in range(5):
            f.propagate(t - 20_000 + (k + 1) * DT_US, 0.0, 0.0, 0.0, DT_US * 1e-6)
        f.correct_position(2, 0.0 - f.delayed(t)[2], 0.02)
    # THEN the error e = p − p_true obeys (s + 1/τ)³ e = 0 from e(0) = 1, v(0) = b(0) = 0, i.e. ė(0) = −k1 = −3,
    # ë(0) = −k2 + k1² = 6: e(t) = (1 − 2t + t²/2) e^(−t), 0.0236 m at 5 s (tolerance 0.005 m: corrections every
    # 20 ms, k1 dt = 0.06, on a 1 s time constant)
    assert f.p[2] == pytest.approx((1 - 10 + 12.5) * math.exp(-5.0), abs=0.005)


def test_flat_earth_round_trip_and_scale():
    # GIVEN an origin at 47° N / THEN 0.001° of latitude is ≈ 111.2 m (WGS84 meridian radius there), and the map
    # round-trips
    m = FlatEarth(47.0, 8.0)
    north, east = m.to_ne(47.001, 8.001)
    assert north == pytest.approx(111.2, rel=1e-3) and east == pytest.approx(111.32 * math.cos(math.radians(47)),
                                                                              rel=2e-3)
    assert m.to_geodetic(north, east) == pytest.approx((47.001, 8.001), abs=1e-12)
