"""PX4 stick shaping and the manual-mode stick maps: values at the deadzone edges and at full stick
(GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.rotation import quat_from_euler, rotate_frd_to_ned
from autopilot.core.topics import ManualInput
from autopilot.navigation.tasks import sticks
from autopilot.navigation.tasks.sticks import PX4_STICKS, deadzone, expo, expo_deadzone


def sticks_in(pitch=0.0, roll=0.0, throttle=0.5, yaw=0.0) -> ManualInput:
    return ManualInput(0, pitch, roll, throttle, yaw, 0, (245, 190))


@pytest.mark.parametrize("v,expected", [(0.0, 0.0), (0.1, 0.0), (-0.1, 0.0), (0.55, 0.5), (-0.55, -0.5),
                                        (1.0, 1.0), (-1.0, -1.0), (1.5, 1.0)])
def test_deadzone_is_zero_inside_and_rescaled_outside(v, expected):
    assert deadzone(v, 0.1) == pytest.approx(expected)


def test_deadzone_is_continuous_at_its_edge():
    assert deadzone(0.1 + 1e-9, 0.1) == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("v,expected", [(0.0, 0.0), (0.5, 0.275), (-0.5, -0.275), (1.0, 1.0), (-1.0, -1.0)])
def test_expo_is_px4s_cubic_blend(v, expected):
    assert expo(v, 0.6) == pytest.approx(expected)


def test_expo_deadzone_is_expo_of_the_deadzoned_stick():
    assert expo_deadzone(0.55, 0.6, 0.1) == pytest.approx(0.275)
    assert expo_deadzone(0.09, 0.6, 0.1) == 0.0 and expo_deadzone(1.0, 0.6, 0.1) == 1.0


# ---------------------------------------------------------------------------------------------- POSCTL
def test_posctl_full_forward_is_mpc_vel_manual():
    t = sticks.posctl_target(sticks_in(pitch=1.0))
    assert t.vel_forward_m_s == pytest.approx(10.0) and t.vel_right_m_s == 0.0
    assert t.climb_rate_m_s == 0.0 and t.yaw_rate_rad_s == 0.0


def test_posctl_sticks_at_the_deadzone_edge_command_nothing():
    t = sticks.posctl_target(sticks_in(pitch=0.1, roll=-0.1, throttle=0.55, yaw=0.1))
    assert t == pytest.approx((0.0, 0.0, 0.0, 0.0), abs=1e-12)


def test_posctl_diagonal_full_stick_is_limited_to_the_unit_circle():
    t = sticks.posctl_target(sticks_in(pitch=1.0, roll=1.0))
    assert math.hypot(t.vel_forward_m_s, t.vel_right_m_s) == pytest.approx(10.0)
    assert t.vel_forward_m_s == pytest.approx(t.vel_right_m_s)


def test_posctl_half_stick_follows_expo_and_deadzone():
    # (0.55 − 0.1)/0.9 = 0.5 → expo 0.275 → 2.75 m/s
    assert sticks.posctl_target(sticks_in(roll=0.55)).vel_right_m_s == pytest.approx(2.75)


@pytest.mark.parametrize("throttle,climb", [(1.0, 3.0), (0.0, -1.5), (0.5, 0.0), (0.55, 0.0), (0.45, 0.0),
                                            (0.775, 3.0 * 0.275), (0.225, -1.5 * 0.275)])
def test_throttle_about_the_centre_is_the_climb_rate(throttle, climb):
    assert sticks.climb_rate(throttle) == pytest.approx(climb)


def test_full_yaw_stick_is_mpc_man_y_max():
    assert sticks.yaw_rate(1.0) == pytest.approx(math.radians(150.0))
    assert sticks.yaw_rate(-1.0) == pytest.approx(-math.radians(150.0))


def test_heading_frame_forward_at_yaw_90_is_east():
    n, e = sticks.heading_to_ned(2.0, 0.0, math.radians(90.0))
    assert n == pytest.approx(0.0, abs=1e-12) and e == pytest.approx(2.0)


# ---------------------------------------------------------------------------------------------- ALTCTL / STAB
def test_full_forward_stick_tilts_nose_down_by_mpc_man_tilt_max():
    t = sticks.tilt_target(sticks_in(pitch=1.0))
    assert t.pitch_rad == pytest.approx(-math.radians(35.0)) and t.roll_rad == pytest.approx(0.0, abs=1e-12)


def test_full_right_stick_rolls_right_by_mpc_man_tilt_max():
    t = sticks.tilt_target(sticks_in(roll=1.0))
    assert t.roll_rad == pytest.approx(math.radians(35.0)) and t.pitch_rad == pytest.approx(0.0, abs=1e-12)


def test_diagonal_tilt_is_limited_to_mpc_man_tilt_max():
    # GIVEN full forward-right stick
    t = sticks.tilt_target(sticks_in(pitch=1.0, roll=1.0))
    # THEN the body z axis leans 35° in total, toward forward-right
    z_ned = rotate_frd_to_ned(quat_from_euler(t.roll_rad, t.pitch_rad, t.yaw_offset_rad), (0.0, 0.0, -1.0))
    assert math.acos(-z_ned[2]) == pytest.approx(math.radians(35.0))
    assert z_ned[0] > 0 and z_ned[1] > 0 and z_ned[0] == pytest.approx(z_ned[1])


def test_centred_sticks_are_level():
    assert sticks.tilt_target(sticks_in()) == (0.0, 0.0, 0.0)


def test_altctl_combines_tilt_climb_and_yaw():
    t = sticks.altctl_target(sticks_in(pitch=1.0, throttle=1.0, yaw=1.0))
    assert t.pitch_rad == pytest.approx(-math.radians(35.0)) and t.climb_rate_m_s == pytest.approx(3.0)
    assert t.yaw_rate_rad_s == pytest.approx(math.radians(150.0))


@pytest.mark.parametrize("throttle,thrust", [(0.0, 0.08), (0.25, 0.29), (0.5, 0.5), (0.75, 0.75), (1.0, 1.0)])
def test_stabilized_throttle_curve_puts_hover_thrust_at_centre(throttle, thrust):
    assert sticks.stabilized_thrust(throttle) == pytest.approx(thrust)


def test_stabilized_zero_throttle_on_the_ground_is_zero_thrust():
    assert sticks.stabilized_thrust(0.0, landed=True) == 0.0


def test_stabilized_hover_thrust_follows_mpc_thr_hover():
    p = PX4_STICKS._replace(thr_hover=0.42)
    assert sticks.stabilized_target(sticks_in(), p).thrust == pytest.approx(0.42)


@pytest.mark.parametrize("inp,centred", [
    (sticks_in(), True), (sticks_in(pitch=0.1, roll=-0.1, yaw=0.1, throttle=0.55), True),
    (sticks_in(pitch=0.11), False), (sticks_in(throttle=0.6), False), (sticks_in(yaw=-0.2), False),
])
def test_centred_sticks_detector(inp, centred):
    assert sticks.is_centred(inp, 0.1) is centred
