"""PX4's ``test/mavsdk_tests/test_multicopter_rtl_with_geofence.cpp`` (2026), ported with PX4's steps and limits
through its tester (tests/sitl/px4_tester.py, px4_tester_geofence.py: timeouts in vehicle time) at a lockstep
speed factor, judged on the simulator's truth as PX4 judges its ground truth.

"RTL direct with geofence obstruction": PX4's own plan (tests/ecosystem/px4_mavsdk_tests/, vendored unmodified) is
loaded "here" (shifted so that its first item is where the vehicle is, mission and fence together), GF_ACTION is
only a warning, RTL_TYPE 0; the mission flies out, and when it is past its third item the vehicle returns, from a
point whose straight way home crosses the plan's exclusion polygon. The return must route round the fence
(autopilot/navigation/fence_route.py): no breach of any fence on the truth for the whole armed flight, and landed
within 5 m of home.
"""
from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from tests.sitl.px4_tester import run_case
from tests.sitl.px4_tester_geofence import FenceKind, FenceShape, Px4TesterGeofence, lat_lon_to_offset

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0  # lockstep speed factor (the tester keeps vehicle time)
PLAN = Path(__file__).resolve().parents[1] / "ecosystem" / "px4_mavsdk_tests" / "multicopter_mission_geofence_avoid.plan"
GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}  # MAV_FRAME_GLOBAL(_INT), _RELATIVE_ALT(_INT), _TERRAIN_ALT(_INT)


def _moved(item, dx: int, dy: int):
    """A MissionRaw item with x/y shifted by (−dx, −dy) degE7 when its frame carries a position (PX4's rule)."""
    if item.frame not in GLOBAL_FRAMES:
        return item
    return type(item)(item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
                      item.param2, item.param3, item.param4, item.x - dx, item.y - dy, item.z, item.mission_type)


def _shapes(items, home_lat: float, home_lon: float) -> list[FenceShape]:
    """The fence items as home-relative shapes (PX4's parse: a polygon run of param1 vertices, one-item circles)."""
    shapes: list[FenceShape] = []
    verts: list[tuple[float, float]] = []
    kind: FenceKind | None = None
    for it in items:
        ne = lat_lon_to_offset(home_lat, home_lon, it.x * 1e-7, it.y * 1e-7)
        k = FenceKind(it.command)
        if k.is_polygon:
            if kind is not k or len(verts) >= int(it.param1):
                if verts:
                    shapes.append(FenceShape(kind, tuple(verts)))
                verts, kind = [], k
            verts.append(ne)
        else:
            if verts:
                shapes.append(FenceShape(kind, tuple(verts)))
                verts, kind = [], None
            shapes.append(FenceShape(k, center=ne, radius_m=it.param1))
    if verts:
        shapes.append(FenceShape(kind, tuple(verts)))
    return shapes


async def rtl_direct_with_geofence_obstruction(t: Px4TesterGeofence) -> dict:
    await t.wait_until_ready()
    await t.store_home()
    # load_qgc_mission_and_geofence_here
    data = await t.mission_raw.import_qgroundcontrol_mission(str(PLAN))
    pos = await t.tel.position()
    dx = data.mission_items[0].x - int(1e7 * pos.latitude_deg)
    dy = data.mission_items[0].y - int(1e7 * pos.longitude_deg)
    mission = [_moved(i, dx, dy) for i in data.mission_items]
    fence = [_moved(i, dx, dy) for i in data.geofence_items]
    await t.mission_raw.upload_mission(mission)
    await t.mission_raw.upload_geofence(fence)
    t.fence_shapes = _shapes(fence, t.home.latitude_deg, t.home.longitude_deg)
    await t.sleep_for(1.0)
    await t.set_param_int("GF_ACTION", 1)  # warning only: a breach must not be masked by a Hold
    await t.set_param_int("RTL_TYPE", 0)  # RTL_DIRECT
    await t.set_param_int("RTL_APPR_FORCE", 0)
    await t.sleep_for(3.0)
    await t.arm()
    t.start_tracking()  # start_monitoring_geofence_breach: from here until disarmed
    await t.start_mission_raw_and_wait_for_sequence(3)  # execute_rtl_when_reaching_mission_sequence(3)
    returned_from_m = t.home_distance_m()
    await t.execute_rtl()
    await t.wait_until_disarmed(400.0)
    closest_m = t.min_fence_distance_m()
    assert closest_m >= 0.0, f"breached the fence by {-closest_m:.2f} m (truth)"  # check_no_geofence_breach
    t.check_home_within(5.0)
    landed_m = t.home_distance_m()
    return {"closest_m": closest_m, "landed_m": landed_m,
            "figure": (f"returned from {returned_from_m:.0f} m out round the exclusion: closest {closest_m:.1f} m "
                       f"to any fence (truth; limit: no breach), landed {landed_m:.1f} m from home (limit 5 m)")}


CASES = {"RTL direct with geofence obstruction": rtl_direct_with_geofence_obstruction}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_rtl_with_geofence(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria (on the truth) and time limits
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(run_case(sitl, CASES[case], connect=True, tester=Px4TesterGeofence))
    sitl.stop()
    record_property("figure", out["figure"])
