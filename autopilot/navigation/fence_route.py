"""A return route around the geofence (pure): PX4's (2026) RTL_DIRECT geofence avoidance, a visibility graph
searched with Dijkstra.

When the straight horizontal line from where the return starts to its destination leaves the allowed region
(crosses an exclusion polygon or circle, or leaves the inclusion), the return flies a chain of straight legs
instead, through corner points that keep the margin (``ROUTE_MARGIN_M``, or the contingency margin plus it) from
the fence: each corner of a polygon moved off both of its edges along the bisector of its angle, to the side away
from the forbidden region (outward at a convex corner of an exclusion or a reflex corner of an inclusion, inward
otherwise), and each exclusion circle replaced by the 16 corners of a polygon circumscribed about the circle grown
by the margin. Two points are joined when the leg between them keeps ``LEG_CLEARANCE`` × the margin from every
boundary; at its ends a leg needs no more than the end's own clearance, and a return that begins outside the fence
(a breach's) may start at its own depth, but once the leg has reached the clearance it keeps it (so it leaves the
fence the short way, never across it). The shortest chain wins. Fences are vertical prisms, so the route is
planned in the horizontal plane only (the return altitude does not change it).

Positions are local NE [m] of the estimator's origin. PX4 reads the fence geometry for this whatever GF_ACTION is
(its acceptance case sets GF_ACTION warning), and so does this. Cost: the corner-to-corner legs (up to V²/2 for V
corner points) are checked once, when the fence is built (``FenceRouter``); a return checks only the 2·V legs
from its start and to its destination (PX4's acceptance fence, two quadrilaterals and a circle, 24 points: see
``tests/unit/autopilot/test_fence_route.py``). Above ``MAX_CORNERS`` corner points the fence is not routed round
(the return flies straight and says so). docs/mavlink.md §10.
"""
from __future__ import annotations

import heapq
import math
from typing import Sequence

from autopilot.navigation.geofence import Geofence

ROUTE_MARGIN_M = 5.0  # [m] the route's corner points are this far from the fence
LEG_CLEARANCE = 0.8  # a leg keeps this fraction of the margin (slack for the corners' exact placement)
CIRCLE_CORNERS = 16  # corners of the polygon that stands in for an exclusion circle
MAX_CORNER_PUSH = 3.0  # a sharp corner's point is at most this many margins from the vertex
EPS_M = 1e-3  # [m] slack under an end point's own clearance
MAX_CORNERS = 64  # above this many usable corner points the fence is not routed round (the graph: ~0.2 s to build)

NE = tuple[float, float]


def _signed_area2(verts: Sequence[NE]) -> float:
    """Twice the polygon's signed area in the (n, e) plane: > 0 counter-clockwise (n to e)."""
    return sum(verts[i - 1][0] * verts[i][1] - verts[i][0] * verts[i - 1][1] for i in range(len(verts)))


def _corner_points(verts: Sequence[NE], margin_m: float, outward: bool) -> list[NE]:
    """Each vertex moved off both of its edges along the bisector of its angle, to where the two edge lines
    offset by ``margin_m`` meet: away from the polygon's inside for an exclusion (``outward``), into it for an
    inclusion, at convex and at reflex corners alike."""
    out: list[NE] = []
    k = len(verts)
    ccw = _signed_area2(verts) > 0.0
    for i in range(k):
        (pn, pe), (vn, ve), (qn, qe) = verts[i - 1], verts[i], verts[(i + 1) % k]
        a_n, a_e = vn - pn, ve - pe
        b_n, b_e = vn - qn, ve - qe
        la, lb = math.hypot(a_n, a_e), math.hypot(b_n, b_e)
        if la == 0.0 or lb == 0.0:
            continue
        bn, be = a_n / la + b_n / lb, a_e / la + b_e / lb  # out of the wedge between the two edges
        lbis = math.hypot(bn, be)
        if lbis < 1e-9:  # a straight vertex: along the edge normal (either side is tried)
            bn, be, lbis = -a_e / la, a_n / la, 1.0
        cos_wedge = (a_n * b_n + a_e * b_e) / (la * lb)  # cos of the angle between the two edges at the vertex
        half_sin = math.sqrt(max((1.0 - cos_wedge) * 0.5, 1e-12))  # sin of half that angle
        d = min(margin_m / half_sin, MAX_CORNER_PUSH * margin_m)
        # the wedge is the polygon's inside at a convex vertex (a left turn of a counter-clockwise polygon)
        turn = a_n * (qe - ve) - a_e * (qn - vn)
        convex = (turn > 0.0) == ccw
        away = outward == convex  # along +bisector: out of the wedge
        s = d / lbis if away else -d / lbis
        out.append((vn + s * bn, ve + s * be))
        if lbis == 1.0 and abs(bn * a_n + be * a_e) < 1e-9:
            out.append((vn - s * bn, ve - s * be))
    return out


def _circle_points(cn: float, ce: float, r: float, margin_m: float) -> list[NE]:
    """Corners of the CIRCLE_CORNERS-gon circumscribed about the circle of radius r + margin."""
    rr = (r + margin_m) / math.cos(math.pi / CIRCLE_CORNERS)
    return [(cn + rr * math.cos(2.0 * math.pi * k / CIRCLE_CORNERS), ce + rr * math.sin(2.0 * math.pi * k /
             CIRCLE_CORNERS)) for k in range(CIRCLE_CORNERS)]


class FenceRouter:
    """The corner points of one fence and the legs between them, checked once (``fence`` is not changed after);
    ``route(start, goal)`` is the per-return part. ``margin_m`` [m]: how far the corner points keep off."""

    def __init__(self, fence: Geofence, margin_m: float = ROUTE_MARGIN_M) -> None:
        self.fence = fence
        self.margin_m = margin_m
        self.keep_m = LEG_CLEARANCE * margin_m
        corners: list[NE] = []
        for verts in fence.exclusion_polygons_ne:
            corners += _corner_points(verts, margin_m, outward=True)
        for verts in fence.inclusion_polygons_ne:
            corners += _corner_points(verts, margin_m, outward=False)
        for cn, ce, r in fence.exclusion_circles_ne:
            corners += _circle_points(cn, ce, r, margin_m)
        self.corners: list[NE] = [p for p in corners if self._clearance(p) >= self.keep_m] if fence.enabled else []
        self.too_many = len(self.corners) > MAX_CORNERS
        n = 0 if self.too_many else len(self.corners)
        self.links: list[list[tuple[int, float]]] = [[] for _ in range(n)]  # corner i: (corner j, length [m])
        for i in range(n):
            a = self.corners[i]
            for j in range(i + 1, n):
                b = self.corners[j]
                if fence.horizontal_leg_keeps(a, b, self.keep_m - EPS_M):  # (the distance check: exact, quick)
                    length = math.hypot(b[0] - a[0], b[1] - a[1])
                    self.links[i].append((j, length))
                    self.links[j].append((i, length))

    def _clearance(self, p: NE) -> float:
        return self.fence.horizontal_clearance(p[0], p[1])[0]

    def _leg(self, a: NE, ca: float, b: NE, cb: float) -> bool:
        """The leg a → b [m, NE] (clearances ``ca``, ``cb`` [m]) keeps the clearance, relaxed to b's own, and from
        a (perhaps outside the fence) it may start at a's own until it has reached it."""
        m = max(min(self.keep_m, cb - EPS_M), 0.0)
        return self.fence.horizontal_leg_keeps(a, b, m, floor_m=min(m, ca - EPS_M))

    def route(self, start_ne: NE, goal_ne: NE) -> list[NE] | None:
        """[m, NE] the corner points to fly through, in order, from ``start_ne`` to ``goal_ne`` (neither
        included): [] when the straight line keeps the clearance (or there is no fence), None when no route was
        found (or the fence has more than ``MAX_CORNERS`` corner points)."""
        if not self.fence.enabled:
            return []
        c_start, c_goal = self._clearance(start_ne), self._clearance(goal_ne)
        if self._leg(start_ne, c_start, goal_ne, c_goal):
            return []
        if self.too_many:
            return None
        n = len(self.corners)
        keep = self.keep_m
        # Dijkstra over the corners: node n is the start, node n + 1 the goal
        best = [math.inf] * (n + 2)
        prev = [-1] * (n + 2)
        best[n] = 0.0
        for j, p in enumerate(self.corners):
            if self._leg(start_ne, c_start, p, keep):
                best[j], prev[j] = math.hypot(p[0] - start_ne[0], p[1] - start_ne[1]), n
        heap: list[tuple[float, int]] = [(best[j], j) for j in range(n) if prev[j] == n]
        heapq.heapify(heap)
        done = [False] * (n + 2)
        to_goal: dict[int, bool] = {}
        while heap:
            d, i = heapq.heappop(heap)
            if done[i]:
                continue
            done[i] = True
            if i == n + 1:
                break
            a = self.corners[i]
            for j, length in self.links[i]:
                if not done[j] and d + length < best[j]:
                    best[j], prev[j] = d + length, i
                    heapq.heappush(heap, (d + length, j))
            dg = d + math.hypot(goal_ne[0] - a[0], goal_ne[1] - a[1])
            if dg < best[n + 1]:
                if i not in to_goal:
                    to_goal[i] = self._leg(a, self._clearance(a), goal_ne, c_goal)
                if to_goal[i]:
                    best[n + 1], prev[n + 1] = dg, i
                    heapq.heappush(heap, (dg, n + 1))
        if not done[n + 1]:
            return None
        path: list[NE] = []
        k = prev[n + 1]
        while k != n:
            path.append(self.corners[k])
            k = prev[k]
        return path[::-1]


def route_around(fence: Geofence, start_ne: NE, goal_ne: NE, margin_m: float = ROUTE_MARGIN_M) -> list[NE] | None:
    """``FenceRouter(fence, margin_m).route(start_ne, goal_ne)``: one route, the graph built for it."""
    return FenceRouter(fence, margin_m).route(start_ne, goal_ne)
