"""PX4's ``test/mavsdk_tests/test_multicopter_manual.cpp`` (the version whose fly_forward_in_* helpers wait until
ready, store home and arm themselves), ported with PX4's steps and limits (tests/sitl/px4_tester.py, timeouts in
vehicle time), one test per TEST_CASE named after it: virtual sticks (MANUAL_CONTROL) at 50 Hz from MAVSDK's
ManualControl, flown at a speed factor. PX4's check_home_not_within reads the ground truth: here truth.csv."""
from __future__ import annotations

import asyncio

import pytest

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


CASES = {
    "Fly forward in position control": lambda t: _fly_forward(t, altitude_mode=False),
    "Fly forward in altitude control": lambda t: _fly_forward(t, altitude_mode=True),
}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case], connect=True)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_manual(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown with virtual sticks THEN it lands and disarms within 180 s
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    # AND (PX4's check_home_not_within(5), on truth) it flew away from home
    d = Px4Tester(sitl).truth_distance_from_home(out["end_s"])
    assert d > 5.0, (d, out)
    record_property("figure", f"landed {d:.1f} m from home (truth; PX4 asks for more than 5 m)")
