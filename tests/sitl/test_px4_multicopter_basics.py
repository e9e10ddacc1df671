"""PX4's ``test/mavsdk_tests/test_multicopter_basics.cpp`` ("Takeoff and hold position"), ported with PX4's steps
and limits (tests/sitl/px4_tester.py, timeouts in vehicle time) and flown over MAVLink with MAVSDK at a speed
factor. PX4's limit is 0.25 m of altitude deviation over the 60 s hold, on the vehicle's own position, measured
from where it was when the check began (just after it came within 0.35 m of 10 m); the true altitude (truth.csv)
must stay within the same 0.25 m of 10 m. Issue 22 asks for a margin: within 0.15 m on the vehicle's position
(asserted here on this suite's seed, and over seeds 0..5 in process: tests/integration/test_takeoff_hold_inprocess.py;
the altitude loop's drag feed-forward took the worst of 20 seeds from 0.18 m to 0.13 m, docs/model.md §6.3)."""
from __future__ import annotations

import asyncio

import numpy as np
import pytest

from tests.sitl.px4_tester import Px4Tester, run_case
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0
TAKEOFF_ALT_M, ALT_TOL_M, DELAY_S = 10.0, 0.25, 60.0  # PX4's takeoff_altitude, altitude_tolerance, delay_seconds
MARGIN_M = 0.15  # issue 22: PX4's limit with a margin


async def _takeoff_and_hold(t: Px4Tester) -> dict:
    await t.connect()
    await t.wait_until_ready()
    await t.set_takeoff_altitude(TAKEOFF_ALT_M)
    await t.store_home()
    await t.sleep_for(1.0)  # "necessary for the takeoff altitude to be applied properly"
    await t.arm()
    await t.takeoff()
    await t.wait_until_hovering()
    await t.wait_until_altitude(TAKEOFF_ALT_M, 30.0, ALT_TOL_M + 0.1)
    t0 = t.now_s()
    stop = await t.start_checking_altitude(ALT_TOL_M)
    await t.sleep_for(DELAY_S)
    return {"worst_m": stop(), "window_s": (t0, t.now_s())}


async def _run(sitl, case: str = "Takeoff and hold position") -> dict:
    return await run_case(sitl, CASES[case])


CASES = {"Takeoff and hold position": _takeoff_and_hold}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_basics(sitl_factory, record_property, case):
    # GIVEN a fresh SITL (default wind and sensor noise) WHEN PX4's "Takeoff and hold position" is flown
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    record_property("figure", f"altitude within {out['worst_m']:.2f} m over 60 s (limit 0.25 m; margin 0.15 m)")
    # THEN PX4's CHECKs held (0.25 m: Px4Tester.finish), with issue 22's margin
    assert out["worst_m"] <= MARGIN_M, out
    # AND in truth the altitude stayed within 0.25 m of 10 m over the window
    cols, _ = read_csv(sitl.log_dir / "truth.csv")
    t0, t1 = out["window_s"]
    w = (cols["time_us"] >= t0 * 1e6) & (cols["time_us"] <= t1 * 1e6)
    assert w.sum() > 1000 and np.abs(-cols["pos_d"][w] - TAKEOFF_ALT_M).max() <= ALT_TOL_M, out
