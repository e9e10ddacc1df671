"""Contingency geofence areas: fence items of level 1 (param3; docs/geofence-contingency.md §3). The cases follow
PX4's navigator unit tests of the same feature (ContGeofenceTest), in our words (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest

from autopilot.core.topics import MissionItem, Plan
from autopilot.navigation import plan as pl
from autopilot.navigation.geofence import Geofence
from tests.unit.autopilot.test_geofence import EXC_CIRCLE, EXC_POLY, INC_CIRCLE, INC_POLY, ORIGIN, items, square

EMERGENCY, CONTINGENCY = 0.0, 1.0


def levelled(*fences: tuple[tuple, float]) -> tuple[MissionItem, ...]:
    """(fence, level) pairs → consecutive items, each fence's items with param3 = its level."""
    out: list[MissionItem] = []
    for f, level in fences:
        out += [it._replace(seq=len(out) + k, current=int(not out and k == 0), param3=level)
                for k, it in enumerate(items(f))]
    return tuple(out)


def geofence(*fences: tuple[tuple, float], **kw) -> Geofence:
    plan = Plan(1, levelled(*fences))
    assert pl.validate_plan(plan)[0] == pl.ACCEPTED, pl.validate_plan(plan)
    return Geofence(plan, ORIGIN, **kw)


@pytest.mark.parametrize("kind", ["inclusion polygon", "exclusion polygon", "inclusion circle", "exclusion circle"])
def test_each_level_is_checked_by_its_own_geofence(kind):
    # GIVEN an emergency shape and a contingency area of the same kind: inclusions of 500 m / 300 m half width
    # round home, exclusions of 50 m / 100 m round (0, 300)
    def shape(level):
        cont = level == CONTINGENCY
        if kind == "inclusion polygon":
            return (INC_POLY, square(300.0 if cont else 500.0))
        if kind == "exclusion polygon":
            return (EXC_POLY, square(100.0 if cont else 50.0, 0.0, 300.0))
        if kind == "inclusion circle":
            return (INC_CIRCLE, (0.0, 0.0), 300.0 if cont else 500.0)
        return (EXC_CIRCLE, (0.0, 300.0), 100.0 if cont else 50.0)
    g = geofence((shape(EMERGENCY), EMERGENCY), (shape(CONTINGENCY), CONTINGENCY))
    inclusion = kind.startswith("inclusion")
    # THEN home is inside both; between the two boundaries only the contingency geofence is breached, and by its
    # own name; past both, both are
    assert g.contains(0.0, 0.0, 10.0)[0] and g.contingency_breach(0.0, 0.0) == ""
    between = 400.0 if inclusion else 225.0
    assert g.contains(0.0, between, 10.0)[0]
    assert g.contingency_breach(0.0, between) == ("outside" if inclusion else "inside") + f" contingency {kind} 0"
    beyond = 600.0 if inclusion else 300.0
    assert not g.contains(0.0, beyond, 10.0)[0] and g.contingency_breach(0.0, beyond)


def test_a_contingency_area_alone_is_no_emergency_boundary_and_needs_no_margin():
    # GIVEN only a contingency inclusion square of 300 m, GF_CONT_H_MARGIN 0 (its default)
    g = geofence(((INC_POLY, square(300.0)), CONTINGENCY))
    # THEN there is no emergency geofence, but the contingency geofence is on, and 400 m east is outside it
    assert not g.enabled and g.contains(0.0, 400.0, 10.0) == (True, "")
    assert g.contingency_enabled
    assert g.contingency_breach(0.0, 400.0) == "outside contingency inclusion polygon 0"
    # AND without the area (the same plan at the emergency level) there is no contingency geofence at all
    assert not geofence(((INC_POLY, square(300.0)), EMERGENCY)).contingency_enabled


def test_contingency_areas_replace_the_margin_for_the_plans_shapes():
    # GIVEN an emergency inclusion square of 500 m half width and GF_CONT_H_MARGIN 100 m
    plain = geofence(((INC_POLY, square(500.0)), EMERGENCY), cont_margin_m=100.0)
    assert plain.cont_plan_margin_m == 100.0
    assert plain.contingency_breach(0.0, 380.0) == "" and plain.contingency_breach(0.0, 420.0)
    # WHEN the plan also has a contingency area of 450 m
    g = geofence(((INC_POLY, square(500.0)), EMERGENCY), ((INC_POLY, square(450.0)), CONTINGENCY),
                 cont_margin_m=100.0)
    # THEN the area is the contingency geofence: 420 m east keeps it, 470 m does not; the margin is 0 for the plan
    assert g.cont_plan_margin_m == 0.0
    assert g.contingency_breach(0.0, 420.0) == ""
    assert g.contingency_breach(0.0, 470.0) == "outside contingency inclusion polygon 0"


def test_gf_max_hor_dist_keeps_its_margin_beside_the_areas():
    # GIVEN a contingency area of 1000 m, GF_MAX_HOR_DIST 300 m and a 100 m margin
    g = geofence(((INC_POLY, square(1000.0)), CONTINGENCY), max_hor_dist_m=300.0, cont_margin_m=100.0)
    # THEN 190 m from home is fine and 210 m is within the margin of GF_MAX_HOR_DIST
    assert g.contingency_breach(190.0, 0.0) == ""
    assert g.contingency_breach(0.0, 210.0) == "within GF_CONT_H_MARGIN 100 m of GF_MAX_HOR_DIST 300 m"


def test_an_area_that_excludes_home_loads_and_home_is_then_outside_it():
    # GIVEN a contingency exclusion circle of 100 m round home
    g = geofence(((EXC_CIRCLE, (0.0, 0.0), 100.0), CONTINGENCY))
    # THEN the plan is a valid fence (home is allowed by the emergency geofence) and home is outside the contingency one
    assert g.home_inside() == (True, "")
    assert g.contingency_breach(0.0, 0.0) == "inside contingency exclusion circle 0"


def test_a_leg_across_a_contingency_exclusion_is_refused_although_its_ends_are_allowed():
    # GIVEN a contingency exclusion circle of 100 m at (0, 300)
    g = geofence(((EXC_CIRCLE, (0.0, 300.0), 100.0), CONTINGENCY))
    # THEN (0, 0) and (0, 600) are both allowed, the leg between them is not; a leg clear of it is
    assert g.contingency_breach(0.0, 0.0) == "" and g.contingency_breach(0.0, 600.0) == ""
    assert g.contingency_path((0.0, 0.0), (0.0, 600.0)) == "inside contingency exclusion circle 0"
    assert g.contingency_path((0.0, 0.0), (300.0, 0.0)) == ""


def test_a_leg_to_beyond_the_gf_max_hor_dist_margin_is_refused_beside_the_areas():
    # GIVEN a 1000 m area, GF_MAX_HOR_DIST 300 m, margin 100 m THEN a leg that ends 250 m out is refused
    g = geofence(((INC_POLY, square(1000.0)), CONTINGENCY), max_hor_dist_m=300.0, cont_margin_m=100.0)
    assert g.contingency_path((0.0, 0.0), (250.0, 0.0)).startswith("within GF_CONT_H_MARGIN 100 m")
    assert g.contingency_path((0.0, 0.0), (150.0, 0.0)) == ""
