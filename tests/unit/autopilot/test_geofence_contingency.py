"""The contingency geofence (PX4 2026: GF_CONT_H_MARGIN, GF_CONT_ACTION; docs/geofence-contingency.md): the margin
inside the geofence, its failsafe action, and what it refuses (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.commander.failsafe import FailsafeMonitor
from autopilot.commander.failsafe_policy import (
    FAILSAFE_PARAMS,
    GF_CONT_ACTIONS,
    GfContAction,
    geofence_cont_action,
    geofence_cont_restricts,
)
from autopilot.commander.params import PARAMS as COMMANDER_PARAMS
from autopilot.core.cycle import FailsafeInputs
from autopilot.core.topics import MissionItem, Mode, Plan
from autopilot.core.types import FailsafeAction as Action
from autopilot.core.types import Result
from autopilot.navigation import plan as pl
from autopilot.navigation.geofence import Geofence
from tests.unit.autopilot.test_geofence import (
    EXC_CIRCLE,
    EXC_POLY,
    INC_CIRCLE,
    INC_POLY,
    ORIGIN,
    fence,
    square,
)
from trirotor_sitl.inprocess import InProcessSitl


# ---------------------------------------------------------------------------------------------------- geometry
@pytest.mark.parametrize("shape,inside,between,outside", [
    # the margin is 20 m; each shape's boundary is 100 m east of home, or (exclusion) 100 m west of its far edge
    ((INC_POLY, square(100.0)), (0.0, 50.0), (0.0, 90.0), (0.0, 110.0)),
    ((INC_CIRCLE, (0.0, 0.0), 100.0), (0.0, 50.0), (0.0, 90.0), (0.0, 110.0)),
    ((EXC_POLY, square(50.0, 0.0, 150.0)), (0.0, 50.0), (0.0, 90.0), (0.0, 110.0)),
    ((EXC_CIRCLE, (0.0, 150.0), 50.0), (0.0, 50.0), (0.0, 90.0), (0.0, 110.0)),
], ids=["inclusion polygon", "inclusion circle", "exclusion polygon", "exclusion circle"])
def test_the_margin_is_breached_inside_the_fence_before_the_fence_itself(shape, inside, between, outside):
    # GIVEN one fence shape and GF_CONT_H_MARGIN 20 m
    g = fence(shape, cont_margin_m=20.0)
    assert g.contingency_enabled
    # THEN 50 m clear keeps the margin, 10 m clear is within it (but inside the fence), 10 m past is both
    assert g.contingency_breach(*inside) == ""
    assert g.contingency_breach(*between).startswith("within GF_CONT_H_MARGIN 20 m of ")
    assert g.contains(*between, 5.0)[0]
    assert g.contingency_breach(*outside) and not g.contains(*outside, 5.0)[0]


def test_the_margin_keeps_from_gf_max_hor_dist_and_not_from_gf_max_ver_dist():
    # GIVEN no fence plan, GF_MAX_HOR_DIST 300 m, GF_MAX_VER_DIST 50 m and a 150 m margin (PX4's mission case)
    g = Geofence(Plan(1), ORIGIN, max_hor_dist_m=300.0, max_ver_dist_m=50.0, cont_margin_m=150.0)
    # THEN 149 m from home keeps it and 151 m does not, at any height: the contingency geofence is horizontal
    assert g.contingency_breach(149.0, 0.0) == ""
    assert g.contingency_breach(0.0, -151.0) == "within GF_CONT_H_MARGIN 150 m of GF_MAX_HOR_DIST 300 m"
    assert g.horizontal_clearance(0.0, 0.0) == (300.0, "GF_MAX_HOR_DIST 300 m")


def test_a_margin_wider_than_the_home_distance_is_breached_everywhere_not_disabled():
    # GIVEN GF_MAX_HOR_DIST 100 m and a 100 m margin WHEN at home THEN the margin is breached there already
    g = Geofence(Plan(1), ORIGIN, max_hor_dist_m=100.0, cont_margin_m=100.0)
    assert g.contingency_enabled and g.contingency_breach(0.0, 0.0)


@pytest.mark.parametrize("margin,kw", [(0.0, {"max_hor_dist_m": 100.0}), (20.0, {"max_ver_dist_m": 30.0}),
                                       (20.0, {})], ids=["margin 0", "ceiling only", "no fence"])
def test_no_contingency_geofence_without_a_margin_or_a_horizontal_limit(margin, kw):
    # GIVEN a zero margin (PX4's default), or nothing horizontal to keep it from
    g = Geofence(Plan(1), ORIGIN, cont_margin_m=margin, **kw)
    # THEN there is no contingency geofence and nothing is within it
    assert not g.contingency_enabled
    assert g.contingency_breach(99.0, 0.0) == "" and g.contingency_path((0.0, 0.0), (1e4, 0.0)) == ""


def test_a_leg_between_two_clear_points_that_cuts_the_margin_of_an_exclusion_is_found():
    # GIVEN an exclusion circle of 30 m at 100 m north, and a 10 m margin
    g = fence((EXC_CIRCLE, (100.0, 0.0), 30.0), cont_margin_m=10.0)
    # WHEN a leg passes it 35 m east of its centre (5 m inside the margin), with both ends far from it
    why = g.contingency_path((0.0, 35.0), (200.0, 35.0))
    # THEN the leg is refused by the circle; 45 m east (5 m clear of the margin) it passes
    assert why == "within GF_CONT_H_MARGIN 10 m of exclusion circle 0"
    assert g.contingency_path((0.0, 45.0), (200.0, 45.0)) == ""
    # AND a leg that starts within the margin is refused, whichever way it goes
    assert g.contingency_path((138.0, 0.0), (300.0, 0.0))  # 8 m clear of the circle, flying away


def test_a_leg_that_cuts_the_margin_at_a_concave_corner_is_found():
    # GIVEN an L-shaped inclusion (a notch at n, e > 20) and a 5 m margin
    g = fence((INC_POLY, [(0.0, 0.0), (0.0, 40.0), (20.0, 40.0), (20.0, 20.0), (40.0, 20.0), (40.0, 0.0)]),
              cont_margin_m=5.0)
    # WHEN the leg runs from one arm to the other past the inner corner (20, 20), 1.4 m from it
    assert g.contingency_breach(8.0, 34.0) == "" and g.contingency_breach(34.0, 8.0) == ""
    # THEN it is refused; the leg through (10, 10) keeps 10 m from every edge and passes
    assert g.contingency_path((8.0, 34.0), (34.0, 8.0))
    assert g.contingency_path((10.0, 10.0), (10.0, 12.0)) == ""


# ---------------------------------------------------------------------------------------------------- failsafe
DEFAULTS = {d.name: d.default for d in FAILSAFE_PARAMS + COMMANDER_PARAMS}
FLYING = FailsafeInputs(t_s=0.0, armed=True, airborne=True, position_invalid=False, estimator_invalid=False,
                        gcs_age_s=0.5, battery_remaining=0.8, tilt_rad=0.1, rate_rad_s=0.2)
WITHIN = "within GF_CONT_H_MARGIN 40 m of inclusion polygon 0"


def test_the_parameters_are_px4s_with_px4s_defaults():
    p = {d.name: d for d in FAILSAFE_PARAMS}
    m, a = p["GF_CONT_H_MARGIN"], p["GF_CONT_ACTION"]
    assert (m.default, m.min, m.max, m.unit) == (0.0, 0.0, 10000.0, "m")
    assert (a.default, a.min, a.max) == (GfContAction.HOLD, 0, 5)
    assert set(GF_CONT_ACTIONS) == set(GfContAction)


@pytest.mark.parametrize("value,expected", [(0, Action.NONE), (1, Action.WARN), (2, Action.HOLD), (3, Action.RTL),
                                            (4, Action.HOLD), (5, Action.LAND)])
def test_gf_cont_action_proposes_its_action_within_the_margin(value, expected):
    # GIVEN GF_CONT_ACTION = value WHEN airborne within the margin THEN its action (4, unused, holds)
    d = FailsafeMonitor({**DEFAULTS, "GF_CONT_ACTION": value}).update(FLYING._replace(geofence_cont_breach=WITHIN))
    assert d.action is expected
    assert geofence_cont_action(value) is expected
    assert geofence_cont_restricts(value) == (expected > Action.WARN)
    if expected is not Action.NONE:
        assert d.reasons == (f"contingency geofence ({WITHIN})",)


def test_on_the_ground_the_margin_proposes_nothing():
    d = FailsafeMonitor(DEFAULTS).update(FLYING._replace(airborne=False, geofence_cont_breach=WITHIN))
    assert d.action is Action.NONE


def test_the_emergency_geofence_action_wins_when_it_is_more_severe():
    # GIVEN GF_ACTION Land and GF_CONT_ACTION Hold WHEN both are breached THEN Land
    d = FailsafeMonitor({**DEFAULTS, "GF_ACTION": 5}).update(
        FLYING._replace(geofence_cont_breach=WITHIN, geofence_breach="outside inclusion polygon 0"))
    assert d.action is Action.LAND and d.reasons[0] == "emergency geofence breach (outside inclusion polygon 0)"


def test_a_pilot_who_took_over_in_the_margin_is_held_again_at_the_fence_not_before():
    # GIVEN GF_ACTION and GF_CONT_ACTION Hold, and a commander flying in Position mode
    from autopilot.commander.commander import Commander
    from tests.unit.autopilot.test_commander import READY
    c, mon = Commander(), FailsafeMonitor(DEFAULTS)
    c.arm(0, [])
    c.mode = Mode.POSCTL
    # WHEN the vehicle enters the margin THEN it holds
    c.update(1, READY, mon.update(FLYING._replace(geofence_cont_breach=WITHIN)))
    assert c.mode is Mode.HOLD
    # WHEN the pilot takes over and flies on within the margin THEN the lasting condition does not hold it again
    c.mode = Mode.POSCTL
    c.update(2, READY, mon.update(FLYING._replace(geofence_cont_breach=WITHIN)))
    assert c.mode is Mode.POSCTL
    # WHEN the geofence itself is about to be breached THEN that new condition holds it again
    c.update(3, READY, mon.update(FLYING._replace(geofence_cont_breach=WITHIN,
                                                  geofence_breach="approaching inclusion polygon 0")))
    assert c.mode is Mode.HOLD


# ---------------------------------------------------------------------------------------------------- the vehicle
@pytest.fixture
def sitl() -> InProcessSitl:
    """A vehicle on the ground whose pre-arm checks pass (the in-process SITL, 3.5 s simulated)."""
    s = InProcessSitl(seed=1)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    return s


def _square_fence(half_m: float) -> Plan:
    """An inclusion square of ±half_m around the vehicle's origin, as fence items."""
    items = []
    for k, (n, e) in enumerate(square(half_m)):
        lat, lon = ORIGIN_OF["o"].to_geodetic(n, e)
        items.append(MissionItem(k, 6, INC_POLY, int(k == 0), 0, 4.0, 0.0, 0.0, 0.0, round(lat * 1e7),
                                 round(lon * 1e7), 0.0, 1))
    return Plan(1, tuple(items))


ORIGIN_OF: dict = {}


def _mission_north(north_m: float) -> Plan:
    """A take-off at the vehicle, then one waypoint north_m north, 10 m up."""
    o = ORIGIN_OF["o"]
    lat0, lon0 = o.to_geodetic(0.0, 0.0)
    lat, lon = o.to_geodetic(north_m, 0.0)
    return pl.make_plan(pl.MISSION, [
        MissionItem(0, 6, pl.NAV_TAKEOFF, 1, 1, 0.0, 0.0, 0.0, math.nan, round(lat0 * 1e7), round(lon0 * 1e7),
                    10.0, 0),
        MissionItem(1, 6, pl.NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7),
                    10.0, 0)])


def test_arming_is_denied_within_the_margin_and_a_mission_into_it_cannot_be_armed(sitl):
    # GIVEN a vehicle ready to arm at the centre of a ±30 m inclusion square (PX4's arming case)
    v = sitl.vehicle
    ORIGIN_OF["o"] = v._home.origin
    assert v.requests.commit_plan(_square_fence(30.0))[0] == pl.ACCEPTED
    assert not v.prearm_failures()
    # WHEN the margin is 40 m THEN the vehicle is within it: arming is denied, and again allowed at 10 m
    v.set_param("GF_CONT_H_MARGIN", 40.0)
    assert any("outside the contingency geofence" in f for f in v.prearm_failures())
    v.set_param("GF_CONT_ACTION", 1)  # warning only: not denied
    assert not v.prearm_failures()
    v.set_param("GF_CONT_ACTION", 2)
    v.set_param("GF_CONT_H_MARGIN", 10.0)
    assert not v.prearm_failures()
    # WHEN a mission to 25 m north (5 m from the edge) is uploaded and Mission mode selected
    assert v.requests.commit_plan(_mission_north(25.0))[0] == pl.ACCEPTED
    assert v.requests.set_mode(Mode.MISSION).result == Result.ACCEPTED
    # THEN arming is denied for the mission, naming its item
    fails = v.prearm_failures()
    assert any(f.startswith("mission leads outside the contingency geofence (mission item 1: within "
                            "GF_CONT_H_MARGIN 10 m") for f in fails), fails
    assert v.requests.arm(False).result != Result.ACCEPTED
    # AND a mission to 15 m north (15 m from the edge) arms
    assert v.requests.commit_plan(_mission_north(15.0))[0] == pl.ACCEPTED
    assert not v.prearm_failures()


def test_a_mission_start_into_the_margin_is_refused_before_arming(sitl):
    v = sitl.vehicle
    ORIGIN_OF["o"] = v._home.origin
    assert v.requests.commit_plan(_square_fence(30.0))[0] == pl.ACCEPTED
    v.set_param("GF_CONT_H_MARGIN", 10.0)
    assert v.requests.commit_plan(_mission_north(25.0))[0] == pl.ACCEPTED
    r = v.requests.mission_start(0)
    assert r.result == Result.TEMPORARILY_REJECTED and "contingency geofence" in r.reason
    assert not v._commander.armed


def _with_area(emergency_half_m: float, area_half_m: float) -> Plan:
    """An emergency inclusion square and a contingency geofence area (param3 = 1) inside it."""
    area = [it._replace(seq=it.seq + 4, current=0, param3=1.0) for it in _square_fence(area_half_m).items]
    return Plan(1, _square_fence(emergency_half_m).items + tuple(area))


def test_a_contingency_area_that_excludes_the_vehicle_denies_arming_and_a_mission_out_of_it(sitl):
    # GIVEN a vehicle at the centre of a ±100 m fence whose contingency area (param3 = 1) is ±30 m, margin 0
    v = sitl.vehicle
    ORIGIN_OF["o"] = v._home.origin
    assert v.requests.commit_plan(_with_area(100.0, 30.0))[0] == pl.ACCEPTED
    assert v._plans.fence.contingency_enabled and not v.prearm_failures()
    # WHEN a mission to 50 m north (outside the area, inside the fence) is selected THEN arming is denied by the area
    assert v.requests.commit_plan(_mission_north(50.0))[0] == pl.ACCEPTED
    assert v.requests.set_mode(Mode.MISSION).result == Result.ACCEPTED
    fails = v.prearm_failures()
    assert any("mission item 1: outside contingency inclusion polygon 0" in f for f in fails), fails
    # AND one to 20 m north arms
    assert v.requests.commit_plan(_mission_north(20.0))[0] == pl.ACCEPTED
    assert not v.prearm_failures()
    # WHEN the area is ±8 m about a point 20 m east (home outside it) THEN the plan loads and arming is denied
    far = Plan(1, _square_fence(100.0).items + tuple(
        it._replace(seq=it.seq + 4, current=0, param3=1.0, y=it.y + round(20.0 / 111_320.0 / math.cos(
            math.radians(it.x * 1e-7)) * 1e7)) for it in _square_fence(8.0).items))
    assert v.requests.commit_plan(far)[0] == pl.ACCEPTED
    assert any("outside the contingency geofence (outside contingency inclusion polygon 0)" in f
               for f in v.prearm_failures())
