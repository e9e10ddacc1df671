"""Geofence (pure): the fence plan and PX4's home cylinder as one allowed region; its breach is acted on.

The region (MAVLink fence protocol, with the inclusion group always 0 as MAVSDK and QGC send it): the vehicle must
be inside the *union* of the inclusion polygons and circles (when there are any), outside *every* exclusion
polygon and circle, within GF_MAX_HOR_DIST of home horizontally and no higher than GF_MAX_VER_DIST above home
(each 0 = off). Fences are vertical prisms: their items carry no altitude. The region is closed: a point on an
inclusion edge, or on an exclusion edge, is inside the allowed region.

As PX4's (2026): the failsafe asks ``contains`` every cycle and GF_ACTION acts once the vehicle is outside;
missions and Go-to targets are checked against the region before they are flown (``path_breach``, ``contains``).
Positions are local NE [m] of the estimator's origin (the ``FlatEarth`` given) and h [m] is the height above home, positive up.
Fences across the ±180° meridian are not supported (the flat-earth map is only good within ~10 km anyway).

The contingency geofence (PX4 2026, docs/geofence-contingency.md): with GF_CONT_H_MARGIN > 0 the horizontal part
of that region (polygons, circles, GF_MAX_HOR_DIST; not GF_MAX_VER_DIST) shrunk by the margin. ``contingency_breach``
says whether a position is closer than the margin to it; ``contingency_path`` whether a straight leg keeps the margin
all along (the mission and target checks). A fence plan may carry **contingency geofence areas** instead (items of
fence level 1, param3): they are not part of the emergency geofence; the contingency geofence is then their region
(horizontal, home need not be in it), and GF_CONT_H_MARGIN is kept only from GF_MAX_HOR_DIST.
"""
from __future__ import annotations

import math
from typing import Sequence

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import MissionItem, Plan
from autopilot.navigation import plan as pl

# short names of the plan module's numbers: the return point is accepted but is not part of the region; a
# polygon vertex's param1 is the polygon's vertex count, a circle's its radius [m]
FENCE_RETURN_POINT = pl.NAV_FENCE_RETURN_POINT
POLYGON_INCLUSION, POLYGON_EXCLUSION = pl.FENCE_POLYGON_INCLUSION, pl.FENCE_POLYGON_EXCLUSION
CIRCLE_INCLUSION, CIRCLE_EXCLUSION = pl.FENCE_CIRCLE_INCLUSION, pl.FENCE_CIRCLE_EXCLUSION
GLOBAL_FRAMES = pl.GLOBAL_FRAMES
MISSION_TYPE_FENCE = pl.FENCE
MIN_POLYGON_AREA_M2 = 1.0  # [m²] smaller polygons are refused as zero-area (degE7 rounding is ~1 cm)
ON_EDGE_M = 1e-9  # [m] a point this close to an edge is on it
# [m above home] the height the horizontal-only (contingency) queries evaluate at: so far below any GF_MAX_VER_DIST
# that the ceiling never binds, finite so that the segment walk stays finite
NO_CEILING_H = -1e9

PointNEH = tuple[float, float, float]  # (north [m], east [m], height above home [m, up])
_Edge = tuple[float, float, float, float, float]  # (a_n, a_e, d_n, d_e, 1/|d|²): from a to a + d [m]


# ---------------------------------------------------------------------------------------------------- validation
_Fence = tuple[int, tuple[tuple[int, int], ...], float, int]


def _parse(items: Sequence[MissionItem]) -> tuple[list[_Fence], str]:
    """Fence items → [(command, vertices or centre as degE7 (x, y), radius [m], fence level)], or a reason to
    refuse them. The level is param3 (``plan.fence_level``: 0 emergency geofence, 1 contingency geofence area)."""
    for i, it in enumerate(items):
        if it.frame not in GLOBAL_FRAMES:
            return [], f"fence item {i}: unsupported frame {it.frame}"
        if it.command not in (FENCE_RETURN_POINT, POLYGON_INCLUSION, POLYGON_EXCLUSION, CIRCLE_INCLUSION,
                              CIRCLE_EXCLUSION):
            return [], f"fence item {i}: unsupported command {it.command}"
        if not (math.isfinite(it.x) and math.isfinite(it.y)):
            return [], f"fence item {i}: position is NaN"
        if not math.isfinite(it.param1) and it.command != FENCE_RETURN_POINT:
            return [], f"fence item {i}: {'vertex count' if it.command < 5003 else 'circle radius'} is NaN"
        if abs(it.x) > 900_000_000 or abs(it.y) > 1_800_000_000:
            return [], f"fence item {i}: latitude/longitude out of range"
        if pl.fence_level(it.param3) < 0:
            return [], f"fence item {i}: fence level {it.param3:g} is not 0 or 1"
    fences: list[_Fence] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            if it.param1 < 0.0:
                return [], f"fence item {i}: circle radius {it.param1:g} m is negative"
            if it.param1 > 0.0:  # radius 0: MAVSDK's "no circle" placeholder, accepted and kept, fences nothing
                fences.append((it.command, ((int(it.x), int(it.y)),), float(it.param1), pl.fence_level(it.param3)))
        elif it.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            count = int(it.param1)
            if count != it.param1:
                return [], f"fence item {i}: vertex count {it.param1:g} is not a whole number"
            if count < 3:
                return [], f"fence item {i}: polygon has fewer than 3 vertices ({count})"
            if i + count > len(items):
                return [], f"fence item {i}: polygon of {count} vertices runs past the end of the plan"
            group = items[i:i + count]
            for j, v in enumerate(group):
                if v.command != it.command or v.param1 != it.param1 or \
                        pl.fence_level(v.param3) != pl.fence_level(it.param3):
                    return [], f"fence item {i + j}: not vertex {j} of the polygon at item {i}"
            pts = [(int(v.x), int(v.y)) for v in group]
            pts = [p for k, p in enumerate(pts) if p != pts[k - 1]]  # repeated vertices (and first = last) dropped
            if len(pts) < 3:
                return [], f"fence item {i}: polygon has fewer than 3 distinct vertices"
            fences.append((it.command, tuple(pts), 0.0, pl.fence_level(it.param3)))
            i += count - 1
        i += 1
    return fences, ""


def _orient(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int]) -> int:
    """Sign of the turn a → b → c (exact on integers)."""
    v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (v > 0) - (v < 0)


def _touch(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int], d: tuple[int, int]) -> bool:
    """The closed segments ab and cd share a point (exact on integers)."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    return (o1 * o2 < 0 and o3 * o4 < 0) or any(
        o == 0 and min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])
        for o, p, q, r in ((o1, a, b, c), (o2, a, b, d), (o3, c, d, a), (o4, c, d, b)))


def _polygon_problem(pts: tuple[tuple[int, int], ...]) -> str:
    """Why a polygon (degE7 vertices) cannot be a fence: self-intersecting or zero-area; "" when fine.

    Topology is tested exactly on the integers (the flat-earth map is affine in lat/lon, so it keeps it). Edges
    that cross or touch are tested first, then the area, then neighbours that fold back onto each other."""
    m, folds = len(pts), False
    for i in range(m):
        a, b = pts[i], pts[(i + 1) % m]
        for j in range(i + 1, m):
            c, d = pts[j], pts[(j + 1) % m]
            if j == i + 1 or (i == 0 and j == m - 1):  # neighbours share a vertex: only a fold-back overlaps
                s, p, q = (b, a, d) if j == i + 1 else (a, b, c)
                u, w = (p[0] - s[0], p[1] - s[1]), (q[0] - s[0], q[1] - s[1])
                folds = folds or (u[0] * w[1] - u[1] * w[0] == 0 and u[0] * w[0] + u[1] * w[1] > 0)
            elif _touch(a, b, c, d):
                return "polygon is self-intersecting"
    twice = sum(pts[k - 1][0] * pts[k][1] - pts[k][0] * pts[k - 1][1] for k in range(m))
    lat0, lon0 = pts[0][0] * 1e-7, pts[0][1] * 1e-7
    k_n, k_e = FlatEarth(lat0, lon0).to_ne(lat0 + 1e-7, lon0 + 1e-7)  # [m] per degE7
    if abs(twice) * 0.5 * k_n * k_e < MIN_POLYGON_AREA_M2:
        return f"polygon has zero area (< {MIN_POLYGON_AREA_M2:g} m²)"
    return "polygon is self-intersecting" if folds else ""


def check_fence(items: Sequence[MissionItem]) -> str:
    """Why a fence plan must be refused, "" when it is fine: an unsupported frame or command, a NaN, a polygon of
    fewer than 3 (distinct) vertices, one whose count does not match its items, a self-intersecting or zero-area
    polygon, a circle radius ≤ 0."""
    fences, why = _parse(items)
    for k, (command, pts, _, _) in enumerate(fences):
        if not why and command in (POLYGON_INCLUSION, POLYGON_EXCLUSION) and _polygon_problem(pts):
            why = f"fence {k}: {_polygon_problem(pts)}"
    return why


# ---------------------------------------------------------------------------------------------------- geometry
def _edge_dist2(ed: _Edge, n: float, e: float) -> float:
    """[m²] squared distance from (n, e) to the edge."""
    an, ae, dn, de, il2 = ed
    pn, pe = n - an, e - ae
    t = (pn * dn + pe * de) * il2
    if t <= 0.0:
        return pn * pn + pe * pe
    if t >= 1.0:
        pn, pe = pn - dn, pe - de
        return pn * pn + pe * pe
    cr = pn * de - pe * dn
    return cr * cr * il2


def _seg_seg_dist2(p: _Edge, ed: _Edge) -> float:
    """[m²] squared distance between two segments."""
    pn, pe, un, ue, _ = p
    an, ae, dn, de, _ = ed
    o1 = dn * (pe - ae) - de * (pn - an)
    o2 = dn * (pe + ue - ae) - de * (pn + un - an)
    o3 = un * (ae - pe) - ue * (an - pn)
    o4 = un * (ae + de - pe) - ue * (an + dn - pn)
    if o1 * o2 < 0.0 and o3 * o4 < 0.0:
        return 0.0
    return min(_edge_dist2(ed, pn, pe), _edge_dist2(ed, pn + un, pe + ue), _edge_dist2(p, an, ae),
               _edge_dist2(p, an + dn, ae + de))


def _circle_times(out: list[float], sn: float, se: float, dn: float, de: float, cn: float, ce: float,
                  r: float) -> None:
    """Append the parameters t where s + t·d crosses the circle (centre c, radius r [m])."""
    a = dn * dn + de * de
    if a == 0.0 or r < 0.0:
        return
    qn, qe = sn - cn, se - ce
    b = qn * dn + qe * de
    disc = b * b - a * (qn * qn + qe * qe - r * r)
    if disc >= 0.0:
        root = math.sqrt(disc)
        out += [(-b - root) / a, (-b + root) / a]


class _Polygon:
    """One fence polygon in local NE: vertices, edges (``_Edge``) and bounding box [m]."""

    __slots__ = ("name", "verts", "edges", "n_min", "n_max", "e_min", "e_max")

    def __init__(self, name: str, verts: Sequence[tuple[float, float]]) -> None:
        self.name, self.verts = name, tuple(verts)
        edges = []
        for k, (an, ae) in enumerate(self.verts):
            bn, be = self.verts[(k + 1) % len(self.verts)]
            dn, de = bn - an, be - ae
            edges.append((an, ae, dn, de, 1.0 / (dn * dn + de * de)))
        self.edges: tuple[_Edge, ...] = tuple(edges)
        self.n_min, self.n_max = min(v[0] for v in verts), max(v[0] for v in verts)
        self.e_min, self.e_max = min(v[1] for v in verts), max(v[1] for v in verts)

    def inside(self, n: float, e: float) -> bool:
        """Crossing-number test (either answer for a point on an edge)."""
        if not (self.n_min <= n <= self.n_max and self.e_min <= e <= self.e_max):
            return False
        c = False
        for an, ae, dn, de, _ in self.edges:
            if (ae > e) != (ae + de > e) and n < an + (e - ae) * dn / de:
                c = not c
        return c

    def edge_dist(self, n: float, e: float) -> float:
        """[m] distance to the nearest edge."""
        return math.sqrt(min(_edge_dist2(ed, n, e) for ed in self.edges))

    def sd(self, n: float, e: float) -> float:
        """[m] signed distance to the boundary, positive inside."""
        d = self.edge_dist(n, e)
        return d if self.inside(n, e) else -d

    def clear_of(self, path: _Edge, box: tuple[float, float, float, float], lvl: float) -> bool:
        """No edge comes within ``lvl`` [m] of the segment ``path``; ``box`` is the path's bounding box (n_min,
        n_max, e_min, e_max) grown by ``lvl``, to skip the edges far from it."""
        lo_n, hi_n, lo_e, hi_e = box
        if self.n_min > hi_n or self.n_max < lo_n or self.e_min > hi_e or self.e_max < lo_e:
            return True
        lvl2 = lvl * lvl
        for ed in self.edges:
            an, ae, dn, de, _ = ed
            if (min(an, an + dn) <= hi_n and max(an, an + dn) >= lo_n and min(ae, ae + de) <= hi_e
                    and max(ae, ae + de) >= lo_e and _seg_seg_dist2(path, ed) < lvl2):
                return False
        return True

    def box_dist(self, n: float, e: float) -> float:
        """[m] distance to the bounding box (a lower bound of the distance to the polygon; 0 within it)."""
        return math.hypot(max(self.n_min - n, 0.0, n - self.n_max), max(self.e_min - e, 0.0, e - self.e_max))


# ---------------------------------------------------------------------------------------------------- the fence
class Geofence:
    """The allowed region of a fence plan and the home cylinder (see the module docstring for the semantics).

    ``plan``: a fence Plan (mission_type 1) of items 5000-5004 in any of the GLOBAL(_INT) / GLOBAL_RELATIVE_ALT(_INT)
    frames; ``origin``: the flat-earth map of the local frame; ``home_ne`` [m] home in that frame and ``home_alt_m``
    [m AMSL]; ``max_hor_dist_m`` / ``max_ver_dist_m`` [m]: GF_MAX_HOR_DIST / GF_MAX_VER_DIST (≤ 0 = off). Raises
    ValueError with ``check_fence``'s reason for a plan the vehicle must refuse. ``cont_margin_m`` [m]:
    GF_CONT_H_MARGIN, the contingency geofence's horizontal margin (≤ 0 = none; a plan with contingency geofence
    areas has a contingency geofence without it). Names in reasons are "inclusion polygon k", "exclusion circle
    k", … ("contingency inclusion polygon k" for an area): k counts the fences of that kind and level from 0 in
    plan order."""

    def __init__(self, plan: Plan, origin: FlatEarth, home_ne: tuple[float, float] = (0.0, 0.0),
                 home_alt_m: float = 0.0, max_hor_dist_m: float = 0.0, max_ver_dist_m: float = 0.0,
                 cont_margin_m: float = 0.0) -> None:
        if plan.mission_type != MISSION_TYPE_FENCE:
            raise ValueError(f"not a fence plan (mission_type {plan.mission_type})")
        if not all(math.isfinite(v) for v in (*home_ne, home_alt_m, max_hor_dist_m, max_ver_dist_m,
                                              cont_margin_m)):
            raise ValueError("home, GF_MAX_*_DIST and GF_CONT_H_MARGIN must be finite")
        why = check_fence(plan.items)
        if why:
            raise ValueError(why)
        parsed = _parse(plan.items)[0]
        self._setup([f for f in parsed if f[3] == pl.FENCE_LEVEL_EMERGENCY], origin, home_ne, home_alt_m,
                    max_hor_dist_m, max_ver_dist_m, cont_margin_m, "")
        # the contingency geofence areas (fence level 1): a fence of their own, horizontal only, which replaces the
        # margin for the plan's shapes (GF_MAX_HOR_DIST keeps its margin); None when the plan has none
        areas = [f for f in parsed if f[3] == pl.FENCE_LEVEL_CONTINGENCY]
        if areas:
            a = Geofence.__new__(Geofence)
            a._setup(areas, origin, home_ne, home_alt_m, 0.0, 0.0, 0.0, "contingency ")
            self.cont_areas = a
            self.contingency_enabled = True

    def _setup(self, fences: Sequence[_Fence], origin: FlatEarth, home_ne: tuple[float, float], home_alt_m: float,
               max_hor_dist_m: float, max_ver_dist_m: float, cont_margin_m: float, prefix: str) -> None:
        """Every attribute of a fence of these shapes (no contingency areas), names prefixed with ``prefix``."""
        self.home_ne, self.home_alt_m = (float(home_ne[0]), float(home_ne[1])), float(home_alt_m)
        self.max_hor_dist_m = max(float(max_hor_dist_m), 0.0)
        self.max_ver_dist_m = max(float(max_ver_dist_m), 0.0)
        self._hor_name = f"GF_MAX_HOR_DIST {self.max_hor_dist_m:g} m"
        self._ver_name = f"GF_MAX_VER_DIST {self.max_ver_dist_m:g} m"
        self._load(fences, origin, prefix)
        self.cont_margin_m = max(float(cont_margin_m), 0.0)
        self.cont_areas: Geofence | None = None
        # a margin needs something horizontal to keep it from: a polygon, a circle or GF_MAX_HOR_DIST
        self.contingency_enabled = self.cont_margin_m > 0.0 and bool(
            self._n_incl or self._excl_polys or self._excl_circles or self.max_hor_dist_m > 0.0)

    def _load(self, fences: Sequence[_Fence], origin: FlatEarth, prefix: str) -> None:
        """The shapes of ``fences`` in the local frame, named "<prefix>inclusion polygon k" etc."""
        kinds = (POLYGON_INCLUSION, POLYGON_EXCLUSION, CIRCLE_INCLUSION, CIRCLE_EXCLUSION)
        found: dict[int, list] = {c: [] for c in kinds}
        for command, pts, radius, _ in fences:
            ne = [origin.to_ne(x * 1e-7, y * 1e-7) for x, y in pts]
            name = (f"{prefix}{'inclusion' if command in (POLYGON_INCLUSION, CIRCLE_INCLUSION) else 'exclusion'} "
                    f"{'polygon' if command < CIRCLE_INCLUSION else 'circle'} {len(found[command])}")
            found[command].append(_Polygon(name, ne) if command < CIRCLE_INCLUSION else (name, *ne[0], radius))
        self._incl_polys, self._excl_polys = tuple(found[POLYGON_INCLUSION]), tuple(found[POLYGON_EXCLUSION])
        self._incl_circles, self._excl_circles = tuple(found[CIRCLE_INCLUSION]), tuple(found[CIRCLE_EXCLUSION])
        self._n_incl = len(self._incl_polys) + len(self._incl_circles)
        # [m] the parsed geometry in plan order: polygon vertices (n, e), circles (n, e, radius)
        self.inclusion_polygons_ne = tuple(p.verts for p in self._incl_polys)
        self.exclusion_polygons_ne = tuple(p.verts for p in self._excl_polys)
        self.inclusion_circles_ne = tuple(c[1:] for c in self._incl_circles)
        self.exclusion_circles_ne = tuple(c[1:] for c in self._excl_circles)
        self.enabled = bool(self._n_incl or self._excl_polys or self._excl_circles or self.max_hor_dist_m > 0.0
                            or self.max_ver_dist_m > 0.0)

    @property
    def cont_plan_margin_m(self) -> float:
        """[m] the margin kept from the plan's polygons and circles: GF_CONT_H_MARGIN, 0 when contingency geofence
        areas replace it (PX4's getContGeofencePlanMargin)."""
        return 0.0 if self.cont_areas is not None else self.cont_margin_m

    def height_above_home(self, alt_amsl_m: float) -> float:
        """[m] the h this fence takes, of an altitude AMSL [m] (a global goto's)."""
        return alt_amsl_m - self.home_alt_m

    # -------------------------------------------------------------------------------- queries
    def contains(self, n: float, e: float, h: float) -> tuple[bool, str]:
        """Whether (n, e) [m, local NE] at h [m above home] is allowed, and else which fence it violates
        ("beyond GF_MAX_HOR_DIST 20 m", "above GF_MAX_VER_DIST 10 m", "outside inclusion polygon 1" (the
        nearest inclusion fence when there are several), "inside exclusion circle 0"). Boundaries are allowed."""
        if not self.enabled:
            return True, ""
        r = self.max_hor_dist_m
        if r > 0.0 and (n - self.home_ne[0]) ** 2 + (e - self.home_ne[1]) ** 2 > r * r:
            return False, "beyond " + self._hor_name
        if self.max_ver_dist_m > 0.0 and h > self.max_ver_dist_m:
            return False, "above " + self._ver_name
        if self._n_incl:
            ok = (any(p.inside(n, e) for p in self._incl_polys)
                  or any((n - cn) ** 2 + (e - ce) ** 2 <= cr * cr for _, cn, ce, cr in self._incl_circles)
                  or any(p.edge_dist(n, e) <= ON_EDGE_M for p in self._incl_polys))
            if not ok:
                return False, "outside " + self._nearest_inclusion(n, e)[1]
        for p in self._excl_polys:
            if p.inside(n, e) and p.edge_dist(n, e) > ON_EDGE_M:
                return False, "inside " + p.name
        for name, cn, ce, cr in self._excl_circles:
            if (n - cn) ** 2 + (e - ce) ** 2 < cr * cr:
                return False, "inside " + name
        return True, ""

    def home_inside(self) -> tuple[bool, str]:
        """Whether home (at h = 0) is in the allowed region: arming is refused outside an inclusion fence or inside
        an exclusion fence. The reason reads "home outside inclusion polygon 0"."""
        ok, why = self.contains(self.home_ne[0], self.home_ne[1], 0.0)
        return ok, ("home " + why if why else "")

    def distance_to_boundary(self, n: float, e: float, h: float) -> float:
        """[m] signed distance to the nearest boundary of the allowed region, positive inside (inf: no fence).

        Exact for one inclusion fence and for the exclusions, cylinder and ceiling; where inclusion fences overlap
        it under-estimates the distance inside (conservative)."""
        return self._evaluate(n, e, h)[0]

    def _nearest_inclusion(self, n: float, e: float) -> tuple[float, str]:
        """[m] the largest signed distance over the inclusion fences (the union's), and that fence's name."""
        best, name = -math.inf, ""
        for p in self._incl_polys:
            s = p.sd(n, e)
            if s > best:
                best, name = s, p.name
        for cname, cn, ce, cr in self._incl_circles:
            s = cr - math.hypot(n - cn, e - ce)
            if s > best:
                best, name = s, cname
        return best, name

    def _evaluate(self, n: float, e: float, h: float) -> tuple[float, str]:
        """[m] signed distance to the boundary (positive inside) and the name of the nearest constraint."""
        best, name = math.inf, ""
        if self.max_hor_dist_m > 0.0:
            best, name = self.max_hor_dist_m - math.hypot(n - self.home_ne[0], e - self.home_ne[1]), self._hor_name
        if self.max_ver_dist_m > 0.0 and self.max_ver_dist_m - h < best:
            best, name = self.max_ver_dist_m - h, self._ver_name
        if self._n_incl:
            s, sname = self._nearest_inclusion(n, e)
            if s < best:
                best, name = s, sname
        for p in self._excl_polys:
            if p.box_dist(n, e) < best:
                s = -p.sd(n, e)
                if s < best:
                    best, name = s, p.name
        for cname, cn, ce, cr in self._excl_circles:
            s = math.hypot(n - cn, e - ce) - cr
            if s < best:
                best, name = s, cname
        return best, name

    # -------------------------------------------------------------------------------- contingency geofence
    def horizontal_clearance(self, n: float, e: float) -> tuple[float, str]:
        """[m] signed horizontal distance from (n, e) [m, local NE] to the nearest polygon, circle or
        GF_MAX_HOR_DIST boundary (positive inside; inf: none), and that constraint's name. GF_MAX_VER_DIST is left
        out: the contingency geofence is horizontal only."""
        return self._evaluate(n, e, NO_CEILING_H)

    def contingency_breach(self, n: float, e: float) -> str:
        """Why (n, e) [m, local NE] is outside the contingency geofence ("within GF_CONT_H_MARGIN 40 m of
        inclusion polygon 0"), "" when it keeps the margin or there is no contingency geofence. On the margin's
        line counts as within it, so that a margin as wide as GF_MAX_HOR_DIST leaves no room (as PX4's). With
        contingency geofence areas: outside them ("outside contingency inclusion polygon 0"), or within the margin
        of GF_MAX_HOR_DIST."""
        if not self.contingency_enabled:
            return ""
        if self.cont_areas is not None:
            ok, why = self.cont_areas.contains(n, e, NO_CEILING_H)
            if not ok:
                return why
            m = self.cont_margin_m
            if m > 0.0 and self.max_hor_dist_m > 0.0 and \
                    self.max_hor_dist_m - math.hypot(n - self.home_ne[0], e - self.home_ne[1]) <= m:
                return f"within GF_CONT_H_MARGIN {m:g} m of {self._hor_name}"
            return ""
        sd, name = self.horizontal_clearance(n, e)
        if sd > self.cont_margin_m:
            return ""
        return f"within GF_CONT_H_MARGIN {self.cont_margin_m:g} m of {name}"

    def contingency_path(self, start_ne: tuple[float, float], end_ne: tuple[float, float]) -> str:
        """Why the straight horizontal leg start → end [m, local NE] comes within the margin somewhere (the
        ``contingency_breach`` reason at the first such point), "" when it keeps the margin all the way (or there
        is no contingency geofence). Exact: the leg is walked over the parameters where a constraint crosses the
        margin (``_walk``)."""
        if not self.contingency_enabled:
            return ""
        why = self.contingency_breach(*start_ne)
        if why:
            return why
        if self.cont_areas is not None:  # the areas walked exactly; the home-distance disk is convex: its ends decide
            why = self.cont_areas.path_breach((*start_ne, NO_CEILING_H), (*end_ne, NO_CEILING_H))
            return why or self.contingency_breach(*end_ne)
        m = self.cont_margin_m
        a, b = (start_ne[0], start_ne[1], NO_CEILING_H), (end_ne[0], end_ne[1], NO_CEILING_H)
        bad = self._walk(a, b, m, m)[1]
        if bad is None:
            return ""
        n, e = a[0] + bad * (b[0] - a[0]), a[1] + bad * (b[1] - a[1])
        return self.contingency_breach(n, e) or f"within GF_CONT_H_MARGIN {m:g} m"

    def horizontal_leg_keeps(self, a_ne: tuple[float, float], b_ne: tuple[float, float], clearance_m: float,
                             floor_m: float | None = None) -> bool:
        """Whether the straight horizontal leg a → b [m, NE] keeps at least ``clearance_m`` [m] from every
        horizontal boundary all along. With ``floor_m`` (≤ ``clearance_m``, negative outside the fence) the leg
        may start lower: it keeps ``floor_m`` until it first reaches ``clearance_m``, then ``clearance_m``.
        Exact: a positive clearance without a floor by the distances from the leg to every edge and circle
        (``_leg_clear``), otherwise walked over the parameters where a constraint crosses a level (``_walk``)."""
        floor = clearance_m if floor_m is None else min(floor_m, clearance_m)
        if floor == clearance_m and clearance_m > 0.0:
            return self._leg_clear(a_ne, b_ne, clearance_m)
        return self._leg_walk(a_ne, b_ne, clearance_m, floor)

    def _leg_walk(self, a_ne: tuple[float, float], b_ne: tuple[float, float], clearance_m: float,
                  floor_m: float) -> bool:
        a, b = (a_ne[0], a_ne[1], NO_CEILING_H), (b_ne[0], b_ne[1], NO_CEILING_H)
        if not self._evaluate(*a)[0] >= floor_m:
            return False
        return self._walk(a, b, clearance_m, floor_m)[1] is None

    def _leg_clear(self, a_ne: tuple[float, float], b_ne: tuple[float, float], m: float) -> bool:
        """The leg keeps ``m`` > 0 [m]: a does, and no boundary comes within ``m`` of the leg (every polygon edge
        is ``m`` from it; it stays ``m`` inside or outside every circle), so no constraint changes side along it.
        Conservative only where inclusion fences overlap (an edge inside another inclusion counts)."""
        an, ae = a_ne
        dn, de = b_ne[0] - an, b_ne[1] - ae
        if not self._evaluate(an, ae, NO_CEILING_H)[0] >= m:
            return False
        l2 = dn * dn + de * de
        if l2 == 0.0:
            return True
        path: _Edge = (an, ae, dn, de, 1.0 / l2)
        box = (min(an, an + dn) - m, max(an, an + dn) + m, min(ae, ae + de) - m, max(ae, ae + de) + m)
        for p in self._incl_polys + self._excl_polys:
            if not p.clear_of(path, box, m):
                return False
        circles = [(cn, ce, cr) for _, cn, ce, cr in self._incl_circles + self._excl_circles]
        if self.max_hor_dist_m > 0.0:
            circles.append((self.home_ne[0], self.home_ne[1], self.max_hor_dist_m))
        for cn, ce, cr in circles:
            near = math.sqrt(_edge_dist2(path, cn, ce))
            far = max(math.hypot(an - cn, ae - ce), math.hypot(an + dn - cn, ae + de - ce))
            if not (near >= cr + m or far <= cr - m):
                return False
        return True

    # -------------------------------------------------------------------------------- plans and targets
    def path_breach(self, start_ne_h: PointNEH, end_ne_h: PointNEH) -> str:
        """Why the straight segment start → end (n, e [m], h [m above home]) leaves the allowed region somewhere
        (the ``contains`` reason at the first such point), "" when all of it is inside (PX4's mission feasibility
        check of a leg, which rejects a leg across an exclusion whose two waypoints are allowed)."""
        if not self.enabled:
            return ""
        ok, why = self.contains(*start_ne_h)
        if not ok:
            return why
        bad = self._walk(start_ne_h, end_ne_h, 0.0, 0.0)[1]
        if bad is None:
            return ""
        (sn, se, sh), (en, ee, eh) = start_ne_h, end_ne_h
        return self.contains(sn + bad * (en - sn), se + bad * (ee - se), sh + bad * (eh - sh))[1] or "leaves the fence"

    def _walk(self, start: PointNEH, end: PointNEH, margin: float, floor: float) -> tuple[float, float | None]:
        """Walk start → end over the parameters where some constraint crosses ``margin`` or ``floor`` [m]: the
        signed distance is ≥ ``floor`` until it first reaches ``margin``, then ≥ ``margin``. Returns the last good
        parameter and a parameter of the first violating stretch (None: the whole segment is good)."""
        sn, se, sh = start
        dn, de, dh = end[0] - sn, end[1] - se, end[2] - sh
        a = dn * dn + de * de
        ts: list[float] = []
        for lvl in {margin, floor}:
            for p in self._incl_polys + self._excl_polys:
                for an, ae, edn, ede, il2 in p.edges:
                    length = 1.0 / math.sqrt(il2)
                    cross0, rate = (sn - an) * ede - (se - ae) * edn, dn * ede - de * edn
                    if rate != 0.0:
                        ts += [(lvl * length - cross0) / rate, (-lvl * length - cross0) / rate]
                    if a > 0.0:
                        ts.append(((an - sn) * dn + (ae - se) * de) / a)
                    _circle_times(ts, sn, se, dn, de, an, ae, lvl)
            for _, cn, ce, cr in self._incl_circles:
                _circle_times(ts, sn, se, dn, de, cn, ce, cr - lvl)
            for _, cn, ce, cr in self._excl_circles:
                _circle_times(ts, sn, se, dn, de, cn, ce, cr + lvl)
            if self.max_hor_dist_m > 0.0:
                _circle_times(ts, sn, se, dn, de, self.home_ne[0], self.home_ne[1], self.max_hor_dist_m - lvl)
            if self.max_ver_dist_m > 0.0 and dh != 0.0:
                ts.append((self.max_ver_dist_m - lvl - sh) / dh)
        prev, full = 0.0, self._evaluate(sn, se, sh)[0] >= margin
        for t in sorted(t for t in ts if 0.0 < t < 1.0) + [1.0]:
            if t - prev <= 1e-12:
                continue
            mid = 0.5 * (prev + t)
            s = self._evaluate(sn + mid * dn, se + mid * de, sh + mid * dh)[0]
            if s < (margin if full else floor):
                return prev, mid
            full = full or s >= margin
            prev = t
        return 1.0, None
