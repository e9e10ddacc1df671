"""Vibration levels and clipping counts (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.estimation.vibration import RANGE_M_S2, VibrationMonitor

DT = 0.004  # [s] 250 Hz


def test_a_steady_acceleration_is_no_vibration_and_a_fast_sine_is_its_rms():
    # GIVEN 20 s at 250 Hz of gravity plus a 50 Hz, 2 m/s² sine on x
    v = VibrationMonitor()
    for k in range(5000):
        v.update((2.0 * math.sin(2 * math.pi * 50 * k * DT), 0.0, -9.8), DT)
    # THEN x reads its RMS (the 5 Hz floor passes ~10 % of 50 Hz: within 10 %), y and z nothing
    x, y, z = v.levels
    assert x == pytest.approx(2.0 / math.sqrt(2.0), rel=0.1) and y < 1e-9 and z < 1e-6
    assert v.clipping == [0, 0, 0]


def test_clipping_counts_samples_at_the_range_and_bad_samples_are_ignored():
    v = VibrationMonitor()
    v.update((0.0, 0.0, -RANGE_M_S2), DT)
    v.update((math.nan, 0.0, 0.0), DT)
    v.update((0.0, 0.0, -9.8), 0.0)
    assert v.clipping == [0, 0, 1]
