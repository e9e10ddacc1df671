"""Attitude state: exact gyro propagation, heading rotation, bias clamp, alignment clock (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.rotation import euler_from_quat, quat_from_euler
from autopilot.estimation.attitude import AttitudeState
from tests.unit.autopilot.estimation.support import quat_mul, same_rotation

DT = 0.004  # [s]


def state() -> AttitudeState:
    return AttitudeState(bias_limit=0.1, align_s=10.0)


def test_constant_rate_integrates_to_the_exact_angle():
    # GIVEN a level attitude
    att = state()
    # WHEN a roll rate of 0.5 rad/s is propagated for 1 s in 4 ms steps
    for _ in range(250):
        att.propagate(0.5, 0.0, 0.0, DT)
    # THEN the roll is ω t = 0.5 rad: the quaternion exponential is exact for a constant rate, so only rounding
    # remains (250 steps × a few ulp)
    roll, pitch, yaw = euler_from_quat(att.q)
    assert roll == pytest.approx(0.5, abs=1e-12) and abs(pitch) < 1e-15 and abs(yaw) < 1e-15
    assert att.age_s == pytest.approx(1.0, abs=1e-12)


def test_rates_are_body_frame_rates():
    # GIVEN a vehicle rolled 0.3 rad
    att = state()
    q0 = quat_from_euler(0.3, 0.0, 0.0)
    att.initialise(q0, (0.0, 0.0, 0.0))
    # WHEN it turns about its own z axis at 0.4 rad/s for 0.5 s
    for _ in range(125):
        att.propagate(0.0, 0.0, 0.4, DT)
    # THEN the result is q0 ⊗ q_z(0.2): the rate is applied in the body frame (right multiplication)
    assert same_rotation(att.q, quat_mul(q0, (math.cos(0.1), 0.0, 0.0, math.sin(0.1))), 1e-13)


def test_heading_rotation_changes_yaw_only():
    # GIVEN an attitude with roll 0.2, pitch −0.1, yaw 0.5 rad
    att = state()
    att.initialise(quat_from_euler(0.2, -0.1, 0.5), (0.0, 0.0, 0.0))
    # WHEN it is turned 0.3 rad about the NED down axis
    att.rotate_heading(0.3)
    # THEN yaw is 0.8 rad and roll and pitch are unchanged
    assert euler_from_quat(att.q) == pytest.approx((0.2, -0.1, 0.8), abs=1e-14)


def test_bias_is_clamped_per_component():
    # GIVEN a bias limit of 0.1 rad/s / WHEN a bias beyond it is set / THEN each component is clamped
    att = state()
    att.set_bias(0.5, -0.05, -2.0)
    assert att.bias == (0.1, -0.05, -0.1)


def test_alignment_clock():
    # GIVEN an attitude initialised with align_s = 10 s
    att = state()
    assert not att.initialised
    att.initialise((1.0, 0.0, 0.0, 0.0), (0.01, 0.0, 0.0))
    # WHEN 1 s is propagated / THEN it is still aligning; ending the alignment switches to flight gains for good
    for _ in range(250):
        att.propagate(0.0, 0.0, 0.0, DT)
    assert att.aligning
    att.end_alignment()
    att.propagate(0.0, 0.0, 0.0, DT)
    assert not att.aligning
    # AND a new initialisation restarts the clock; reset forgets everything
    att.initialise((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert att.aligning and att.age_s == 0.0
    att.reset()
    assert not att.initialised and att.q == (1.0, 0.0, 0.0, 0.0) and att.bias == (0.0, 0.0, 0.0)
