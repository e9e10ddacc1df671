"""The speed through a fly-through waypoint (PX4's FlightTaskAuto turn limit), autopilot/navigation/tasks/mission.py."""
from __future__ import annotations

import math

import pytest

from autopilot.navigation.params import NavParams
from autopilot.navigation.tasks.mission import fly_through_speed, max_speed_to_stop

NAV = NavParams()  # PX4's defaults: MPC_XY_TRAJ_P 0.5, MPC_ACC_HOR 3 m/s², MPC_JERK_AUTO 4 m/s³


def test_a_straight_line_keeps_the_cruise_speed():
    # GIVEN collinear waypoints 20 m apart WHEN flown through at 5 m/s THEN no turn limit: the cruise speed
    assert fly_through_speed((0, 0, -10), (20, 0, -10), (40, 0, -10), 5.0, NAV, 10.0) == 5.0


@pytest.mark.parametrize("deg,rad_m", [(90.0, 2.0), (90.0, 10.0), (45.0, 2.0), (135.0, 2.0)])
def test_a_turn_is_limited_by_the_centripetal_budget_in_the_acceptance_radius(deg, rad_m):
    # GIVEN a turn of `deg` (the heading change) at a waypoint with acceptance radius rad_m
    turn = math.radians(deg)
    nxt = (20.0 + 50.0 * math.cos(turn), 50.0 * math.sin(turn), -10.0)
    v = fly_through_speed((0, 0, -10), (20, 0, -10), nxt, 20.0, NAV, rad_m)
    # THEN v = √(0.5 · 3 · r · tan(α/2)), α = π − heading change the angle between the legs at the waypoint
    alpha = math.pi - turn
    assert v == pytest.approx(math.sqrt(0.5 * 3.0 * rad_m * math.tan(alpha / 2.0)), rel=1e-9)


def test_a_short_next_leg_limits_the_speed_to_what_can_stop_in_it():
    # GIVEN a straight line whose next leg is 2 m long
    v = fly_through_speed((0, 0, 0), (20, 0, 0), (22, 0, 0), 10.0, NAV, 10.0)
    # THEN the speed is the one that can stop in 2 m with 3 m/s² and the jerk delay: v² = 2a(d − 2av/j)
    a, j = 3.0, 4.0
    assert v == pytest.approx(max_speed_to_stop(2.0, a, j)) and v * v == pytest.approx(2 * a * (2.0 - v * 2 * a / j))
    assert v < 10.0


def test_a_reversal_or_a_repeated_waypoint_stops():
    assert fly_through_speed((0, 0, 0), (20, 0, 0), (0, 0, 0), 5.0, NAV, 10.0) == pytest.approx(0.0, abs=1e-6)
    assert fly_through_speed((0, 0, 0), (20, 0, 0), (20, 0, 0), 5.0, NAV, 10.0) == 0.0
