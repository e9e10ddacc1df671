"""PX4's ``test/mavsdk_tests/test_multicopter_failsafe.cpp``, ported case for case with PX4's steps, criteria and
time limits (issue 22's conformance suite; one test per TEST_CASE, named after it), flown with MAVSDK through PX4's
tester (tests/sitl/px4_tester.py: its timeouts and sleeps in vehicle time, as PX4's ``poll_condition_with_timeout``
keeps them) at a speed factor.

Each case: set the height source (EKF2_HGT_REF) where the case names one, wait until ready, upload the square
mission (20 m legs at 10 m, RTL at the end), arm, then the tester's ``execute_mission_and_...``: SYS_FAILURE_EN 1,
start and wait for sequence 1, inject the failure; the continue cases require the mission to finish within 90 s;
the GPS cases descend blind. Last, disarmed within the case's timeout. Judged afterwards on the simulator's truth
too: the vehicle ended on the ground.
"""
from __future__ import annotations

import asyncio

import numpy as np
import pytest
from mavsdk.asyncio.plugins.failure import FailureType, FailureUnit

from tests.sitl.px4_tester import MissionOptions, Px4Tester, run_case
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0  # lockstep speed factor (PX4's tester keeps vehicle time)
BARO, GPS = 0, 1  # AutopilotTester::HeightSource as EKF2_HGT_REF
# case -> (height source or None, failure unit, failure type, the mission must finish, disarmed within [s])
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


def _body(case: str):
    source, unit, ftype, must_finish, disarmed_within_s = CASES[case]

    async def body(t: Px4Tester) -> dict:
        if source is not None:
            await t.set_height_source(source)
        await t.wait_until_ready()
        await t.prepare_square_mission(MissionOptions(rtl_at_end=True))
        await t.arm()
        out = await t.execute_mission_and_fail(unit, ftype, must_finish)
        t_wait = t.now_s()
        await t.wait_until_disarmed(disarmed_within_s)
        out["disarmed_s"] = t.now_s() - t_wait
        return out
    return body


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_failsafe(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria and time limits
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(run_case(sitl, _body(case), connect=True))
    sitl.stop()
    # AND in truth the vehicle ended on the ground (the mission's RTL, or the blind descent, touched down)
    cols, _ = read_csv(sitl.log_dir / "truth.csv")
    i = min(int(np.searchsorted(cols["time_us"], out["end_s"] * 1e6)), len(cols["time_us"]) - 1)
    assert cols["pos_d"][i] > -0.2, (cols["pos_d"][i], out)
    limit = CASES[case][4]
    done = f"mission finished {out['finished_s']:.0f} s after the failure (limit 90 s), " if "finished_s" in out else ""
    record_property("figure", f"{done}disarmed {out['disarmed_s']:.0f} s later (limit {limit:g} s; vehicle time)")
