"""Geofence (pure): the allowed region of a fence plan and the home cylinder (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import MissionItem, Plan
from autopilot.navigation.geofence import Geofence, check_fence

HOME_LAT, HOME_LON = 47.397742, 8.545594  # PX4's default SITL home
ORIGIN = FlatEarth(HOME_LAT, HOME_LON)
INC_POLY, EXC_POLY, INC_CIRCLE, EXC_CIRCLE = 5001, 5002, 5003, 5004


def item(seq: int, command: int, ne: tuple[float, float], param1: float, frame: int = 5) -> MissionItem:
    """One fence item the way MAVSDK encodes it: lat/lon in degE7, autocontinue 0, current 1 on the first."""
    lat, lon = ORIGIN.to_geodetic(*ne)
    return MissionItem(seq, frame, command, int(seq == 0), 0, float(param1), 0.0, 0.0, 0.0,
                       round(lat * 1e7), round(lon * 1e7), 0.0, 1)


def items(*fences: tuple, frame: int = 5) -> tuple[MissionItem, ...]:
    """Fences as (command, [(n, e), …]) polygons or (command, (n, e), radius) circles → consecutive items."""
    out: list[MissionItem] = []
    for f in fences:
        if f[0] in (INC_POLY, EXC_POLY):
            out += [item(len(out) + k, f[0], v, len(f[1]), frame) for k, v in enumerate(f[1])]
        else:
            out.append(item(len(out), f[0], f[1], f[2], frame))
    return tuple(out)


def fence(*fences: tuple, **kw) -> Geofence:
    return Geofence(Plan(1, items(*fences)), ORIGIN, **kw)


def square(half: float, cn: float = 0.0, ce: float = 0.0) -> list[tuple[float, float]]:
    return [(cn - half, ce - half), (cn - half, ce + half), (cn + half, ce + half), (cn + half, ce - half)]


L_SHAPE = [(0.0, 0.0), (0.0, 40.0), (20.0, 40.0), (20.0, 20.0), (40.0, 20.0), (40.0, 0.0)]  # notch at n, e > 20


# ---------------------------------------------------------------------------------------------------- parsing
def test_an_empty_plan_without_distances_is_no_fence():
    # GIVEN no fence items and GF_MAX_HOR_DIST = GF_MAX_VER_DIST = 0 (PX4's defaults)
    g = Geofence(Plan(1), ORIGIN)
    # THEN there is no fence and every query lets everything through
    assert not g.enabled
    assert g.contains(1e4, -1e4, 500.0) == (True, "")
    assert g.distance_to_boundary(0.0, 0.0, 0.0) == math.inf
    assert g.path_breach((0.0, 0.0, 5.0), (1e4, 0.0, 5.0)) == ""
    assert g.home_inside() == (True, "")


def test_a_mavsdk_encoded_square_parses_into_a_40_m_square_to_within_a_centimetre():
    # GIVEN a 4-vertex inclusion polygon at ±20 m around the PX4 default home, encoded as MAVSDK does
    corners = [(-20.0, -20.0), (-20.0, 20.0), (20.0, 20.0), (20.0, -20.0)]
    plan = Plan(1, items((INC_POLY, corners)))
    assert [(i.frame, i.command, i.param1, i.autocontinue, i.current) for i in plan.items] == \
        [(5, 5001, 4.0, 0, 1)] + [(5, 5001, 4.0, 0, 0)] * 3
    assert all(isinstance(i.x, int) and isinstance(i.y, int) for i in plan.items)
    # WHEN it is parsed around home
    g = Geofence(plan, FlatEarth(HOME_LAT, HOME_LON))
    # THEN it is the 40 m square in local NE
    (poly,) = g.inclusion_polygons_ne
    assert g.enabled and len(poly) == 4
    for (n, e), (n0, e0) in zip(poly, corners):
        assert abs(n - n0) < 0.01 and abs(e - e0) < 0.01


@pytest.mark.parametrize("frame", [0, 3, 5, 6])
def test_every_global_frame_is_accepted(frame):
    g = Geofence(Plan(1, items((INC_POLY, square(20.0)), (EXC_CIRCLE, (0.0, 0.0), 3.0), frame=frame)), ORIGIN)
    assert g.contains(10.0, 0.0, 0.0) == (True, "")


@pytest.mark.parametrize("plan,reason", [
    (items((INC_POLY, [(0.0, 0.0), (0.0, 20.0), (20.0, 0.0), (20.0, 20.0)])), "self-intersecting"),  # bow tie
    (items((INC_POLY, [(0.0, 0.0), (0.0, 20.0), (0.0, 10.0), (10.0, 10.0)])), "self-intersecting"),  # folds back
    (items((EXC_POLY, [(0.0, 0.0), (0.0, 20.0)])), "fewer than 3 vertices"),
    (items((INC_POLY, [(0.0, 0.0), (0.0, 20.0), (0.0, 40.0)])), "zero area"),  # collinear
    (items((INC_POLY, [(0.0, 0.0), (0.0, 20.0), (0.05, 10.0)])), "zero area"),  # a 0.5 m² sliver
    (items((INC_POLY, [(0.0, 0.0), (0.0, 20.0), (0.0, 20.0)])), "fewer than 3 distinct"),
    (items((INC_POLY, square(10.0)))[:3], "runs past the end"),
    (items((INC_CIRCLE, (0.0, 0.0), math.nan)), "radius is NaN"),
    (items((INC_CIRCLE, (0.0, 0.0), -1.0)), "radius -1 m is negative"),
    ((item(0, INC_POLY, (0.0, 0.0), math.nan),), "vertex count is NaN"),
    (items((INC_POLY, square(10.0)))[:2] + items((EXC_POLY, square(10.0)))[2:], "not vertex 2"),
    (items((INC_POLY, square(10.0)), frame=1), "unsupported frame 1"),
    ((item(0, 16, (0.0, 0.0), 0.0),), "unsupported command 16"),
])
def test_fences_the_vehicle_must_refuse_are_named(plan, reason):
    # WHEN a bad fence plan is checked THEN the reason says what is wrong, and the constructor refuses it
    assert reason in check_fence(plan)
    with pytest.raises(ValueError, match=reason.split()[0]):
        Geofence(Plan(1, plan), ORIGIN)


def test_mavsdks_zero_radius_placeholder_circle_is_kept_out_of_the_fence():
    # GIVEN MAVSDK's geofence example: a polygon plus an inclusion circle of radius 0 at latitude/longitude 0, 0
    # ("if you don't want to set the circular geofence, send it like this")
    placeholder = MissionItem(4, 5, INC_CIRCLE, 0, 0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0, 1)
    plan = items((INC_POLY, square(20.0))) + (placeholder,)
    # WHEN checked and built THEN it is accepted and fences exactly what the polygon alone fences
    assert check_fence(plan) == ""
    g, alone = Geofence(Plan(1, plan), ORIGIN), fence((INC_POLY, square(20.0)))
    assert g.inclusion_circles_ne == ()
    for n, e in [(0.0, 0.0), (19.0, 0.0), (25.0, 0.0), (0.0, -30.0)]:
        assert g.contains(n, e, 0.0) == alone.contains(n, e, 0.0)
    # AND a plan of the placeholder alone fences nothing (as no fence)
    assert not Geofence(Plan(1, (placeholder._replace(seq=0),)), ORIGIN).enabled


def test_a_good_fence_passes_the_check_and_a_mission_plan_is_not_a_fence():
    assert check_fence(items((INC_POLY, L_SHAPE), (EXC_CIRCLE, (5.0, 5.0), 2.0))) == ""
    with pytest.raises(ValueError, match="not a fence plan"):
        Geofence(Plan(0), ORIGIN)


# ---------------------------------------------------------------------------------------------------- contains
def test_a_square_inclusion_fence():
    # GIVEN a 40 m square
    g = fence((INC_POLY, square(20.0)))
    # THEN inside is allowed, outside names the polygon, and the signed distance is positive inside
    assert g.contains(0.0, 0.0, 100.0) == (True, "")
    assert g.contains(25.0, 0.0, 0.0) == (False, "outside inclusion polygon 0")
    assert g.distance_to_boundary(0.0, 0.0, 0.0) == pytest.approx(20.0, abs=0.01)
    assert g.distance_to_boundary(15.0, 3.0, 0.0) == pytest.approx(5.0, abs=0.01)
    assert g.distance_to_boundary(25.0, 0.0, 0.0) == pytest.approx(-5.0, abs=0.01)
    assert g.distance_to_boundary(23.0, 24.0, 0.0) == pytest.approx(5.0 * -1.0, abs=0.01)  # nearest the corner


def edge_points(poly: tuple[tuple[float, float], ...]) -> list[tuple[float, float]]:
    """Every vertex of a parsed polygon and the midpoint of every edge."""
    return list(poly) + [(0.5 * (n + poly[k - 1][0]), 0.5 * (e + poly[k - 1][1])) for k, (n, e) in enumerate(poly)]


def test_points_on_edges_and_vertices_are_inside_inclusions_and_outside_exclusions():
    # GIVEN an inclusion square, and separately an exclusion square
    inc = fence((INC_POLY, square(20.0)))
    exc = fence((EXC_POLY, square(5.0, 40.0, 40.0)))
    # THEN every vertex and edge point of either is allowed, at distance 0 from the boundary
    for g, poly in ((inc, inc.inclusion_polygons_ne[0]), (exc, exc.exclusion_polygons_ne[0])):
        for pt in edge_points(poly):
            assert g.contains(*pt, 0.0) == (True, "")
            assert abs(g.distance_to_boundary(*pt, 0.0)) < 1e-9
    # and just across them it is not
    assert inc.contains(20.01, 0.0, 0.0) == (False, "outside inclusion polygon 0")
    assert exc.contains(35.01, 40.0, 0.0) == (False, "inside exclusion polygon 0")
    assert exc.contains(40.0, 40.0, 0.0) == (False, "inside exclusion polygon 0")


def test_a_concave_l_shaped_fence_excludes_its_notch():
    g = fence((INC_POLY, L_SHAPE))
    assert g.contains(10.0, 30.0, 0.0) == (True, "")  # east arm
    assert g.contains(30.0, 10.0, 0.0) == (True, "")  # north arm
    assert g.contains(30.0, 30.0, 0.0) == (False, "outside inclusion polygon 0")  # the notch
    assert g.distance_to_boundary(30.0, 30.0, 0.0) == pytest.approx(-10.0, abs=0.02)
    assert g.distance_to_boundary(25.0, 21.0, 0.0) == pytest.approx(-1.0, abs=0.02)


def test_an_exclusion_polygon_makes_a_hole():
    # GIVEN a 40 m square with a 10 m square hole in its middle
    g = fence((INC_POLY, square(20.0)), (EXC_POLY, square(5.0)))
    assert g.contains(0.0, 0.0, 0.0) == (False, "inside exclusion polygon 0")
    assert g.contains(10.0, 0.0, 0.0) == (True, "")
    assert g.distance_to_boundary(1.0, 0.0, 0.0) == pytest.approx(-4.0, abs=0.02)
    assert g.distance_to_boundary(8.0, 0.0, 0.0) == pytest.approx(3.0, abs=0.02)  # nearer the hole than the rim
    assert g.distance_to_boundary(17.0, 0.0, 0.0) == pytest.approx(3.0, abs=0.02)


def test_circles_and_the_union_of_inclusions():
    # GIVEN two inclusion fences (a square and a circle east of it) and an exclusion circle in the square
    g = fence((INC_POLY, square(10.0)), (INC_CIRCLE, (0.0, 50.0), 10.0), (EXC_CIRCLE, (5.0, 0.0), 2.0))
    assert g.contains(0.0, 0.0, 0.0) == (True, "")  # in the square
    assert g.contains(0.0, 55.0, 0.0) == (True, "")  # in the circle: the union counts
    assert g.contains(5.0, 1.0, 0.0) == (False, "inside exclusion circle 0")
    assert g.contains(0.0, 18.0, 0.0) == (False, "outside inclusion polygon 0")  # nearer the square
    assert g.contains(0.0, 38.0, 0.0) == (False, "outside inclusion circle 0")  # nearer the circle
    assert g.contains(5.0, 2.0, 0.0) == (True, "")  # on the exclusion circle
    assert g.distance_to_boundary(0.0, 55.0, 0.0) == pytest.approx(5.0, abs=0.02)
    assert g.inclusion_circles_ne[0][2] == 10.0 and g.exclusion_circles_ne[0][2] == 2.0


def test_the_cylinder_around_home():
    # GIVEN no fence items, GF_MAX_HOR_DIST 20 m, GF_MAX_VER_DIST 10 m and home 5 m north of the origin
    g = Geofence(Plan(1), ORIGIN, home_ne=(5.0, 0.0), home_alt_m=488.0, max_hor_dist_m=20.0, max_ver_dist_m=10.0)
    assert g.enabled
    assert g.contains(24.0, 0.0, 9.0) == (True, "")
    assert g.contains(26.0, 0.0, 9.0) == (False, "beyond GF_MAX_HOR_DIST 20 m")
    assert g.contains(0.0, 0.0, 10.5) == (False, "above GF_MAX_VER_DIST 10 m")
    assert g.contains(5.0, 0.0, 10.0) == (True, "")  # on the ceiling
    assert g.distance_to_boundary(5.0, 0.0, 4.0) == pytest.approx(6.0)
    assert g.distance_to_boundary(20.0, 0.0, 0.0) == pytest.approx(5.0)
    assert g.height_above_home(498.0) == pytest.approx(10.0)
    only_ver = Geofence(Plan(1), ORIGIN, max_ver_dist_m=10.0)
    assert only_ver.contains(1e4, 0.0, 9.0) == (True, "")


def test_arming_is_refused_with_home_outside_an_inclusion_or_inside_an_exclusion():
    assert fence((INC_POLY, square(20.0))).home_inside() == (True, "")
    assert fence((INC_POLY, square(20.0, 100.0, 0.0))).home_inside() == (False, "home outside inclusion polygon 0")
    assert fence((EXC_CIRCLE, (1.0, 1.0), 5.0)).home_inside() == (False, "home inside exclusion circle 0")


# ---------------------------------------------------------------------------------------------------- clipping
def test_a_position_that_is_not_finite_is_never_let_through():
    g = fence((INC_POLY, square(20.0)))
    assert not g.contains(math.nan, 0.0, 5.0)[0]
    with pytest.raises(ValueError, match="finite"):
        fence((INC_POLY, square(20.0)), max_hor_dist_m=math.nan)


# ---------------------------------------------------------------------------------------------------- properties
MIXED = ((INC_POLY, L_SHAPE), (INC_CIRCLE, (45.0, 45.0), 12.0), (EXC_POLY, square(3.0, 10.0, 10.0)),
         (EXC_CIRCLE, (30.0, 8.0), 4.0))


@pytest.mark.parametrize("fences", [MIXED[:1] + MIXED[2:], MIXED], ids=["one inclusion", "two inclusions"])
def test_contains_and_the_distance_agree_on_random_cases(fences, rng):
    # GIVEN a concave inclusion with a hole and an exclusion circle (and, second, a second inclusion), a cylinder
    g = fence(*fences, home_ne=(10.0, 10.0), max_hor_dist_m=55.0, max_ver_dist_m=30.0)
    for _ in range(300):
        p = (*rng.uniform(-10.0, 60.0, 2), rng.uniform(0.0, 35.0))
        # THEN contains agrees with the sign of the distance
        assert g.contains(*p)[0] == (g.distance_to_boundary(*p) >= 0.0)
