"""PX4's ``test/mavsdk_tests/test_fence_upload.py`` ported check for check: a geofence upload with a malformed
polygon, or with an item that is not a fence item, is refused with PX4's result before it replaces the fence in
force; a vertex count is checked before it is used and rounded to the nearest integer. Over MAVLink with MAVSDK's
MissionRaw (upload_geofence / download_geofence), on the ground."""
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
STORED_ITEMS = 64  # PX4's name (the fence items it stored then); here also the points of one fence level
INCLUSION, EXCLUSION = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION


async def _case(t: Px4TesterGeofence) -> dict:
    await t.connect()
    await t.wait_until_ready()
    await t.store_home()
    ok = MissionRawResult.SUCCESS
    invalid = MissionRawResult.INVALID_ARGUMENT  # MAVSDK's for MAV_MISSION_INVALID and INVALID_PARAM1..7

    def item(command: int, param1: float, north_m: float, east_m: float) -> FenceItem:
        lat, lon = t._global_ne(north_m, east_m)
        return FenceItem(command, param1, round(lat * 1e7), round(lon * 1e7))

    upload, stored = t.upload_fence_items, t.download_fence_items

    checks = 0

    async def reject(label: str, items: list[FenceItem], result) -> None:
        nonlocal checks
        got = await upload(items)
        assert got == result, f"{label}: {got}, expected {result}"
        assert await stored() == triangle, f"{label}: the active plan changed"
        checks += 1

    # an inclusion triangle around home
    triangle = [item(INCLUSION, 3.0, 3000.0 * math.cos(a), 3000.0 * math.sin(a))
                for a in (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)]
    assert await upload(triangle) == ok
    assert await stored() == triangle
    # each vertex has the command and the vertex count of the first one
    circle = item(m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 50.0, 500.0, -500.0)
    for changed in (replace(triangle[1], command=EXCLUSION), replace(triangle[1], param1=4.0), circle):
        label = f"vertex replaced by {changed}"
        await reject(label, [triangle[0], changed, triangle[2]], invalid)
        # the next upload starts without the polygon the rejected one left unfinished
        assert await upload(triangle) == ok, label + ", next upload"
    # the vertex count is checked before it is used, and still rounded to the nearest integer
    for count in (4.0, math.nan, math.inf, -math.inf, -1.0, 2.0, STORED_ITEMS + 0.5, 65536.0):
        await reject(f"vertex count {count}", [replace(v, param1=count) for v in triangle], invalid)
    for count in (2.5, 3.4):
        assert await upload([replace(v, param1=count) for v in triangle]) == ok, f"vertex count {count}"
        assert await stored() == triangle, f"vertex count {count}"
        checks += 1
    await reject("item that is not a fence item", [replace(triangle[0], command=m.MAV_CMD_NAV_WAYPOINT, param1=0.0)],
                 MissionRawResult.UNSUPPORTED)
    return {"checks": checks}


async def _run(sitl) -> dict:
    return await run_case(sitl, _case, tester=Px4TesterGeofence)


CASES = ["test_fence_upload_rejects_malformed_polygons"]  # PX4's test names (docs/conformance.md)


@pytest.mark.parametrize("case", CASES)
def test_px4_fence_upload(sitl_factory, record_property, case):
    # GIVEN a fresh SITL on the ground WHEN PX4's uploads are made THEN each gets PX4's result, the fence in force
    # unchanged by every refused one
    sitl = sitl_factory(speed=4.0)
    out = asyncio.run(_run(sitl))
    record_property("figure", f"{out['checks']} refused or rounded uploads answered as PX4, fence kept")
