"""PX4's ``test/mavsdk_tests/test_multicopter_offboard.cpp`` (its newest version: 0.75 m acceptance, 20 s a goto),
ported with PX4's steps and limits (tests/sitl/px4_tester.py, timeouts in vehicle time), one test per TEST_CASE
named after it, flown over MAVLink with MAVSDK at a speed factor. PX4's home checks read the ground truth: here the
simulator's truth.csv after the flight."""
from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.offboard import Attitude, PositionNedYaw

from tests.sitl.px4_tester import Px4Tester, run_case

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0
ACCEPTANCE_M = 0.75  # acceptance_radius
RCL_EXCEPT_OFFBOARD = 2  # RcLossException::Offboard (bit 2)
TAKEOFF = PositionNedYaw(0.0, 0.0, -2.0, 0.0)


async def _takeoff_and_land(t: Px4Tester) -> dict:
    await t.wait_until_ready()
    await t.store_home()
    await t.set_rc_loss_exception(RCL_EXCEPT_OFFBOARD)
    await t.arm()
    await t.offboard_goto(TAKEOFF, ACCEPTANCE_M, 90.0)
    await t.offboard_land()
    await t.wait_until_disarmed(120.0)
    return {"home_within_m": 3.0}


async def _position_control(t: Px4Tester) -> dict:
    sp1 = PositionNedYaw(0.0, 5.0, -2.0, 180.0)
    sp2 = PositionNedYaw(5.0, 5.0, -4.0, 180.0)
    sp3 = PositionNedYaw(5.0, 0.0, -4.0, 90.0)
    await t.wait_until_ready()
    await t.store_home()
    await t.set_rc_loss_exception(RCL_EXCEPT_OFFBOARD)
    await t.arm()
    goto_timeout_s = 20.0
    for sp in (TAKEOFF, sp1, sp2, sp3, TAKEOFF):
        await t.offboard_goto(sp, ACCEPTANCE_M, goto_timeout_s)
    await t.offboard_land()
    await t.wait_until_disarmed(120.0)
    return {"home_within_m": 5.0}


async def _attitude_control(t: Px4Tester) -> dict:
    """fly_forward_in_offboard_attitude: climb on thrust 0.8 until the GPS ellipsoid altitude is 10 m up, pitch
    −20° for 3 s (then roll and pitch within 5° of the setpoint), descend on thrust 0.4 for 6 s, thrust 0."""
    await t.sleep_for(5.0)  # PX4: no estimator to wait for in its run of this case; waits for MAVSDK's params
    await t.set_rc_loss_exception(RCL_EXCEPT_OFFBOARD)

    async def level() -> bool:
        gps, e = await t.tel.raw_gps(), await t.tel.attitude_euler()
        return gps.absolute_altitude_m == gps.absolute_altitude_m and gps.altitude_ellipsoid_m > 0.0 \
            and abs(e.roll_deg) < 5.0 and abs(e.pitch_deg) < 5.0
    await t.poll(level, 20.0, "GPS altitude and a level attitude")  # a CHECK in PX4; the case cannot go on without
    start_alt = (await t.tel.raw_gps()).altitude_ellipsoid_m
    att = Attitude(0.0, 0.0, 0.0, 0.0)
    await t.offboard.set_attitude(att)
    await t._start_offboard_with_retry(lambda: t.offboard.set_attitude(att))

    async def armable() -> bool:
        return (await t.tel.health()).is_armable
    await t.poll(armable, 20.0, "armable")
    await t.arm()
    att = Attitude(0.0, 0.0, 0.0, 0.8)
    end = t.now_s() + 60.0  # PX4's climb loop has no limit; a minute of vehicle time is far beyond its need
    while (await t.tel.raw_gps()).altitude_ellipsoid_m - start_alt < 10.0:
        assert t.now_s() < end, "did not climb 10 m on thrust 0.8 within 60 s"
        await t.offboard.set_attitude(att)
        await t.sleep_for(0.02)
    att = Attitude(0.0, -20.0, 0.0, 0.8)
    for _ in range(150):
        await t.offboard.set_attitude(att)
        await t.sleep_for(0.02)
    e = await t.tel.attitude_euler()
    t.check(abs(0.0 - e.roll_deg) < 5.0, f"roll {e.roll_deg:.1f} deg, setpoint 0")
    t.check(abs(-20.0 - e.pitch_deg) < 5.0, f"pitch {e.pitch_deg:.1f} deg, setpoint -20")
    att = Attitude(0.0, 0.0, 0.0, 0.4)
    for _ in range(300):
        await t.offboard.set_attitude(att)
        await t.sleep_for(0.02)
    await t.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))
    await t.wait_until_disarmed(120.0)
    return {"roll_deg": e.roll_deg, "pitch_deg": e.pitch_deg}


CASES = {
    "Offboard takeoff and land": _takeoff_and_land,
    "Offboard position control": _position_control,
    "Offboard attitude control": _attitude_control,
}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case], connect=True)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_offboard(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    t = Px4Tester(sitl)
    # AND (PX4's check_home_within, on truth) it landed near home
    d = t.truth_distance_from_home(out["end_s"])
    if "home_within_m" in out:
        assert d < out["home_within_m"], (d, out)
        record_property("figure", f"landed {d:.2f} m from home (truth; limit {out['home_within_m']:g} m)")
    else:
        record_property("figure", f"roll {out['roll_deg']:.1f}°, pitch {out['pitch_deg']:.1f}° at −20° (limit ±5°)")
    assert math.isfinite(d)
