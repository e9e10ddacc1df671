"""PX4's ``test/mavsdk_tests/test_multicopter_contingency_geofence.py`` (2026), ported case for case with PX4's steps
and limits through its geofence tester (tests/sitl/px4_tester_geofence.py on px4_tester.py: timeouts in vehicle
time) at a lockstep speed factor, the distances judged on the simulator's truth (truth.csv) as PX4 judges them on
its ground truth. The contingency geofence: docs/geofence-contingency.md.

Ported: the pilot held at the margin of an inclusion rectangle (then a Go-to home flown, one into the margin
refused), a mission held at the margin of GF_MAX_HOR_DIST, the Return of GF_CONT_ACTION that lands at home, and
(from the earlier version of PX4's file) arming, a mission and a Go-to refused within the margin, and (from its
newest version) the pilot held at a contingency geofence *area* and landed at the emergency geofence. The area is
uploaded with its fence level in param3, the encoding of PX4's param3 version of test_fence_levels.py; the newest
PX4 marks an area with a fence-level item instead, whose command number is known to no source here.
"""
from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.telemetry import FlightMode

from tests.sitl.px4_tester import Local, MissionOptions, run_case
from tests.sitl.px4_tester_geofence import (
    ACTION_LAND,
    ACTION_RETURN,
    FenceKind,
    FenceShape,
    Px4TesterGeofence,
    rectangle,
)

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0  # lockstep speed factor (the tester keeps vehicle time)
HOME = Local(0.0, 0.0)
TAKEOFF_ALTITUDE_M = 10.0
MISSION_ALTITUDE_M = 15.0
# PX4's: "At 5 m/s the vehicle is past a limit by the time the 5 Hz check sees it, and then it has to brake."
OVERSHOOT_M = 20.0
# PX4's: "Between the estimate that triggers and the ground truth that is measured."
POSITION_TOLERANCE_M = 2.0


def _dist(pv, c: Local) -> float:
    return math.hypot(pv.position.north_m - c.north_m, pv.position.east_m - c.east_m)


async def _run(sitl, body) -> dict:
    """run_case with the geofence tester: connected, the case, closed whatever happens, every CHECK held."""
    return await run_case(sitl, body, connect=True, tester=Px4TesterGeofence)


async def pilot_is_held_at_contingency_geofence_margin(t: Px4TesterGeofence) -> dict:
    """A pilot flies north in Position mode towards a ±80 m rectangle with a 40 m margin: held within the margin,
    never at the fence; a Go-to home is flown although the vehicle is in the margin; one 10 m from the fence is
    refused and the vehicle stays at home."""
    await t.wait_until_ready()
    await t.store_home()
    await t.upload_inclusion_rectangle(-80.0, 80.0, -80.0, 80.0)
    margin_m = 40.0
    await t.set_param_float("GF_CONT_H_MARGIN", margin_m)
    await t.arm_and_take_off(TAKEOFF_ALTITUDE_M)

    t.start_tracking()
    t0 = t.now_s()
    await t.fly_in_position_mode_until_failsafe(FlightMode.HOLD)
    out = {"held_after_s": t.now_s() - t0}
    async with t.keep_manual_control_alive():
        await t.wait_until_speed_lower_than(1.0, 10.0)
        await t.check_flight_mode_for(FlightMode.HOLD, 0.5)
        clearance_m = t.current_fence_distance_m()
        out["clearance_at_rest_m"] = clearance_m
        assert 0.0 < clearance_m < margin_m, f"recovery started {clearance_m:.1f} m from the fence"
        await t.command_reposition(HOME, TAKEOFF_ALTITUDE_M)
        await t.wait_for_position_ned(lambda pv: _dist(pv, HOME) < 3.0, 30.0)
        # in the margin, 10 m from the fence: refused, so the vehicle stays at home
        out["refused_with"] = await t.check_reposition_rejected(Local(70.0, 0.0), TAKEOFF_ALTITUDE_M)
        out["stayed_within_m"] = await t.check_stays_within(HOME, 3.0, 5.0)
    closest_m = t.min_fence_distance_m()
    out["closest_m"] = closest_m
    assert margin_m - OVERSHOOT_M < closest_m < margin_m + POSITION_TOLERANCE_M, \
        f"came within {closest_m:.1f} m of the fence with a margin of {margin_m:g} m"
    out["figure"] = (f"held {closest_m:.1f} m from the fence (truth; margin 40 m, limit 20–42 m); Go-to home flown, "
                     f"one into the margin refused, stayed within {out['stayed_within_m']:.1f} m of home")
    return out


async def mission_is_held_at_contingency_geofence_home_distance(t: Px4TesterGeofence) -> dict:
    """GF_CONT_H_MARGIN 150 m, set once the mission flies, holds it 150 m before GF_MAX_HOR_DIST 300 m."""
    await t.wait_until_ready()
    await t.store_home()
    await t.set_param_float("GF_MAX_HOR_DIST", 300.0)
    await t.prepare_straight_mission(MissionOptions(leg_length_m=60.0, relative_altitude_m=MISSION_ALTITUDE_M))
    await t.arm()
    await t.start_and_wait_for_mission_sequence(1)
    # a mission that is being flown keeps its verdict, so the margin can be set behind it
    await t.set_param_float("GF_CONT_H_MARGIN", 150.0)
    at_set_m = t.home_distance_m()
    assert at_set_m < 120.0, "the margin was set too late"
    t.start_tracking()
    await t.wait_for_flight_mode(FlightMode.HOLD, 60.0)
    await t.check_flight_mode_for(FlightMode.HOLD, 10.0)  # the mission does not resume
    furthest_m = t.max_home_distance_m()
    assert 150.0 - POSITION_TOLERANCE_M < furthest_m < 150.0 + OVERSHOOT_M, f"went {furthest_m:.1f} m from home"
    return {"margin_set_at_m": at_set_m, "furthest_m": furthest_m,
            "figure": f"held {furthest_m:.1f} m from home (truth; margin 150 m inside GF_MAX_HOR_DIST 300 m, limit "
                      "148–170 m), still holding 10 s later"}


async def contingency_geofence_return_lands_at_home(t: Px4TesterGeofence) -> dict:
    """GF_CONT_ACTION Return: a mission that comes within 150 m of a ±300 m rectangle flies back from inside the
    margin and lands at home."""
    await t.wait_until_ready()
    await t.store_home()
    await t.set_param_int("GF_CONT_ACTION", ACTION_RETURN)
    await t.set_rtl_altitude(MISSION_ALTITUDE_M)
    await t.upload_inclusion_rectangle(-300.0, 300.0, -300.0, 300.0)
    await t.prepare_straight_mission(MissionOptions(leg_length_m=60.0, relative_altitude_m=MISSION_ALTITUDE_M))
    await t.arm()
    await t.start_and_wait_for_mission_sequence(1)
    await t.set_param_float("GF_CONT_H_MARGIN", 150.0)
    at_set_m = t.home_distance_m()
    assert at_set_m < 120.0, "the margin was set too late"
    t.start_tracking()
    await t.wait_for_flight_mode(FlightMode.RETURN_TO_LAUNCH, 60.0)
    t_rtl = t.now_s()
    await t.wait_until_disarmed(180.0)
    landed_after_s = t.now_s() - t_rtl
    t.check_home_within(5.0)
    closest_m = t.min_fence_distance_m()
    assert 150.0 - OVERSHOOT_M < closest_m < 150.0 + POSITION_TOLERANCE_M, \
        f"came within {closest_m:.1f} m of the fence with a margin of 150 m"
    home_m = t.home_distance_m()
    return {"margin_set_at_m": at_set_m, "closest_m": closest_m, "landed_after_s": landed_after_s,
            "home_error_m": home_m,
            "figure": f"closest to the fence {closest_m:.1f} m (truth; margin 150 m, limit 130–152 m); landed "
                      f"{home_m:.1f} m from home (limit 5 m) {landed_after_s:.0f} s after the Return began"}


async def contingency_geofence_refuses_arming_missions_and_targets(t: Px4TesterGeofence) -> dict:
    """Within the margin arming is denied, and a mission or a Go-to that leads there is refused (PX4's earlier
    version of the file)."""
    await t.wait_until_ready()
    await t.store_home()
    await t.upload_inclusion_rectangle(-30.0, 30.0, -30.0, 30.0)  # home 30 m from each edge
    await t.set_param_float("GF_CONT_H_MARGIN", 40.0)
    await t.sleep_for(2.0)
    await t.check_arming_is_denied()

    await t.set_param_float("GF_CONT_H_MARGIN", 10.0)
    await t.sleep_for(2.0)
    o = MissionOptions(relative_altitude_m=TAKEOFF_ALTITUDE_M)
    # 5 m from the northern edge: the mission is refused, so Mission mode cannot be armed
    await t.upload_mission_to(25.0, o)
    await t.select_mission_mode()
    await t.wait_for_flight_mode(FlightMode.MISSION, 5.0)
    await t.check_arming_is_denied()
    # 15 m from the northern edge
    await t.upload_mission_to(15.0, o)
    await t.arm()
    await t.execute_mission()
    # the vehicle holds at the last waypoint; a target within the margin leaves it there
    out = {"refused_with": await t.check_reposition_rejected(Local(25.0, 0.0), TAKEOFF_ALTITUDE_M)}
    out["stayed_within_m"] = await t.check_stays_within(Local(15.0, 0.0), 3.0, 8.0)
    await t.command_reposition(Local(-15.0, 0.0), TAKEOFF_ALTITUDE_M)
    await t.wait_for_position_ned(lambda pv: _dist(pv, Local(-15.0, 0.0)) < 2.0, 30.0)
    out["closest_m"] = t.current_fence_distance_m()
    out["figure"] = (f"arming denied within the margin and for a mission 5 m from the fence; a Go-to into the margin "
                     f"ignored ({out['refused_with']!r}), held within {out['stayed_within_m']:.1f} m; "
                     "one out of it flown")
    return out


async def pilot_is_held_at_contingency_geofence_area_and_lands_at_emergency_geofence(t: Px4TesterGeofence) -> dict:
    """A pilot flies out of a contingency geofence area 30 m inside the emergency geofence: held where it leaves the
    area, not at GF_CONT_H_MARGIN (which the area replaces); the pilot then flies on, is not held again, and
    GF_ACTION Land takes over at the emergency geofence of the same plan."""
    await t.wait_until_ready()
    await t.store_home()
    await t.set_param_int("GF_ACTION", ACTION_LAND)
    await t.set_param_float("COM_FAIL_ACT_T", 0.0)  # Land starts at the breach, without the default Hold before it
    await t.set_param_float("GF_CONT_H_MARGIN", 70.0)  # not used: 40 m closer to home than the area
    await t.upload_fence([
        FenceShape(FenceKind.POLYGON_INCLUSION, rectangle(-80.0, 80.0, -80.0, 80.0)),
        FenceShape(FenceKind.POLYGON_INCLUSION, rectangle(-50.0, 50.0, -50.0, 50.0), contingency=True)])
    await t.arm_and_take_off(TAKEOFF_ALTITUDE_M)

    t.start_tracking()
    await t.fly_in_position_mode_until_failsafe(FlightMode.HOLD)
    async with t.keep_manual_control_alive(), t.monitor_hold_position():
        await t.wait_until_speed_lower_than(1.0, 10.0)
    held_at_m = t.min_fence_distance_m()
    assert 30.0 - OVERSHOOT_M < held_at_m < 30.0 + POSITION_TOLERANCE_M, \
        f"held {held_at_m:.1f} m from the emergency geofence, with the area 30 m inside it"

    t.reset_tracking_extremes()
    await t.fly_in_position_mode_until_failsafe(FlightMode.LAND)
    async with t.keep_manual_control_alive():
        await t.wait_until_disarmed(60.0)
    closest_m = t.min_fence_distance_m()
    assert -OVERSHOOT_M < closest_m < POSITION_TOLERANCE_M, \
        f"Land took over {closest_m:.1f} m from the emergency geofence"
    return {"held_at_m": held_at_m, "closest_m": closest_m,
            "figure": f"held {held_at_m:.1f} m from the emergency geofence at the area 30 m inside it (truth; limit "
                      f"10–32 m); flown on, Land took over {closest_m:.1f} m from it (limit −20–2 m)"}


# the Hold monitor wants a second POSITION_TARGET_GLOBAL_INT within the braking (about 1 s of vehicle time); the
# stream is 10 Hz of wall-clock time, so this case flies at half the usual speed factor
SPEEDS = {"pilot is held at contingency geofence area and lands at emergency geofence": 2.0}

CASES = {
    "pilot is held at contingency geofence margin": pilot_is_held_at_contingency_geofence_margin,
    "mission is held at contingency geofence home distance": mission_is_held_at_contingency_geofence_home_distance,
    "contingency geofence return lands at home": contingency_geofence_return_lands_at_home,
    "contingency geofence refuses arming missions and targets":
        contingency_geofence_refuses_arming_missions_and_targets,
    "pilot is held at contingency geofence area and lands at emergency geofence":
        pilot_is_held_at_contingency_geofence_area_and_lands_at_emergency_geofence,
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_px4_multicopter_contingency_geofence(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria (on the truth) and time limits
    sitl = sitl_factory(speed=SPEEDS.get(case, SPEED))
    out = asyncio.run(_run(sitl, CASES[case]))
    sitl.stop()
    record_property("figure", out["figure"])
