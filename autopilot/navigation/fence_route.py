"""A return route around the geofence (pure): PX4's (2026) RTL_DIRECT geofence avoidance, a visibility graph
searched with Dijkstra.

When the straight horizontal line from where the return starts to its destination leaves the allowed region
(crosses an exclusion polygon or circle, or leaves the inclusion), the return flies a chain of straight legs
instead, through corner points that keep ``ROUTE_MARGIN_M`` from the fence: each convex corner of an exclusion
polygon pushed outward along its bisector (so that both of its edges are the margin away), each corner of an
inclusion polygon pulled inward the same way, and each exclusion circle replaced by the 16 corners of a polygon
circumscribed about the circle grown by the margin. Two points are joined when the leg between them keeps
``LEG_CLEARANCE`` × the margin from every boundary (at the ends no more than their own clearance, so that a return
that begins near the fence can leave it); the shortest chain wins. Fences are vertical prisms, so the route is
planned in the horizontal plane only (the return altitude does not change it).

Positions are local NE [m] of the estimator's origin. PX4 reads the fence geometry for this whatever GF_ACTION is
(its acceptance case sets GF_ACTION warning), and so does this. Cost: up to V² leg checks for V corner points
(PX4's acceptance fence, two quadrilaterals and a circle, 24 points: 8.6 ms, this module being pure Python), once
when the return begins. docs/mavlink.md §10.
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

NE = tuple[float, float]


def _corner_points(verts: Sequence[NE], margin_m: float, outward: bool) -> list[NE]:
    """Each vertex moved ``margin_m`` off both of its edges along the bisector of its angle: outward (away from
    the polygon's inside at a convex corner) for an exclusion, inward for an inclusion."""
    out: list[NE] = []
    k = len(verts)
    for i in range(k):
        (pn, pe), (vn, ve), (qn, qe) = verts[i - 1], verts[i], verts[(i + 1) % k]
        a_n, a_e = vn - pn, ve - pe
        b_n, b_e = vn - qn, ve - qe
        la, lb = math.hypot(a_n, a_e), math.hypot(b_n, b_e)
        if la == 0.0 or lb == 0.0:
            continue
        bn, be = a_n / la + b_n / lb, a_e / la + b_e / lb  # points away from the corner's inside (convex corner)
        lbis = math.hypot(bn, be)
        if lbis < 1e-9:  # a straight vertex: along the edge normal (either side is tried)
            bn, be, lbis = -a_e / la, a_n / la, 1.0
        cos_full = -(a_n * b_n + a_e * b_e) / (la * lb)  # cos of the corner's angle between its two edges
        half_sin = math.sqrt(max((1.0 - cos_full) * 0.5, 1e-12))  # sin of half that angle
        d = min(margin_m / half_sin, MAX_CORNER_PUSH * margin_m)
        s = d / lbis if outward else -d / lbis
        out.append((vn + s * bn, ve + s * be))
        if lbis == 1.0 and abs(bn * a_n + be * a_e) < 1e-9:
            out.append((vn - s * bn, ve - s * be))
    return out


def _circle_points(cn: float, ce: float, r: float, margin_m: float) -> list[NE]:
    """Corners of the CIRCLE_CORNERS-gon circumscribed about the circle of radius r + margin."""
    rr = (r + margin_m) / math.cos(math.pi / CIRCLE_CORNERS)
    return [(cn + rr * math.cos(2.0 * math.pi * k / CIRCLE_CORNERS), ce + rr * math.sin(2.0 * math.pi * k /
             CIRCLE_CORNERS)) for k in range(CIRCLE_CORNERS)]


def route_around(fence: Geofence, start_ne: NE, goal_ne: NE, margin_m: float = ROUTE_MARGIN_M) -> list[NE] | None:
    """[m, NE] the corner points to fly through, in order, from ``start_ne`` to ``goal_ne`` (neither included):
    [] when the straight line keeps the clearance (or there is no fence), None when no route was found."""
    if not fence.enabled:
        return []
    keep = LEG_CLEARANCE * margin_m

    def clearance(p: NE) -> float:
        return fence.horizontal_clearance(p[0], p[1])[0]

    def joined(a: NE, ca: float, b: NE, cb: float) -> bool:
        m = max(min(keep, ca - EPS_M, cb - EPS_M), 0.0)
        return fence.horizontal_leg_keeps(a, b, m)

    c_start, c_goal = clearance(start_ne), clearance(goal_ne)
    if joined(start_ne, c_start, goal_ne, c_goal):
        return []
    corners: list[NE] = []
    for verts in fence.exclusion_polygons_ne:
        corners += _corner_points(verts, margin_m, outward=True)
    for verts in fence.inclusion_polygons_ne:
        corners += _corner_points(verts, margin_m, outward=False)
    for cn, ce, r in fence.exclusion_circles_ne:
        corners += _circle_points(cn, ce, r, margin_m)
    nodes: list[NE] = [start_ne, goal_ne]
    clear: list[float] = [c_start, c_goal]
    for p in corners:
        c = clearance(p)
        if c >= keep:
            nodes.append(p)
            clear.append(c)
    # Dijkstra from node 0 to node 1, the legs checked as they are reached
    best = [math.inf] * len(nodes)
    prev = [-1] * len(nodes)
    best[0] = 0.0
    heap: list[tuple[float, int]] = [(0.0, 0)]
    done = [False] * len(nodes)
    while heap:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        a = nodes[i]
        for j in range(1, len(nodes)):
            if done[j]:
                continue
            b = nodes[j]
            dj = d + math.hypot(b[0] - a[0], b[1] - a[1])
            if dj < best[j] and joined(a, clear[i], b, clear[j]):
                best[j], prev[j] = dj, i
                heapq.heappush(heap, (dj, j))
    if not done[1]:
        return None
    path: list[NE] = []
    k = prev[1]
    while k > 0:
        path.append(nodes[k])
        k = prev[k]
    return path[::-1]
