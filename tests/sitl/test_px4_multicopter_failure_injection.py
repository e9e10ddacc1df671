"""PX4's ``test/mavsdk_tests/test_multicopter_failure_injection.py``: the case that applies to a trirotor,
``test_reject_mid_air_when_disabled``, ported with PX4's steps and limits (tests/sitl/px4_tester.py, timeouts in
vehicle time) and flown with MAVSDK at a speed factor. The motor-failure cases need a hexarotor (a trirotor that
loses one of its three rotors cannot fly); the IMU cases inject a DRIFT type MAVSDK lacks (docs/conformance.md)."""
from __future__ import annotations

import asyncio

import pytest
from mavsdk.asyncio.plugins.failure import FailureResult, FailureType, FailureUnit

from tests.sitl.px4_tester import Px4Tester, run_case

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0


async def test_reject_mid_air_when_disabled(t: Px4Tester) -> dict:
    await t.wait_until_ready()
    await t.set_param_int("SYS_FAILURE_EN", 0)
    await t.arm()
    await t.takeoff()
    await t.wait_until_hovering()
    result = await t.inject_failure(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1)
    assert result == FailureResult.DISABLED, f"failure injection returned {result}, expected DISABLED"
    await t.execute_rtl()
    await t.wait_until_disarmed(180)
    return {"result": result.name}


test_reject_mid_air_when_disabled.__test__ = False  # PX4's test body, run by the test below
CASES = {"test_reject_mid_air_when_disabled": test_reject_mid_air_when_disabled}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case], connect=True)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_failure_injection(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    record_property("figure", f"motor failure answered {out['result']} with SYS_FAILURE_EN 0; RTL landed")
