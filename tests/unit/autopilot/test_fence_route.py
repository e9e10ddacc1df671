"""The return route around the geofence (pure; autopilot/navigation/fence_route.py), GIVEN / WHEN / THEN."""
from __future__ import annotations

import math

import numpy as np

from autopilot.core.topics import Plan
from autopilot.navigation.fence_route import LEG_CLEARANCE, ROUTE_MARGIN_M, FenceRouter, route_around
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


def test_a_return_that_begins_past_the_fence_gets_back_in_the_short_way_and_round_the_exclusion():
    # GIVEN a ±150 m inclusion and a 40 m exclusion square between where a breach left the vehicle and home
    g = fence((INC_POLY, square(150.0)), (EXC_POLY, square(20.0, 75.0, 0.0)))
    start, goal = (153.0, 0.0), (0.0, 0.0)  # 3 m past the inclusion's north edge (GF_ACTION acts at the breach)
    # WHEN routing home THEN a route is found (not "returning straight" across the exclusion)
    route = route_around(g, start, goal)
    assert route, route
    # AND once the chain is 0.1 m inside the fence it never leaves it again, and it keeps the clearance from the
    # exclusion (the first leg may start at the start's own depth: never deeper than 3 m outside)
    pts = [start, *route, goal]
    inside, worst_after = False, math.inf
    for a, b in zip(pts, pts[1:]):
        for k in range(1, 400):
            t = k / 400
            c = g.horizontal_clearance(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))[0]
            assert c > -3.0 - 1e-6, c
            inside = inside or c >= LEG_CLEARANCE * ROUTE_MARGIN_M
            if inside:
                worst_after = min(worst_after, c)
    assert worst_after >= LEG_CLEARANCE * ROUTE_MARGIN_M - 1e-6


def test_a_return_that_begins_inside_an_exclusion_leaves_it_and_goes_round():
    # GIVEN the vehicle 2 m inside the far edge of an exclusion square on the line home
    g = fence((EXC_POLY, square(20.0, 100.0, 0.0)))
    start, goal = (118.0, 0.0), (0.0, 0.0)
    # WHEN routing THEN it goes round (a straight return would cross 38 m of the exclusion)
    route = route_around(g, start, goal)
    assert route and len(route) >= 2, route
    assert all(abs(e) > 20.0 for _, e in route), route


def test_sharp_corners_of_an_exclusion_are_passed_at_the_margin():
    # GIVEN a flat triangle exclusion across the line, its two base corners sharp (18 degrees)
    g = fence((EXC_POLY, [(100.0, -60.0), (120.0, 0.0), (100.0, 60.0)]))
    start, goal = (0.0, 0.0), (200.0, 0.0)
    # WHEN routing THEN a route is found round one base corner and keeps the clearance (the corner point is
    # the margin off both edges: 5 m / sin 9.2 degrees = 31 m from the vertex, capped at 15 m)
    route = route_around(g, start, goal)
    assert route, route
    assert worst_clearance(g, start, route, goal) >= LEG_CLEARANCE * ROUTE_MARGIN_M - 1e-6


def test_a_concave_inclusion_is_flown_round_its_inner_corners():
    # GIVEN a U-shaped inclusion (two 40 m wide arms, 100 m long, joined at the south) and a return from the
    # top of the west arm to the top of the east arm
    u = [(0.0, 0.0), (0.0, 120.0), (100.0, 120.0), (100.0, 80.0), (40.0, 80.0), (40.0, 40.0), (100.0, 40.0),
         (100.0, 0.0)]
    g = fence((INC_POLY, u))
    start, goal = (90.0, 20.0), (90.0, 100.0)
    # WHEN routing THEN the chain passes the two inner (reflex) corners of the U, not its outer corners
    route = route_around(g, start, goal)
    assert route, route
    assert worst_clearance(g, start, route, goal) >= LEG_CLEARANCE * ROUTE_MARGIN_M - 1e-6
    # the shortest chain round the grown inner corners is about 2 * 56 + 50 = 162 m; the outer corners: > 200 m
    assert length(start, route, goal) < 175.0, (length(start, route, goal), route)


def test_a_return_checks_only_the_legs_from_its_start_and_to_its_goal():
    # GIVEN PX4-like fences whose corner graph is built once with the router
    g = fence((INC_POLY, square(150.0)), (EXC_CIRCLE, (0.0, 0.0), 40.0), (EXC_POLY, square(15.0, 0.0, 60.0)))
    router = FenceRouter(g)
    calls = [0]
    keeps = g.horizontal_leg_keeps

    def counted(*a, **kw):
        calls[0] += 1
        return keeps(*a, **kw)
    g.horizontal_leg_keeps = counted  # type: ignore[method-assign]
    # WHEN a return is routed THEN at most 2 legs per corner point (and the straight line) are checked
    assert router.route((-100.0, 0.0), (100.0, 0.0))
    assert calls[0] <= 2 * len(router.corners) + 1, (calls[0], len(router.corners))


def test_the_corner_points_keep_a_wider_margin_when_asked():
    # GIVEN the exclusion square and a 15 m margin (a contingency margin of 10 m plus the route's 5 m)
    g = fence((EXC_POLY, square(20.0, 100.0, 0.0)))
    route = FenceRouter(g, 15.0).route((0.0, 0.0), (200.0, 0.0))
    # THEN the chain keeps 80 % of 15 m from the fence, more than the contingency margin
    assert route and worst_clearance(g, (0.0, 0.0), route, (200.0, 0.0)) >= LEG_CLEARANCE * 15.0 - 1e-6


def test_the_quick_leg_check_agrees_with_the_exact_walk():
    # GIVEN an inclusion, two exclusion polygons, an exclusion circle and GF_MAX_HOR_DIST, and 2000 random legs
    rng = np.random.default_rng(7)
    g = fence((INC_POLY, [(-150.0, -150.0), (-150.0, 150.0), (40.0, 160.0), (150.0, 0.0), (60.0, -150.0)]),
              (EXC_POLY, [(10.0, 10.0), (10.0, 50.0), (60.0, 30.0)]), (EXC_POLY, square(15.0, -60.0, -40.0)),
              (EXC_CIRCLE, (-20.0, 80.0), 25.0), max_hor_dist_m=170.0)
    disagree = []
    for _ in range(2000):
        a, b = tuple(rng.uniform(-180.0, 180.0, 2)), tuple(rng.uniform(-180.0, 180.0, 2))
        m = float(rng.uniform(0.5, 12.0))
        # WHEN both decide whether the leg keeps m THEN they agree (the walk is exact by construction)
        if g.horizontal_leg_keeps(a, b, m) != g._leg_walk(a, b, m, m):
            disagree.append((a, b, m))
    assert not disagree, disagree[:3]
