"""PX4's ``test/mavsdk_tests/test_multicopter_rtl.py`` (with its tester, autopilot_tester_rtl.py), ported case for
case with PX4's steps, criteria and limits: RTL_TYPE 6, with and without rally points, flown over MAVLink with
MAVSDK at a speed factor (PX4's tester keeps vehicle time), judged, as PX4's checks are, on the simulator's truth.

PX4's SITL battery has no capacity (BAT1_CAPACITY −1), so it gives no remaining time and RTL_TYPE 6 falls back to
the closest of home and the rally points, which is what the cases' comments and criteria rest on ("home wins on
distance", "the rally point ... wins on distance"); this vehicle's default pack has a capacity, so each case sets
BAT1_CAPACITY −1 first to fly in PX4's conditions (the battery-time branch is tested in
tests/unit/autopilot/test_rtl_destination.py)."""
from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.offboard import PositionNedYaw
from pymavlink.dialects.v20 import common as m

from tests.sitl.px4_tester import Px4Tester, run_case
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0


def _truth_distance_to(t: Px4Tester, north_m: float, east_m: float) -> float:
    """[m] the true final horizontal distance to a point north/east of the start (PX4: ground truth)."""
    cols, _ = read_csv(t.sitl.log_dir / "truth.csv")
    return math.hypot(cols["pos_n"][-1] - cols["pos_n"][0] - north_m, cols["pos_e"][-1] - cols["pos_e"][0] - east_m)


async def _prepare(t: Px4Tester, rally_points: list[tuple[float, float]]) -> None:
    await t.connect()
    await t.wait_until_ready()
    await t.store_home()
    await t.param.set_param_float("BAT1_CAPACITY", -1.0)  # PX4's SITL battery (module docstring)
    await t.set_param_int("RTL_TYPE", 6)
    items = []
    for n, e in rally_points:  # PX4's _add_rally_item: relative-altitude frame, z 0, the first one current
        lat, lon = t._global_ne(n, e)
        items.append(RawItem(seq=len(items), frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT, command=5100,
                             current=1 if not items else 0, autocontinue=0, param1=0.0, param2=0.0, param3=0.0,
                             param4=0.0, x=int(lat * 1e7), y=int(lon * 1e7), z=0.0, mission_type=2))
    if items:
        await t.mission_raw.upload_rally_points(items)
    await t.arm()
    await t.takeoff()
    await t.wait_until_hovering()


async def _no_rally_points(t: Px4Tester) -> dict:
    await _prepare(t, [])
    await t.execute_rtl()
    await t.wait_until_disarmed(90.0)
    return {"home_m": t.truth_distance_from_home()}


async def _home_is_closest(t: Px4Tester) -> dict:
    # The rally point is farther away than home, and the vehicle is above home after takeoff, so home wins on
    # distance.
    await _prepare(t, [(100.0, -100.0)])
    await t.execute_rtl()
    await t.wait_until_disarmed(90.0)
    return {"home_m": t.truth_distance_from_home()}


async def _home_is_not_closest(t: Px4Tester) -> dict:
    # The rally point is between the vehicle and home, so it wins on distance (home 400 m, the rally point 100 m).
    await _prepare(t, [(300.0, 0.0)])
    await t.offboard_goto(PositionNedYaw(400.0, 0.0, -20.0, 0.0), 5.0, 60.0)
    await t.execute_rtl()
    await t.wait_until_disarmed(150.0)
    return {"rally_m": _truth_distance_to(t, 300.0, 0.0), "home_m": t.truth_distance_from_home()}


CASES = {
    "test_rtl_type_6_no_rally_points": _no_rally_points,
    "test_rtl_type_6_home_is_closest": _home_is_closest,
    "test_rtl_type_6_home_is_not_closest": _home_is_not_closest,
}

FIGURES = {
    "test_rtl_type_6_no_rally_points": lambda o: f"landed {o['home_m']:.2f} m from home (truth; limit 5 m)",
    "test_rtl_type_6_home_is_closest": lambda o: f"landed {o['home_m']:.2f} m from home (truth; limit 5 m)",
    "test_rtl_type_6_home_is_not_closest": lambda o: f"landed {o['rally_m']:.2f} m from the rally point (truth; "
                                                     f"limit 5 m), {o['home_m']:.0f} m from home (limit > 20 m)",
}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case])


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_rtl(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria, on truth
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    if "rally_m" in out:
        assert out["rally_m"] < 5.0, f"not within 5 m of the rally point: {out}"  # check_rally_point_within(5)
        assert out["home_m"] > 20.0, f"within 20 m of home: {out}"  # check_home_not_within(20)
    else:
        assert out["home_m"] < 5.0, f"not within 5 m of home: {out}"  # check_home_within(5)
    record_property("figure", FIGURES[case](out))
