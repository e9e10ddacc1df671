"""PX4's ``test/mavsdk_tests/test_multicopter_mission_do_jump.cpp`` (2026: "Fly Multicopter Mission with external
set-current onto a DO_JUMP item", a regression test for PX4's DO_JUMP "idle setpoint" hang), ported with PX4's
steps and limits (tests/sitl/px4_tester.py, timeouts in vehicle time), flown over MAVLink with MAVSDK's MissionRaw
at a speed factor, and judged on truth too: the mission lands at home.

PX4's steps: a mission of take-off, waypoints 100 m north and 100 m north-east at 15 m, DO_JUMP (item 3) back to
waypoint 1 once, a waypoint 100 m east, land at home; start it, wait until item 2, send one MISSION_SET_CURRENT
pointing at the DO_JUMP; the navigator must resolve the jump (not hang on it) and the vehicle disarm within 240 s.
"""
from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from tests.sitl.px4_tester import MissionOptions, Px4Tester, run_case
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0  # lockstep speed factor (PX4's tester keeps vehicle time)


async def _external_set_current_onto_do_jump(t: Px4Tester) -> dict:
    await t.wait_until_ready()
    jump_index = await t.prepare_multicopter_mission_with_do_jump(
        MissionOptions(leg_length_m=100.0, relative_altitude_m=15.0), jump_repeats=1)
    await t.arm()
    await t.start_mission_raw_and_wait_for_sequence(2)
    t_set = t.now_s()
    t.send_set_current_mission_item(jump_index)
    await t.wait_until_disarmed(240)
    return {"after_s": t.now_s() - t_set}


CASES = {"Fly Multicopter Mission with external set-current onto a DO_JUMP item": _external_set_current_onto_do_jump}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case], connect=True)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_mission_do_jump(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    # AND in truth the mission ended with its landing at home: on the ground within 1 m of it
    cols, _ = read_csv(sitl.log_dir / "truth.csv")
    i = min(int(np.searchsorted(cols["time_us"], out["end_s"] * 1e6)), len(cols["time_us"]) - 1)
    off = math.hypot(cols["pos_n"][i], cols["pos_e"][i])
    assert off <= 1.0 and cols["pos_d"][i] > -0.2, (off, cols["pos_d"][i], out)
    record_property("figure", f"disarmed {out['after_s']:.0f} s after the set-current (limit 240 s); landed "
                              f"{off:.2f} m from home (truth)")
