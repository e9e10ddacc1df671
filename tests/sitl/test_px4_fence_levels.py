"""PX4's ``test/mavsdk_tests/test_fence_levels.py`` ported check for check, in the version whose fence level is
param3 of the fence commands (0 the emergency geofence, 1 a contingency geofence area; docs/geofence-contingency.md
§3). The level of each area is stored and returned; an upload that breaks the rules for levels, polygons or the
points per level is refused with PX4's result and the plan in force stays as it was. Over MAVLink with MAVSDK's
MissionRaw (upload_geofence / download_geofence), on the ground.

PX4's newer versions of the file mark an area with a fence-level item (MAV_CMD_NAV_FENCE_LEVEL) instead, whose
command number is in none of the MAVLink definitions here; they are not ported (docs/conformance.md)."""
from __future__ import annotations

import asyncio
import math
from dataclasses import replace

import pytest
from mavsdk.asyncio.plugins.mission_raw import MissionRawResult
from pymavlink.dialects.v20 import common as m

from tests.sitl.px4_tester import run_case
from tests.sitl.px4_tester_geofence import FenceItem, Px4TesterGeofence

pytestmark = [pytest.mark.sitl]
FENCE_LEVEL_EMERGENCY, FENCE_LEVEL_CONTINGENCY = 0.0, 1.0
LEVELS = (FENCE_LEVEL_EMERGENCY, FENCE_LEVEL_CONTINGENCY)
POINTS_PER_LEVEL = 64
RETURN_POINT = 5000  # MAV_CMD_NAV_FENCE_RETURN_POINT
POLY_IN, POLY_EX = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_IN, CIRCLE_EX = m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


async def _case(t: Px4TesterGeofence) -> dict:
    await t.connect()
    await t.wait_until_ready()
    await t.store_home()
    ok = MissionRawResult.SUCCESS
    invalid = MissionRawResult.INVALID_ARGUMENT  # MAVSDK's for MAV_MISSION_INVALID and INVALID_PARAM1..7
    no_space = MissionRawResult.TOO_MANY_MISSION_ITEMS

    def shape(command: int, level: float) -> list[FenceItem]:
        """One area with home on its allowed side: a triangle, or a circle (PX4's shapes)."""
        if command == POLY_IN:
            param1, points = 3.0, [(-2000.0, -2000.0), (3000.0, 0.0), (-2000.0, 2000.0)]
        elif command == POLY_EX:
            param1, points = 3.0, [(500.0, 0.0), (600.0, 100.0), (500.0, 200.0)]
        elif command == CIRCLE_IN:
            param1, points = 20000.0, [(0.0, 0.0)]
        else:
            param1, points = 50.0, [(500.0, -500.0)]
        out = []
        for n, e in points:
            lat, lon = t._global_ne(n, e)
            out.append(FenceItem(command, param1, round(lat * 1e7), round(lon * 1e7), level))
        return out

    upload, stored = t.upload_fence_items, t.download_fence_items

    checks = 0

    async def round_trip(label: str, items: list[FenceItem]) -> None:
        nonlocal checks
        got = await upload(items)
        assert got == ok, f"{label}: {got}"
        assert await stored() == items, label
        checks += 1

    async def reject(label: str, items: list[FenceItem], result, active: list[FenceItem]) -> None:
        nonlocal checks
        got = await upload(items)
        assert got == result, f"{label}: {got}, expected {result}"
        assert await stored() == active, f"{label}: the active plan changed"
        checks += 1

    polygon, circle = POLY_IN, CIRCLE_EX
    mixed: list[FenceItem] = []
    for command in (POLY_IN, POLY_EX, CIRCLE_IN, CIRCLE_EX):
        for level in LEVELS:
            await round_trip(f"command {command}, level {level}", shape(command, level))
            mixed += shape(command, level)
    await round_trip("polygons and circles of both levels", mixed)

    # a level that is not set (NaN) is the emergency geofence, as before fence levels existed
    for command in (polygon, circle):
        assert await upload(shape(command, math.nan)) == ok
        assert await stored() == shape(command, FENCE_LEVEL_EMERGENCY), "level not set"
    await round_trip("polygons and circles of both levels again", mixed)

    # only the levels 0 and 1 exist
    for command in (polygon, circle):
        for level in (math.inf, -math.inf, -1.0, 0.5, 1.5, 2.0, 256.0):
            await reject(f"command {command}, level {level}", shape(command, level), invalid, mixed)

    # all vertices of a polygon have the same level
    for command in (POLY_IN, POLY_EX):
        for first, second in (LEVELS, LEVELS[::-1]):
            items = shape(command, first)
            items[1] = replace(items[1], level=second)
            await reject(f"command {command} changes level {first} to {second}", items, invalid, mixed)

    # a new upload starts without the polygon that the rejected one left unfinished
    plain = shape(polygon, FENCE_LEVEL_EMERGENCY)
    await round_trip("plan after a rejected polygon", plain)

    # the vertex count is checked before it is used, and still rounded to the nearest integer
    for count in (4.0, math.nan, math.inf, -math.inf, -1.0, 2.0, 64.5, 65.0, 65536.0):
        await reject(f"vertex count {count}", [replace(v, param1=count) for v in plain], invalid, plain)
    for count in (2.5, 3.4):
        assert await upload([replace(v, param1=count) for v in plain]) == ok
        assert await stored() == plain, f"vertex count {count}"
    for changed in (replace(plain[1], command=POLY_EX), replace(plain[1], param1=4.0),
                    shape(circle, FENCE_LEVEL_EMERGENCY)[0]):
        await reject(f"polygon vertex replaced by {changed}", [plain[0], changed, plain[2]], invalid, plain)

    return_point = replace(plain[0], command=RETURN_POINT, param1=0.0)
    await reject("command that is not a fence item", [replace(return_point, command=m.MAV_CMD_NAV_WAYPOINT)],
                 MissionRawResult.UNSUPPORTED, plain)

    # each polygon vertex and each circle takes one of the 64 points of its level
    for level in LEVELS:
        full = shape(circle, level) * POINTS_PER_LEVEL
        await round_trip(f"64 points at level {level}", full)
        await reject(f"65 points at level {level}", full + full[:1], no_space, full)
        await reject(f"polygon beyond the points left at level {level}", full[:-2] + shape(polygon, level),
                     no_space, full)

    # a return point counts as an emergency geofence point
    geofence = shape(circle, FENCE_LEVEL_EMERGENCY) * (POINTS_PER_LEVEL - 1) + [return_point]
    await round_trip("63 points and a return point", geofence)
    await reject("64 points and a return point", geofence[:1] + geofence, no_space, geofence)

    both = [shape(circle, LEVELS[i % 2])[0] for i in range(2 * POINTS_PER_LEVEL)]
    await round_trip("64 points at each level", both)
    for level in LEVELS:
        await reject(f"128 points, 65 of them at level {level}",
                     shape(circle, level) * (POINTS_PER_LEVEL + 1)
                     + shape(circle, 1.0 - level) * (POINTS_PER_LEVEL - 1), no_space, both)
    await reject("129 points", both + both[:1], no_space, both)
    return {"checks": checks}


async def _run(sitl) -> dict:
    return await run_case(sitl, _case, tester=Px4TesterGeofence)


CASES = ["test_fence_levels_upload_and_download"]  # PX4's test names (docs/conformance.md)


@pytest.mark.parametrize("case", CASES)
def test_px4_fence_levels(sitl_factory, record_property, case):
    # GIVEN a fresh SITL on the ground WHEN PX4's uploads of both fence levels are made THEN each is stored and
    # returned with its level, or refused with PX4's result and the fence in force unchanged
    sitl = sitl_factory(speed=4.0)
    out = asyncio.run(_run(sitl))
    record_property("figure", f"{out['checks']} uploads answered as PX4 (levels kept; refusals left the fence in "
                              "force unchanged)")
