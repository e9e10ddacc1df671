"""PX4's ``test/mavsdk_tests/test_multicopter_goto.cpp`` (the multicopter Goto mode, 2026), ported case for case with
PX4's steps, criteria and limits (tests/sitl/px4_tester.py: PX4's tester, timeouts in vehicle time), one test per
TEST_CASE named after it, flown over MAVLink with MAVSDK at a speed factor; afterwards judged on the simulator's
truth as well (truth.csv): where PX4 checks the vehicle's own position, the true one must meet the same figure
within the GPS error of the run (0.5 m)."""
from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from tests.sitl.px4_tester import (
    PX4_CUSTOM_MAIN_MODE_AUTO,
    PX4_CUSTOM_SUB_MODE_AUTO_LOITER,
    PX4_CUSTOM_SUB_MODE_GOTO,
    Local,
    Px4Tester,
    run_case,
)
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0  # lockstep speed factor (PX4's tester keeps vehicle time, so its limits hold at any factor)
TAKEOFF_ALT_M = 10.0  # kTakeoffAltitude
GPS_ERR_M = 0.5  # [m] the run's GPS error budget between estimate and truth


async def _arm_takeoff_hold(t: Px4Tester) -> None:
    await t.connect()
    await t.wait_until_ready()
    await t.store_home()
    await t.set_takeoff_altitude(TAKEOFF_ALT_M)
    await t.sleep_for(1.0)
    await t.arm()
    await t.takeoff()
    await t.wait_until_hovering()
    await t.wait_until_altitude(TAKEOFF_ALT_M, 15.0, 0.5)
    await t.sleep_for(2.0)  # let the takeoff overshoot settle


async def _reposition_flies_to_and_holds(t: Px4Tester) -> dict:
    await _arm_takeoff_hold(t)
    target = Local(50.0, 0.0)
    await t.command_reposition(target, TAKEOFF_ALT_M)
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_GOTO, 5.0)
    await t.wait_until_reaches(target, 2.0, 60.0)
    t0 = t.now_s()
    worst = await t.check_stays_within(target, 2.0, 10.0)
    return {"hold_window_s": (t0, t.now_s()), "worst_m": worst}


async def _pause_switches_to_hold(t: Px4Tester) -> dict:
    await _arm_takeoff_hold(t)
    hold_position = await t.current_local_position()
    far_target = Local(200.0, 0.0)  # far enough that the vehicle is still well short of it when we pause
    await t.command_reposition(far_target, TAKEOFF_ALT_M)
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_GOTO, 5.0)
    await t.sleep_for(3.0)  # fly toward it, but nowhere near reaching it
    pause_position = await t.current_local_position()
    await t.command_hold_here()
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER, 5.0)
    # brakes and holds near the pause point, never flies back toward the Hold point it left
    dist_at_pause = math.hypot(pause_position.north_m - hold_position.north_m,
                               pause_position.east_m - hold_position.east_m)
    nearest = await t.check_never_reaches(hold_position, dist_at_pause - 2.0, 10.0)
    farthest = await t.check_stays_within(pause_position, 15.0, 5.0)
    return {"dist_at_pause_m": dist_at_pause, "nearest_old_m": nearest, "farthest_from_pause_m": farthest}


async def _in_place_reposition_stays_in_hold(t: Px4Tester) -> dict:
    await _arm_takeoff_hold(t)
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER, 5.0)
    target = Local(30.0, 0.0)
    await t.command_reposition(target, TAKEOFF_ALT_M, change_mode=False)
    await t.wait_until_reaches(target, 2.0, 60.0)
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER, 1.0)
    return {"reached_at_s": t.now_s()}


async def _speed_change_is_applied(t: Px4Tester) -> dict:
    await _arm_takeoff_hold(t)
    await t.command_reposition(Local(200.0, 0.0), TAKEOFF_ALT_M)
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_GOTO, 5.0)
    await t.sleep_for(5.0)  # accelerate to the default cruise speed
    slow = 2.0  # DO_CHANGE_SPEED: stays in Goto and slows down to the new limit
    await t.change_speed(slow)
    await t.sleep_for(4.0)  # decelerate
    t0 = t.now_s()
    fastest = await t.check_max_horizontal_speed(slow + 0.5, 5.0)
    await t.wait_until_nav_state(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_GOTO, 1.0)
    return {"slow_window_s": (t0, t.now_s()), "fastest_m_s": fastest}


CASES = {
    "Goto: reposition on a multicopter flies to and holds at the target": _reposition_flies_to_and_holds,
    "Goto: pausing mid-reposition switches to Hold near the pause point": _pause_switches_to_hold,
    "Goto: in-place reposition while already in Hold stays in Hold and flies there": _in_place_reposition_stays_in_hold,
    "Goto: speed change while flying is applied": _speed_change_is_applied,
}


FIGURES = {  # the case's figure for docs/conformance.md (scripts/gen_conformance.py)
    "Goto: reposition on a multicopter flies to and holds at the target":
        lambda o: f"held within {o['worst_m']:.2f} m of the target for 10 s (limit 2 m)",
    "Goto: pausing mid-reposition switches to Hold near the pause point":
        lambda o: f"Hold; {o['farthest_from_pause_m']:.1f} m at most from the pause point (limit 15 m), never nearer "
                  f"than {o['nearest_old_m']:.1f} m to the old hold point (limit {o['dist_at_pause_m'] - 2.0:.1f} m)",
    "Goto: in-place reposition while already in Hold stays in Hold and flies there":
        lambda o: "reached within 2 m, still Hold",
    "Goto: speed change while flying is applied":
        lambda o: f"{o['fastest_m_s']:.2f} m/s at most after DO_CHANGE_SPEED 2 m/s (limit 2.5 m/s), still Goto",
}


async def _run(sitl, case) -> dict:
    return await run_case(sitl, CASES[case])


def _truth(sitl, t0_s: float, t1_s: float):
    cols, _ = read_csv(sitl.log_dir / "truth.csv")
    w = (cols["time_us"] >= t0_s * 1e6) & (cols["time_us"] <= t1_s * 1e6)
    return cols, w


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_goto(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria (its CHECKs and REQUIREs)
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, case))
    sitl.stop()
    record_property("figure", FIGURES[case](out))
    # AND the simulator's truth agrees within the GPS error
    if "hold_window_s" in out:
        cols, w = _truth(sitl, *out["hold_window_s"])
        d = np.hypot(cols["pos_n"][w] - 50.0, cols["pos_e"][w])
        assert w.sum() > 100 and d.max() <= 2.0 + GPS_ERR_M, (d.max(), out)
    if "slow_window_s" in out:
        cols, w = _truth(sitl, *out["slow_window_s"])
        v = np.hypot(cols["vel_n"][w], cols["vel_e"][w])
        assert w.sum() > 100 and v.max() <= 2.5, (v.max(), out)
