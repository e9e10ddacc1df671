"""PX4's ``test/mavsdk_tests/test_multicopter_manual.cpp`` (the version whose fly_forward_in_* helpers wait until
ready, store home and arm themselves) and the case its Python successor ``test_multicopter_manual.py`` adds
(``test_low_throttle_rtl_to_stabilized_is_rejected``), ported with PX4's steps and limits (tests/sitl/px4_tester.py, timeouts in
vehicle time), one test per TEST_CASE named after it: virtual sticks (MANUAL_CONTROL) at 50 Hz from MAVSDK's
ManualControl, flown at a speed factor. PX4's check_home_not_within reads the ground truth: here truth.csv."""
from __future__ import annotations

import asyncio

import pytest

from mavsdk.asyncio.plugins.telemetry import FlightMode
from pymavlink.dialects.v20 import common as m

from tests.sitl.px4_tester import Px4Tester, run_case

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0


async def _fly_forward(t: Px4Tester, altitude_mode: bool) -> dict:
    """fly_forward_in_posctl / fly_forward_in_altctl: centred sticks, the mode, home, ready, arm (no sticks sent
    during those three), full throttle 5 s, half pitch forward 10 s, then zero throttle until landed (≤ 60 s)."""
    await t.send_manual(0.0, 0.0, 0.5, 0.0, 1.0)
    if altitude_mode:
        await t.manual.start_altitude_control()
    else:
        await t.manual.start_position_control()
    await t.send_manual(0.0, 0.0, 0.5, 0.0, 1.0)
    await t.store_home()
    await t.send_manual(0.0, 0.0, 0.5, 0.0, 1.0)
    await t.wait_until_ready()
    await t.send_manual(0.0, 0.0, 0.5, 0.0, 1.0)
    await t.arm()
    if altitude_mode:
        await t.send_manual(0.0, 0.0, 0.5, 0.0, 1.0)
    await t.send_manual(0.0, 0.0, 1.0, 0.0, 5.0)  # climb
    await t.send_manual(0.5, 0.0, 0.5, 0.0, 10.0)  # forward

    async def landed() -> bool:
        return not await t.tel.in_air()
    await t.send_manual(0.0, 0.0, 0.0, 0.0, 60.0, until=landed)  # descend until landed
    await t.wait_until_disarmed(180.0)
    return {}


MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_CUSTOM_MAIN_MODE_STABILIZED = 176, 1, 7


async def test_low_throttle_rtl_to_stabilized_is_rejected(t: Px4Tester) -> dict:
    """"An Auto-to-Stabilized takeover needs a configured safe manual-throttle position." """
    await t.set_param_int("COM_RC_IN_MODE", 1)  # MAVLink manual control
    await t.set_param_float("COM_MAN_THR_MIN", 0.0)
    await t.set_takeoff_altitude(10.0)
    await t.wait_until_ready()
    await t.arm()
    await t.takeoff()
    await t.wait_until_hovering()
    # "Stream continuously so the rejection is caused by low throttle, not by manual-control loss."
    async with t.manual_control_stream(0.0, 0.0, 0.0, 0.0) as set_manual_control:
        await t.sleep_for(1.0)
        await t.execute_rtl()
        await t.wait_for_flight_mode(FlightMode.RETURN_TO_LAUNCH, 10)
        await t.send_command_long(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                  PX4_CUSTOM_MAIN_MODE_STABILIZED,
                                  expected_result=m.MAV_RESULT_TEMPORARILY_REJECTED)
        await t.sleep_for(1.0)
        await t.wait_for_flight_mode(FlightMode.RETURN_TO_LAUNCH, 1)
        # "Centered manual throttle meets the configured threshold and allows the takeover."
        set_manual_control(0.0, 0.0, 0.5, 0.0)
        await t.sleep_for(1.0)
        await t.send_command_long(MAV_CMD_DO_SET_MODE, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                  PX4_CUSTOM_MAIN_MODE_STABILIZED)
        await t.wait_for_flight_mode(FlightMode.STABILIZED, 5)
        await t.land()
        await t.wait_until_disarmed(90)
    return {"flew_away": False}


test_low_throttle_rtl_to_stabilized_is_rejected.__test__ = False  # PX4's test body, run by the test below
CASES = {
    "Fly forward in position control": lambda t: _fly_forward(t, altitude_mode=False),
    "Fly forward in altitude control": lambda t: _fly_forward(t, altitude_mode=True),
    "test_low_throttle_rtl_to_stabilized_is_rejected": test_low_throttle_rtl_to_stabilized_is_rejected,
}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case], connect=True)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_manual(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown with virtual sticks THEN it lands and disarms within 180 s
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    d = Px4Tester(sitl).truth_distance_from_home(out["end_s"])
    if out.get("flew_away") is False:  # the takeover case: refused, then taken over, then landed where it was
        record_property("figure", f"Stabilized at the lowest stick: TEMPORARILY_REJECTED, stayed in Return; at "
                                  f"mid-stick accepted; landed {d:.1f} m from home (truth)")
        return
    # AND (PX4's check_home_not_within(5), on truth) it flew away from home
    assert d > 5.0, (d, out)
    record_property("figure", f"landed {d:.1f} m from home (truth; PX4 asks for more than 5 m)")
