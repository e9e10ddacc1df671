"""PX4's ``test/mavsdk_tests/test_mission_raw_items.py`` (2026), ported with PX4's steps and checks
(tests/sitl/px4_tester.py; MAVSDK's MissionRaw) at a speed factor, one test per PX4 test named after it.

``test_mission_set_actuator_scaling`` is not ported: it routes DO_SET_ACTUATOR to a spare PWM output of PX4's SIH
quad, and the trirotor's four outputs (three ESCs, the tail servo) are all in use (docs/conformance.md)."""
from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from pymavlink.dialects.v20 import common as m

from tests.sitl.px4_tester import Local, Px4Tester, run_case

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0
INT32_MAX = 2 ** 31 - 1


def _raw(seq: int, command: int, frame: int, x: int = 0, y: int = 0, z: float = 0.0, param1: float = 0.0,
         current: int = 0) -> RawItem:
    """PX4's raw_mission_item (autocontinue 1, params 2-4 0, the mission plan type)."""
    return RawItem(seq, frame, command, current, 1, param1, 0.0, 0.0, 0.0, x, y, z, m.MAV_MISSION_TYPE_MISSION)


def _global_item(t: Px4Tester, seq: int, command: int, north_m: float, east_m: float, altitude_m: float,
                 current: int = 0) -> RawItem:
    lat, lon = t._global(Local(north_m, east_m))
    return _raw(seq, command, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, round(lat * 1e7), round(lon * 1e7), altitude_m,
                current=current)


async def test_mission_global_frame_arm_disarm(t: Px4Tester) -> dict:
    """"COMPONENT_ARM_DISARM is accepted in a global frame too, not only in MAV_FRAME_MISSION, and downloads with
    its params (a dropped param1 would turn "arm" into "disarm")." """
    await t.wait_until_ready()
    await t.store_home()
    # "x/y (latitude/longitude) must be unset: COMPONENT_ARM_DISARM only supports param1/param2."
    arm = _raw(1, m.MAV_CMD_COMPONENT_ARM_DISARM, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, x=INT32_MAX, y=INT32_MAX,
               z=math.nan, param1=1.0)
    await t.mission_raw.upload_mission([  # raises if the vehicle rejects the mission
        _global_item(t, 0, m.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 5.0, current=1),
        arm,
        _global_item(t, 2, m.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0),
    ])
    downloaded = (await t.mission_raw.download_mission())[1]
    assert downloaded.command == m.MAV_CMD_COMPONENT_ARM_DISARM
    assert downloaded.param1 == 1.0, f"param1 downloaded as {downloaded.param1}"
    assert (downloaded.x, downloaded.y) == (INT32_MAX, INT32_MAX), f"x/y downloaded as {downloaded.x}/{downloaded.y}"
    return {"param1": downloaded.param1}


test_mission_global_frame_arm_disarm.__test__ = False  # PX4's test body, run by the test below
CASES = {"test_mission_global_frame_arm_disarm": test_mission_global_frame_arm_disarm}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_mission_raw_items(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is run THEN its checks hold
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(run_case(sitl, CASES[case], connect=True))
    sitl.stop()
    record_property("figure", f"COMPONENT_ARM_DISARM in GLOBAL_RELATIVE_ALT accepted, downloaded with param1 "
                              f"{out['param1']:g} and x/y INT32_MAX")
