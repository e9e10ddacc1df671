"""PX4's ``test/mavsdk_tests/test_multicopter_emergency_geofence.py`` (2026, the version with 7 cases), ported case for
case with PX4's steps and limits through its geofence tester (tests/sitl/px4_tester_geofence.py on px4_tester.py:
timeouts in vehicle time) at a lockstep speed factor, the distances judged on the simulator's truth (truth.csv) as
PX4 judges them on its ground truth, the Hold centre read from POSITION_TARGET_GLOBAL_INT as PX4's tester reads it.

The emergency geofence (GF_ACTION) acts after the breach, when the position estimate (GF_SOURCE 0) or the raw GNSS
position (GF_SOURCE 1) is outside the fence: a pilot who flies out is held (or landed, or returned) past the fence,
a Go-to sent from outside brings the vehicle back, a Go-to target outside the fence is accepted and ignored, a
mission whose leg crosses an exclusion is refused, and arming outside the fence is denied. PX4's events are this
vehicle's STATUSTEXTs, matched without regard to case ("failsafe warning: emergency geofence breach (…)", "Arming
denied: emergency geofence breach (…)").
"""
from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.telemetry import FlightMode

from tests.sitl.px4_tester import Local, MissionOptions, run_case
from tests.sitl.px4_tester_geofence import (
    ACTION_HOLD,
    ACTION_LAND,
    ACTION_RETURN,
    ACTION_WARNING,
    FenceKind,
    FenceShape,
    Px4TesterGeofence,
    rectangle,
)

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0  # lockstep speed factor (the tester keeps vehicle time)
HOME = Local(0.0, 0.0)
# PX4's: "Home is in the middle of a square inclusion fence, this far from each edge."
FENCE_DISTANCE_M = 80.0
INCLUSION = rectangle(-FENCE_DISTANCE_M, FENCE_DISTANCE_M, -FENCE_DISTANCE_M, FENCE_DISTANCE_M)
TAKEOFF_ALTITUDE_M = 20.0
# PX4's: "Past the fence by the time the 5 Hz breach check sees it, and then braking."
OVERSHOOT_M = 20.0
# PX4's: "Between the estimate that triggers and the ground truth that is measured."
POSITION_TOLERANCE_M = 2.0
GF_SOURCE_GNSS = 1  # GF_SOURCE: check the raw GNSS position instead of the estimate


def _dist(pv, c: Local) -> float:
    return math.hypot(pv.position.north_m - c.north_m, pv.position.east_m - c.east_m)


async def _run(sitl, body) -> dict:
    """run_case with the geofence tester: connected, the case, closed whatever happens, every CHECK held."""
    return await run_case(sitl, body, connect=True, tester=Px4TesterGeofence)


async def prepare(t: Px4TesterGeofence, action: int) -> None:
    await t.wait_until_ready()
    await t.store_home()
    await t.set_param_int("GF_ACTION", action)
    # PX4's: "Return and Land start at the breach, without the default 5 s Hold before them."
    await t.set_param_float("COM_FAIL_ACT_T", 0.0)


async def upload_inclusion(t: Px4TesterGeofence) -> None:
    await t.upload_fence([FenceShape(FenceKind.POLYGON_INCLUSION, vertices=INCLUSION)])


async def take_off(t: Px4TesterGeofence, altitude_m: float = TAKEOFF_ALTITUDE_M) -> None:
    await t.arm_and_take_off(altitude_m)
    t.start_tracking()


def check_acted_at_the_fence(t: Px4TesterGeofence) -> float:
    """PX4's: "Call it once the vehicle stopped, so that the overshoot counts." The closest to the fence [m]."""
    closest_m = t.min_fence_distance_m()
    assert -OVERSHOOT_M < closest_m < POSITION_TOLERANCE_M, \
        f"closest to the fence {closest_m:.1f} m (truth), expected at the fence (−20…2 m)"
    return closest_m


async def breach_recover_and_breach_again(t: Px4TesterGeofence, action: int, mode: FlightMode) -> dict:
    """A pilot flies out of the fence and GF_ACTION takes over; a Go-to sent while the vehicle is still outside
    brings it back, and crossing back in does not replace the Go-to target; then the pilot flies out again until
    GF_ACTION takes over again."""
    await prepare(t, action)
    await upload_inclusion(t)
    await take_off(t)
    await t.fly_in_position_mode_until_failsafe(mode)
    await t.recover_with_reposition(HOME, TAKEOFF_ALTITUDE_M)
    out = {"first_closest_m": check_acted_at_the_fence(t)}
    t.reset_tracking_extremes()
    # PX4's: "The Go-to can turn the vehicle, so it may fly out across another edge of the square."
    await t.fly_in_position_mode_until_failsafe(mode)
    return out


async def emergency_geofence_holds_again_after_a_goto_recovery(t: Px4TesterGeofence) -> dict:
    """The second Hold is where the vehicle crossed the fence again, not at the Go-to target."""
    out = await breach_recover_and_breach_again(t, ACTION_HOLD, FlightMode.HOLD)
    async with t.keep_manual_control_alive(), t.monitor_hold_position() as center:
        await t.sleep_for(3.0)
    out["closest_m"] = check_acted_at_the_fence(t)
    held_at_m = t.fence_distance_m(*center)
    out["held_at_m"] = held_at_m
    assert held_at_m < POSITION_TOLERANCE_M, f"held {held_at_m:.1f} m inside the fence"
    out["figure"] = (f"first Hold closest {out['first_closest_m']:.1f} m, after the Go-to home second Hold closest "
                     f"{out['closest_m']:.1f} m to the fence (truth; limit −20…2 m), Hold centre clearance "
                     f"{held_at_m:.1f} m (limit < 2 m)")
    return out


async def emergency_geofence_lands_again_after_a_goto_recovery(t: Px4TesterGeofence) -> dict:
    """The second Land ends outside the fence, where the breach denies arming."""
    out = await breach_recover_and_breach_again(t, ACTION_LAND, FlightMode.LAND)
    async with t.keep_manual_control_alive():
        await t.wait_until_disarmed(90.0)
    out["closest_m"] = check_acted_at_the_fence(t)
    landed_at_m = t.current_fence_distance_m()
    out["landed_at_m"] = landed_at_m
    assert landed_at_m < 0.0, f"landed {landed_at_m:.1f} m inside the fence"

    # PX4's: "Unlike Position mode, Hold arms without manual control, which is no longer sent."
    await t.hold()
    await t.wait_for_flight_mode(FlightMode.HOLD, 5.0)
    with t.observe_event("Arming denied", "Emergency geofence breach") as denied:
        await t.check_arming_is_denied()
        assert await t.poll_condition_with_timeout(denied.is_set, 5.0), \
            "arming was not denied for the emergency geofence breach"
    out["figure"] = (f"first Land closest {out['first_closest_m']:.1f} m, second {out['closest_m']:.1f} m to the "
                     f"fence (truth; limit −20…2 m), landed {landed_at_m:.1f} m (outside, limit < 0); arming denied: "
                     f"\"{denied.text}\"")
    return out


async def emergency_geofence_home_distance_triggers_return(t: Px4TesterGeofence) -> dict:
    """Flying beyond GF_MAX_HOR_DIST triggers Return, which lands at home."""
    await prepare(t, ACTION_RETURN)
    await t.set_param_float("GF_MAX_HOR_DIST", FENCE_DISTANCE_M)
    await t.set_rtl_altitude(TAKEOFF_ALTITUDE_M)
    await take_off(t)
    await t.fly_in_position_mode_until_failsafe(FlightMode.RETURN_TO_LAUNCH)
    async with t.keep_manual_control_alive():
        await t.wait_until_disarmed(90.0)
    t.check_home_within(5.0)
    home_m = t.home_distance_m()
    furthest_m = t.max_home_distance_m()
    assert FENCE_DISTANCE_M - POSITION_TOLERANCE_M < furthest_m < FENCE_DISTANCE_M + OVERSHOOT_M, \
        f"went {furthest_m:.1f} m from home with a limit of {FENCE_DISTANCE_M:g} m"
    return {"furthest_m": furthest_m, "home_error_m": home_m,
            "figure": f"went {furthest_m:.1f} m from home (truth; GF_MAX_HOR_DIST 80 m, limit 78–100 m), Return "
                      f"landed {home_m:.1f} m from home (limit 5 m)"}


async def emergency_geofence_altitude_triggers_hold(t: Px4TesterGeofence) -> dict:
    """Climbing through GF_MAX_VER_DIST holds the vehicle at that altitude, still above home."""
    await prepare(t, ACTION_HOLD)
    max_altitude_m = 20.0
    await t.set_param_float("GF_MAX_VER_DIST", max_altitude_m)
    # PX4's: "Take off below the limit and climb through it."
    await take_off(t, max_altitude_m - 10.0)
    await t.fly_in_position_mode_until_failsafe(FlightMode.HOLD, forward=0.0, throttle=0.8, timeout_s=30.0)
    async with t.keep_manual_control_alive(), t.monitor_hold_position():
        worst_m = await t.check_holds_altitude(max_altitude_m, 5.0, 5.0)
    t.check_home_within(5.0)
    home_m = t.home_distance_m()
    return {"worst_altitude_error_m": worst_m, "home_m": home_m,
            "figure": f"held within {worst_m:.1f} m of GF_MAX_VER_DIST 20 m (estimate; limit 5 m) for 5 s, one Hold "
                      f"centre; {home_m:.1f} m from home (truth; limit 5 m)"}


async def emergency_exclusion_circle_triggers_hold_with_gnss_source(t: Px4TesterGeofence) -> dict:
    """With GF_SOURCE GNSS, flying into an exclusion circle holds the vehicle at its edge (PX4's: estimate and GNSS
    agree in simulation, so this only shows that the GNSS source works in the full system)."""
    await prepare(t, ACTION_HOLD)
    await t.set_param_int("GF_SOURCE", GF_SOURCE_GNSS)
    # PX4's: "The southern edge of the circle is FENCE_DISTANCE_M north of Home."
    radius_m = 30.0
    await t.upload_fence([FenceShape(FenceKind.CIRCLE_EXCLUSION, center=(FENCE_DISTANCE_M + radius_m, 0.0),
                                     radius_m=radius_m)])
    await take_off(t)
    await t.fly_in_position_mode_until_failsafe(FlightMode.HOLD)
    async with t.keep_manual_control_alive(), t.monitor_hold_position():
        await t.sleep_for(3.0)
    closest_m = check_acted_at_the_fence(t)
    return {"closest_m": closest_m,
            "figure": f"held at the exclusion circle: closest {closest_m:.1f} m to it (truth; limit −20…2 m), one "
                      "Hold centre for 3 s"}


async def emergency_geofence_warning_keeps_position_mode(t: Px4TesterGeofence) -> dict:
    """With GF_ACTION Warning a breach is reported, and the pilot keeps flying in Position mode."""
    await prepare(t, ACTION_WARNING)
    await upload_inclusion(t)
    await take_off(t)
    with t.observe_event("Failsafe warning", "Emergency geofence breach") as warning:
        async def reported_and_outside() -> bool:
            return warning.is_set() and t.current_fence_distance_m() < -POSITION_TOLERANCE_M
        await t.fly_in_position_mode_until(reported_and_outside)
    outside_m = t.current_fence_distance_m()
    async with t.keep_manual_control_alive():
        await t.check_flight_mode_for(FlightMode.POSCTL, 2.0)
    return {"outside_m": outside_m,
            "figure": f"\"{warning.text}\", still in Position mode {-outside_m:.1f} m outside the fence (truth) and "
                      "2 s later"}


async def emergency_geofence_refuses_missions_and_targets_it_would_breach(t: Px4TesterGeofence) -> dict:
    """A mission leg across an exclusion is refused, although both of its waypoints are allowed; a Go-to into the
    exclusion or out of the inclusion is ignored (accepted, the Hold centre unchanged), one elsewhere is flown."""
    await prepare(t, ACTION_HOLD)
    # PX4's: "A 20 m square exclusion across the line north of Home, from 20 m to 40 m."
    exclusion = rectangle(20.0, 40.0, -10.0, 10.0)
    await t.upload_fence([FenceShape(FenceKind.POLYGON_INCLUSION, vertices=INCLUSION),
                          FenceShape(FenceKind.POLYGON_EXCLUSION, vertices=exclusion)])
    o = MissionOptions(relative_altitude_m=TAKEOFF_ALTITUDE_M)

    # beyond the exclusion: the leg from home crosses it
    await t.upload_mission_to(50.0, o, from_home=True)
    await t.select_mission_mode()
    await t.wait_for_flight_mode(FlightMode.MISSION, 5.0)
    await t.check_arming_is_denied()

    # short of the exclusion
    last_waypoint = Local(15.0, 0.0)
    await t.upload_mission_to(last_waypoint.north_m, o, from_home=True)
    await t.arm()
    await t.execute_mission()
    await t.wait_for_flight_mode(FlightMode.HOLD, 5.0)
    with t.observe_event("Reposition is outside geofence") as ignored:
        async with t.monitor_hold_position(expected_center=last_waypoint):
            # into the exclusion, and out of the inclusion
            for target in (Local(30.0, 0.0), Local(FENCE_DISTANCE_M + 20.0, 0.0)):
                await t.command_reposition(target, TAKEOFF_ALTITUDE_M)
                # PX4's: "Long enough for an accepted target to show in the monitored Hold position."
                await t.sleep_for(2.0)

    allowed_target = Local(-15.0, 0.0)
    await t.command_reposition(allowed_target, TAKEOFF_ALTITUDE_M)
    async with t.monitor_hold_position(expected_center=allowed_target):
        await t.wait_for_position_ned(lambda pv: _dist(pv, allowed_target) < 3.0, 30.0)
    said = "; ".join(f"\"{x}\"" for x in ignored.texts)
    return {"ignored_texts": ignored.texts,
            "figure": "a mission across the exclusion refused (arming denied), one short of it flown; Go-tos into the "
                      "exclusion and out of the inclusion accepted and ignored (Hold centre unchanged"
                      + (f"; {said}" if said else "") + "); one to (−15, 0) flown"}


CASES = {
    "emergency geofence holds again after a goto recovery": emergency_geofence_holds_again_after_a_goto_recovery,
    "emergency geofence lands again after a goto recovery": emergency_geofence_lands_again_after_a_goto_recovery,
    "emergency geofence home distance triggers return": emergency_geofence_home_distance_triggers_return,
    "emergency geofence altitude triggers hold": emergency_geofence_altitude_triggers_hold,
    "emergency exclusion circle triggers hold with gnss source":
        emergency_exclusion_circle_triggers_hold_with_gnss_source,
    "emergency geofence warning keeps position mode": emergency_geofence_warning_keeps_position_mode,
    "emergency geofence refuses missions and targets it would breach":
        emergency_geofence_refuses_missions_and_targets_it_would_breach,
}


# PX4's two 2026 files disagree: these cases expect a Go-to (DO_REPOSITION, change mode) to fly in Hold (MAVSDK
# HOLD), test_multicopter_goto.cpp expects PX4's multicopter Goto mode (AUTO sub-mode 21, MAVSDK UNKNOWN), which is
# what this vehicle flies (and what the issue asked for). Strict: they fail at that wait every time.
GOTO_NOT_HOLD = pytest.mark.xfail(strict=True, reason=(
    "a Go-to flies in PX4's multicopter Goto mode (AUTO 21, as test_multicopter_goto.cpp requires), where this "
    "case waits for Hold"))
KNOWN = {"emergency geofence holds again after a goto recovery": GOTO_NOT_HOLD,
         "emergency geofence lands again after a goto recovery": GOTO_NOT_HOLD,
         "emergency geofence refuses missions and targets it would breach": GOTO_NOT_HOLD}


@pytest.mark.parametrize("case", [pytest.param(c, marks=KNOWN[c]) if c in KNOWN else c for c in CASES],
                         ids=list(CASES))
def test_px4_multicopter_emergency_geofence(sitl_factory, record_property, case):
    # GIVEN a fresh SITL WHEN PX4's case is flown THEN it meets PX4's criteria (on the truth) and time limits
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(_run(sitl, CASES[case]))
    sitl.stop()
    record_property("figure", out["figure"])
