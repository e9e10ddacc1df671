"""PX4's ``test/mavsdk_tests/test_multicopter_failsafe.cpp``, ported case for case with PX4's criteria and time
limits (issue 22's conformance suite; one test per TEST_CASE, named after it), flown with MAVSDK against
trirotor-sitl in real time, as PX4 runs them (its waits are wall-clock).

The tester's steps, from PX4's ``autopilot_tester.cpp``: set the height source (EKF2_HGT_REF), wait until ready
(health all ok), upload the square mission (waypoints 20 m north, 20 m north-east, 20 m east of home at 10 m
relative altitude, RTL after the mission), arm, start the mission, wait until it is on sequence 1, set
SYS_FAILURE_EN=1 and inject the failure; then the case's criterion (the mission finishes within 90 s, or the
vehicle lands), and finally "disarmed within" the case's timeout.
"""
from __future__ import annotations

import asyncio
import time

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureType, FailureUnit
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from ground.common import connect, offset_to_lat_lon, wait_for

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
LEG_M, ALT_M = 20.0, 10.0  # PX4's MissionOptions defaults


async def _poll(pred, timeout_s: float, what: str) -> None:
    """PX4's poll_condition_with_timeout: pred() every 0.1 s until true, else fail after timeout_s [s, wall]."""
    end = time.monotonic() + timeout_s
    while not await pred():
        assert time.monotonic() < end, f"timed out after {timeout_s:g} s: {what}"
        await asyncio.sleep(0.1)


async def _case(url: str, height_source: int | None, unit: FailureUnit, ftype: FailureType,
                mission_must_finish: bool, disarmed_within_s: float) -> dict:
    mavsdk, system = await connect(url, timeout_s=60.0)
    try:
        tel, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        param, failure = ParamAsync(system), FailureAsync(system)
        if height_source is not None:  # tester.set_height_source(Baro | Gps)
            await param.set_param_int("EKF2_HGT_REF", height_source)
        await wait_for(tel.subscribe_health_all_ok(), bool, 30.0, "ready (health all ok)")  # wait_until_ready
        home = await wait_for(tel.subscribe_home(), lambda h: h.latitude_deg == h.latitude_deg, 30.0, "home")
        items = []
        for n, e in ((LEG_M, 0.0), (LEG_M, LEG_M), (0.0, LEG_M)):  # prepare_square_mission
            lat, lon = offset_to_lat_lon(home.latitude_deg, home.longitude_deg, n, e)
            items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=ALT_M,
                                     is_fly_through=False))
        await mission.set_return_to_launch_after_mission(True)
        await mission.upload_mission(MissionPlan(items))
        await asyncio.sleep(1.0)  # "PX4 needs time to realize that it now has a mission available"
        await action.arm()
        await param.set_param_int("SYS_FAILURE_EN", 1)
        await mission.start_mission()  # start_and_wait_for_mission_sequence(1)
        await wait_for(mission.subscribe_mission_progress(), lambda p: p.current >= 1, 60.0, "mission sequence 1")
        await failure.inject(unit, ftype, 0)
        t_inject = time.monotonic()
        out = {"finished": False}
        if mission_must_finish:  # "We except the mission to continue ... just fine."
            async def finished() -> bool:
                return await mission.is_mission_finished()
            await _poll(finished, 90.0, "mission finished")
            out["finished"] = True
            out["finished_s"] = time.monotonic() - t_inject
        t_wait = time.monotonic()
        await wait_for(tel.subscribe_armed(), lambda a: not a, disarmed_within_s, "disarmed")  # wait_until_disarmed
        out["disarmed_s"] = time.monotonic() - t_wait
        return out
    finally:
        mavsdk.destroy()


BARO, GPS = 0, 1  # EKF2_HGT_REF
CASES = {
    "Land on GPS lost during mission (baro height mode)": (BARO, FailureUnit.SENSOR_GPS, FailureType.OFF, False, 30.0),
    "Land on GPS lost during mission (GPS height mode)": (GPS, FailureUnit.SENSOR_GPS, FailureType.OFF, False, 30.0),
    "Continue on mag lost during mission": (None, FailureUnit.SENSOR_MAG, FailureType.OFF, True, 120.0),
    "Continue on mag stuck during mission": (None, FailureUnit.SENSOR_MAG, FailureType.STUCK, True, 90.0),
    "Continue on baro lost during mission (baro height mode)": (BARO, FailureUnit.SENSOR_BARO, FailureType.OFF, True,
                                                                90.0),
    "Continue on baro lost during mission (GPS height mode)": (GPS, FailureUnit.SENSOR_BARO, FailureType.OFF, True,
                                                               90.0),
    "Continue on baro stuck during mission (baro height mode)": (BARO, FailureUnit.SENSOR_BARO, FailureType.STUCK,
                                                                 True, 90.0),
    "Continue on baro stuck during mission (GPS height mode)": (GPS, FailureUnit.SENSOR_BARO, FailureType.STUCK,
                                                                True, 90.0),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_failsafe(sitl_factory, record_property, case):
    # GIVEN a fresh SITL in real time WHEN PX4's case is flown THEN it meets PX4's criteria and time limits
    sitl = sitl_factory()
    out = asyncio.run(_case(sitl.api_url, *CASES[case]))
    assert out["finished"] or not CASES[case][3], out
    limit = CASES[case][4]
    done = f"mission finished {out['finished_s']:.0f} s after the failure (limit 90 s), " if out["finished"] else ""
    record_property("figure", f"{done}disarmed {out['disarmed_s']:.0f} s later (limit {limit:g} s)")
