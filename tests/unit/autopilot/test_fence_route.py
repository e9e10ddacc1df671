"""The return route around the geofence (pure; autopilot/navigation/fence_route.py), GIVEN / WHEN / THEN."""
from __future__ import annotations

import math

from autopilot.core.topics import Plan
from autopilot.navigation.fence_route import LEG_CLEARANCE, ROUTE_MARGIN_M, route_around
from autopilot.navigation.geofence import Geofence
from tests.unit.autopilot.test_geofence import EXC_CIRCLE, EXC_POLY, INC_POLY, ORIGIN, fence, items, square


def legs(start, route, goal):
    pts = [start, *route, goal]
    return list(zip(pts, pts[1:]))


def length(start, route, goal) -> float:
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in legs(start, route, goal))


def worst_clearance(g: Geofence, start, route, goal, samples: int = 400) -> float:
    """[m] the smallest clearance along the flown chain, sampled densely (inner points only)."""
    worst = math.inf
    for a, b in legs(start, route, goal):
        for k in range(1, samples):
            t = k / samples
            worst = min(worst, g.horizontal_clearance(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))[0])
    return worst


def test_a_clear_line_and_no_fence_need_no_route():
    # GIVEN an exclusion square well east of the line WHEN routing north THEN the line is flown as it is
    g = fence((EXC_POLY, square(10.0, 0.0, 100.0)))
    assert route_around(g, (0.0, 0.0), (200.0, 0.0)) == []
    assert route_around(Geofence(Plan(1), ORIGIN), (0.0, 0.0), (200.0, 0.0)) == []


def test_an_exclusion_square_across_the_line_is_flown_round_by_its_corners():
    # GIVEN a 40 m exclusion square centred on the line from (0, 0) to (200, 0)
    g = fence((EXC_POLY, square(20.0, 100.0, 0.0)))
    start, goal = (0.0, 0.0), (200.0, 0.0)
    # WHEN routing THEN two corner points, on one side, each about the margin off both edges (√2 · 5 m out)
    route = route_around(g, start, goal)
    assert route is not None and len(route) == 2, route
    assert all(abs(abs(e) - (20.0 + ROUTE_MARGIN_M)) < 0.01 for _, e in route), route
    # AND every leg keeps the clearance, and the chain is the shortest round the grown square
    assert worst_clearance(g, start, route, goal) >= LEG_CLEARANCE * ROUTE_MARGIN_M - 1e-6
    c = 20.0 + ROUTE_MARGIN_M
    shortest = 2.0 * math.hypot(80.0 - ROUTE_MARGIN_M, c) + 2.0 * c
    assert length(start, route, goal) <= shortest + 0.01


def test_a_circle_and_a_polygon_together_and_the_inclusion_are_respected():
    # GIVEN an inclusion square of ±150 m, an exclusion circle on the line and a polygon beside it
    g = fence((INC_POLY, square(150.0)), (EXC_CIRCLE, (0.0, 0.0), 40.0), (EXC_POLY, square(15.0, 0.0, 60.0)))
    start, goal = (-100.0, 0.0), (100.0, 0.0)
    route = route_around(g, start, goal)
    # THEN a route is found and nothing on it comes closer than the kept clearance
    assert route
    assert worst_clearance(g, start, route, goal) >= LEG_CLEARANCE * ROUTE_MARGIN_M - 1e-6
    # AND it goes round the west of the circle, where there is no polygon (the shorter way)
    assert all(e < 0.0 for _, e in route), route


def test_px4s_acceptance_plan_return_goes_round_its_exclusions():
    # GIVEN PX4's multicopter_mission_geofence_avoid.plan fences (its coordinates; its first item is 1 m from the
    # origin, PX4's default SITL home)
    def ne(lat, lon):
        return ORIGIN.to_ne(lat, lon)
    poly_ex = [ne(47.3991036, 8.5368519), ne(47.3985883, 8.5434353), ne(47.3967667, 8.5442537),
               ne(47.3968827, 8.5417818)]
    poly_in = [ne(47.39999163985872, 8.535047740378417), ne(47.39994510029728, 8.545445143543049),
               ne(47.39274987948735, 8.551976999573185), ne(47.39365751759516, 8.53812458836515)]
    circle = (ne(47.395306422855064, 8.54286777893347), 111.05361447891983)
    g = Geofence(Plan(1, items((EXC_POLY, poly_ex), (INC_POLY, poly_in), (EXC_CIRCLE, circle[0], circle[1]))),
                 ORIGIN)
    # WHEN the return starts at the mission's third waypoint, from where the straight line home crosses the polygon
    start = ne(47.39635128979426, 8.53915466175144)
    assert not g.horizontal_leg_keeps(start, (0.0, 0.0), 0.0)
    route = route_around(g, start, (0.0, 0.0))
    # THEN a route is found that keeps the clearance all the way home
    assert route, route
    assert worst_clearance(g, start, route, (0.0, 0.0)) >= LEG_CLEARANCE * ROUTE_MARGIN_M - 1e-6


def test_a_goal_inside_an_exclusion_has_no_route():
    g = fence((EXC_POLY, square(20.0, 100.0, 0.0)))
    assert route_around(g, (0.0, 0.0), (100.0, 0.0)) is None
