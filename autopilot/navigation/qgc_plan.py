"""QGroundControl ``.plan`` files (pure): the mission, geofence and rally points a user already has, as the
MISSION_ITEM_INT items an upload of the same file from QGroundControl would carry (docs/mavlink.md §10, "Plan
files at start").

The format (QGC's ``fileType: "Plan"``, mission version 2):

- ``mission.items``: ``SimpleItem`` entries with ``command`` (MAV_CMD), ``frame`` (MAV_FRAME), ``autoContinue``
  and ``params`` (seven values: param1..param4, latitude [deg], longitude [deg], altitude [m]; ``null`` is NaN).
  Complex items (surveys, corridor scans, structure scans) are refused: QGroundControl expands them into simple
  items only when it uploads, and this reader does not redo that geometry.
- ``geoFence.polygons``: ``{"inclusion": bool, "polygon": [[lat, lon], ...]}`` → one
  FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002) item per vertex, param1 the vertex count;
  ``geoFence.circles``: ``{"inclusion": bool, "circle": {"center": [lat, lon], "radius": m}}`` → 5003 / 5004.
- ``rallyPoints.points``: ``[lat, lon, alt]`` → NAV_RALLY_POINT (5100), altitude relative to home (frame 3).

Every problem raises :class:`PlanFileError` naming the item; nothing here validates what the vehicle can fly
(the vehicle validates the plans when they are committed, as it validates an upload:
``autopilot/vehicle/plans.py``).
"""
from __future__ import annotations

import json
import math
from typing import Any

from autopilot.core.topics import MissionItem
from autopilot.navigation import plan as pl

FENCE_POLY_INCL, FENCE_POLY_EXCL = pl.FENCE_POLYGON_INCLUSION, pl.FENCE_POLYGON_EXCLUSION
FENCE_CIRCLE_INCL, FENCE_CIRCLE_EXCL = pl.FENCE_CIRCLE_INCLUSION, pl.FENCE_CIRCLE_EXCLUSION
RALLY_POINT = pl.NAV_RALLY_POINT
FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT = pl.FRAME_GLOBAL, pl.FRAME_GLOBAL_RELATIVE_ALT
# frames whose param5/6 are latitude/longitude (sent as degE7): the global ones and the terrain-relative ones
_GLOBAL_FRAMES = pl.GLOBAL_FRAMES | {pl.FRAME_GLOBAL_TERRAIN_ALT, pl.FRAME_GLOBAL_TERRAIN_ALT_INT}


class PlanFileError(ValueError):
    """A .plan file that cannot be read as a mission, fence and rally plan; the message says where."""


def _num(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PlanFileError(f"{where}: {v!r} is not a number")
    return float(v)


def _deg_e7(v: float, where: str, limit: float) -> int:
    if not math.isfinite(v) or abs(v) > limit:
        raise PlanFileError(f"{where}: {v!r} is not a coordinate within ±{limit:g}°")
    return round(v * 1e7)


def _mission_item(seq: int, d: Any) -> MissionItem:
    where = f"mission item {seq + 1}"
    if not isinstance(d, dict):
        raise PlanFileError(f"{where}: not an object")
    kind = d.get("type", "SimpleItem")
    if kind != "SimpleItem":
        raise PlanFileError(f"{where}: {kind} items (surveys, scans) are not supported; export the mission "
                            f"with simple items (QGroundControl expands them when it uploads)")
    try:
        command, frame = int(d["command"]), int(d.get("frame", FRAME_GLOBAL_RELATIVE_ALT))
    except (KeyError, TypeError, ValueError):
        raise PlanFileError(f"{where}: needs an integer 'command' (and 'frame')") from None
    params = d.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise PlanFileError(f"{where}: 'params' must be a list of 7 values")
    p = [_num(v, f"{where} param{i + 1}") for i, v in enumerate(params)]
    if frame in _GLOBAL_FRAMES:
        lat, lon = p[4], p[5]
        x = 0 if math.isnan(lat) else _deg_e7(lat, f"{where} latitude", 90.0)
        y = 0 if math.isnan(lon) else _deg_e7(lon, f"{where} longitude", 180.0)
    else:
        x = 0 if math.isnan(p[4]) else round(p[4])
        y = 0 if math.isnan(p[5]) else round(p[5])
    return MissionItem(seq, frame, command, 1 if seq == 0 else 0, 1 if d.get("autoContinue", True) else 0,
                       p[0], p[1], p[2], p[3], x, y, p[6], 0)


def _fence_items(fence: Any) -> list[MissionItem]:
    if fence is None:
        return []
    if not isinstance(fence, dict):
        raise PlanFileError("geoFence: not an object")
    items: list[MissionItem] = []
    for k, poly in enumerate(fence.get("polygons") or []):
        where = f"geofence polygon {k + 1}"
        pts = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(pts, list) or len(pts) < 3:
            raise PlanFileError(f"{where}: 'polygon' must list at least 3 [lat, lon] vertices")
        cmd = FENCE_POLY_INCL if poly.get("inclusion", True) else FENCE_POLY_EXCL
        for j, v in enumerate(pts):
            if not isinstance(v, list) or len(v) < 2:
                raise PlanFileError(f"{where} vertex {j + 1}: not [lat, lon]")
            lat, lon = _num(v[0], f"{where} vertex {j + 1}"), _num(v[1], f"{where} vertex {j + 1}")
            items.append(MissionItem(len(items), FRAME_GLOBAL, cmd, 0, 1, float(len(pts)), 0.0, 0.0, 0.0,
                                     _deg_e7(lat, f"{where} vertex {j + 1}", 90.0),
                                     _deg_e7(lon, f"{where} vertex {j + 1}", 180.0), 0.0, 1))
    for k, c in enumerate(fence.get("circles") or []):
        where = f"geofence circle {k + 1}"
        circle = c.get("circle") if isinstance(c, dict) else None
        centre = circle.get("center") if isinstance(circle, dict) else None
        if not isinstance(centre, list) or len(centre) < 2:
            raise PlanFileError(f"{where}: needs circle.center [lat, lon] and circle.radius")
        radius = _num(circle.get("radius"), f"{where} radius")
        if not radius > 0.0 or math.isinf(radius):
            raise PlanFileError(f"{where}: radius {radius!r} m must be > 0")
        cmd = FENCE_CIRCLE_INCL if c.get("inclusion", True) else FENCE_CIRCLE_EXCL
        items.append(MissionItem(len(items), FRAME_GLOBAL, cmd, 0, 1, radius, 0.0, 0.0, 0.0,
                                 _deg_e7(_num(centre[0], where), f"{where} centre", 90.0),
                                 _deg_e7(_num(centre[1], where), f"{where} centre", 180.0), 0.0, 1))
    return items


def _rally_items(rally: Any) -> list[MissionItem]:
    if rally is None:
        return []
    pts = rally.get("points") if isinstance(rally, dict) else None
    if pts is None:
        return []
    if not isinstance(pts, list):
        raise PlanFileError("rallyPoints.points: not a list")
    items = []
    for k, v in enumerate(pts):
        where = f"rally point {k + 1}"
        if not isinstance(v, list) or len(v) != 3:
            raise PlanFileError(f"{where}: not [lat, lon, alt]")
        lat, lon, alt = (_num(x, where) for x in v)
        if not math.isfinite(alt):
            raise PlanFileError(f"{where}: altitude {alt!r} is not a number")
        items.append(MissionItem(k, FRAME_GLOBAL_RELATIVE_ALT, RALLY_POINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
                                 _deg_e7(lat, where, 90.0), _deg_e7(lon, where, 180.0), alt, 2))
    return items


def parse_plan(text: str) -> dict[int, list[MissionItem]]:
    """The items of a QGroundControl .plan file by MAV_MISSION_TYPE: {0: mission, 1: fence, 2: rally}."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise PlanFileError(f"not JSON: {e}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise PlanFileError('not a QGroundControl plan (no "fileType": "Plan")')
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise PlanFileError("mission.items: missing or not a list")
    items = []
    for d in mission["items"]:
        items.append(_mission_item(len(items), d))
    fence = [it._replace(seq=i) for i, it in enumerate(_fence_items(doc.get("geoFence")))]
    return {0: items, 1: fence, 2: _rally_items(doc.get("rallyPoints"))}


def plan_waypoints(items: list[MissionItem]) -> list[tuple[float, float, float, float]]:
    """(lat [deg], lon [deg], alt [m, in the item's frame], acceptance radius [m]) of the positional items, for a
    campaign's track metric; the radius is a NAV_WAYPOINT's param2, 0 where the item sets none (the vehicle's
    NAV_ACC_RAD then applies)."""
    out = []
    for it in items:
        if it.frame in _GLOBAL_FRAMES and (it.x or it.y):
            radius = it.param2 if it.command == 16 and it.param2 > 0.0 else 0.0
            out.append((it.x * 1e-7, it.y * 1e-7, it.z, radius))
    return out
