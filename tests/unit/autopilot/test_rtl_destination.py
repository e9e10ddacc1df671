"""RTL_TYPE's destination choice (autopilot/navigation/tasks/rtl.py ``choose_destination``, PX4's rtl.cpp
direct types) and the return-time estimate, GIVEN / WHEN / THEN."""
from __future__ import annotations

import math

import pytest

from autopilot.core.params import ParamError
from autopilot.navigation.params import NavParams
from autopilot.navigation.tasks.rtl import choose_destination, return_time_s
from trirotor_sitl.inprocess import InProcessSitl

NAN = math.nan
HOME = (0.0, 0.0, 0.0)
NAV = NavParams()


def names(rtl_type, pos, rally, battery_s=NAN):
    return choose_destination(rtl_type, pos, HOME, rally, battery_s, NAV)[1]


@pytest.mark.parametrize("rtl_type", [0, 3])
def test_types_0_and_3_take_the_closest_of_home_and_the_rally_points(rtl_type):
    # GIVEN a rally point 300 m north WHEN the return starts 400 m north THEN the rally point; above home, home
    assert names(rtl_type, (400.0, 0.0, -20.0), [(300.0, 0.0, 0.0)]) == "rally point 0"
    assert names(rtl_type, (0.0, 0.0, -20.0), [(100.0, -100.0, 0.0)]) == "home"
    # AND a rally point less than 2 m nearer than home does not win
    assert names(rtl_type, (50.0, 0.0, -20.0), [(99.0, 0.0, 0.0)]) == "home"


def test_type_1_prefers_any_rally_point_to_home_and_type_5_never_takes_home():
    assert names(1, (0.0, 0.0, -20.0), [(100.0, -100.0, 0.0)]) == "rally point 0"
    assert names(1, (0.0, 0.0, -20.0), []) == "home"
    assert names(5, (0.0, 0.0, -20.0), [(100.0, -100.0, 0.0)]) == "rally point 0"
    p, name = choose_destination(5, (30.0, 5.0, -20.0), HOME, [], NAN, NAV)
    assert name.startswith("here") and p == (30.0, 5.0, -20.0)


def test_type_6_goes_home_when_the_battery_allows_else_to_a_rally_point():
    pos, rally = (400.0, 0.0, -20.0), [(300.0, 0.0, 0.0)]
    t_home = return_time_s(pos, HOME, NAV)
    # THEN home when the battery lasts longer than the estimate (with its margin), else the rally point even if
    # it is farther than home; and, with no battery time, the closest of the two (as type 0)
    assert names(6, pos, rally, battery_s=t_home + 1.0) == "home"
    assert names(6, pos, rally, battery_s=t_home - 1.0) == "rally point 0"
    assert names(6, (0.0, 0.0, -20.0), [(100.0, -100.0, 0.0)], battery_s=1.0) == "rally point 0"
    assert names(6, pos, rally) == "rally point 0"
    assert names(6, (0.0, 0.0, -20.0), [(100.0, -100.0, 0.0)]) == "home"
    assert names(6, pos, [], battery_s=1.0) == "home"  # nowhere else to go


def test_the_return_time_adds_climb_cruise_descent_landing_and_the_margin():
    # GIVEN 400 m out at 20 m, home at 0: the cone gives 60 m (RTL_RETURN_ALT); climb 40 m, cruise 400 m, descend
    # 30 m to RTL_DESCEND_ALT, land 30 m
    n = NAV
    t = (40.0 / n.v_up + 400.0 / n.cruise + 30.0 / n.v_down + 30.0 / n.land_speed) * n.rtl_time_factor
    assert return_time_s((400.0, 0.0, -20.0), HOME, n) == pytest.approx(t + n.rtl_time_margin)


def test_mission_path_return_types_are_refused_at_parameter_set_with_the_reason():
    s = InProcessSitl(seed=1)
    for bad in (2, 4):
        with pytest.raises(ParamError, match="not built"):
            s.vehicle.set_param("RTL_TYPE", bad)
    assert s.vehicle.set_param("RTL_TYPE", 6) == 6
