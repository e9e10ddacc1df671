"""Commander (pure): the mode requirements table, arming, failsafe actions, auto-disarm; the land detector; all
with injected time (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest

from autopilot.commander.commander import Commander, CommanderParams
from autopilot.commander.land_detector import LandDetector, LandDetectorParams
from autopilot.commander.modes import ModeInputs, refusal
from autopilot.core.cycle import EstimatorHealth, FailsafeDecision, VehicleEstimate
from autopilot.core.topics import Mode
from autopilot.core.types import FailsafeAction

OK = EstimatorHealth(True, True, True, True, True, True, True)
READY = ModeInputs(armed=True, landed=False, attitude_ok=True, height_ok=True, position_ok=True, home=True,
                   mission=True, offboard=True, offboard_position=True, manual=True, terminated=False)


def est(t_us: int, h: float = 0.0, climb: float = 0.0) -> VehicleEstimate:
    return VehicleEstimate(t_us, (0.0, 0.0, -h), (0.0, 0.0, -climb), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                           (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 47.0, 8.0, 488.0, OK)


def texts(c: Commander) -> list[str]:
    """The commander's events for people, without their severities."""
    return [t for _, t in c.events.pending()]


@pytest.mark.parametrize("requested,change,refused", [
    (Mode.HOLD, {}, ""),
    (Mode.HOLD, {"position_ok": False}, "no position estimate"),
    (Mode.TAKEOFF, {"armed": False}, "vehicle is disarmed"),
    (Mode.MISSION, {"mission": False}, "no mission uploaded"),
    (Mode.RTL, {"home": False}, "no home position"),
    (Mode.OFFBOARD, {"offboard": False}, "no offboard setpoint stream"),
    (Mode.OFFBOARD, {"position_ok": False, "offboard_position": False}, ""),  # attitude offboard needs no position
    (Mode.OFFBOARD, {"position_ok": False}, "no position estimate"),
    (Mode.POSCTL, {"manual": False}, "no manual control input"),
    (Mode.STABILIZED, {"position_ok": False, "height_ok": False}, ""),
    (Mode.LAND, {"position_ok": False, "height_ok": False, "attitude_ok": False}, ""),  # always allowed
    (Mode.STABILIZED, {"throttle_low": True}, "throttle stick below COM_MAN_THR_MIN"),  # would drop it
    (Mode.STABILIZED, {"throttle_low": True, "landed": True}, ""),  # on the ground a low stick is just idle
    (Mode.ALTCTL, {"throttle_low": True}, ""),  # the stick is a climb rate there, not thrust
    (Mode.TERMINATION, {}, "DO_FLIGHTTERMINATION"),
    (Mode.HOLD, {"terminated": True}, "flight terminated"),
])
def test_mode_requirements_table(requested, change, refused):
    # GIVEN the inputs WHEN a mode is requested THEN it is refused with the named reason, or accepted
    why = refusal(Mode.HOLD, requested, READY._replace(**change))
    assert (refused in why and why) if refused else why == ""


def test_arming_refused_with_reasons_then_accepted():
    c = Commander()
    assert c.arm(0, ["battery low: 10% < 20%"]) == "Arming denied: battery low: 10% < 20%" and not c.armed
    assert c.arm(0, []) == "" and c.armed


def test_auto_disarm_without_takeoff_after_the_configured_time():
    # GIVEN an armed vehicle on the ground, COM_DISARM_PRFLT = 10 s
    c = Commander(CommanderParams(disarm_no_takeoff_s=10.0))
    c.arm(0, [])
    on_ground = READY._replace(landed=True)
    # WHEN no takeoff follows THEN it is still armed at 9.99 s and disarmed at 10 s
    c.update(9_990_000, on_ground)
    assert c.armed
    c.update(10_000_000, on_ground)
    assert not c.armed and "auto-disarmed: no takeoff" in texts(c)


def test_auto_disarm_counts_from_the_touchdown_after_a_flight():
    c = Commander(CommanderParams(disarm_after_land_s=2.0))
    c.arm(0, [])
    c.update(1_000_000, READY)  # airborne
    touchdown = 5_000_000
    c.update(6_900_000, READY._replace(landed=True), touchdown_us=touchdown)
    assert c.armed
    c.update(7_000_000, READY._replace(landed=True), touchdown_us=touchdown)
    assert not c.armed and "auto-disarmed after landing" in texts(c)


def test_disarm_in_the_air_needs_force():
    c = Commander()
    c.arm(0, [])
    assert "in the air" in c.disarm(landed=False)
    assert c.armed
    assert c.disarm(landed=False, force=True) == "" and not c.armed


def test_a_task_request_changes_the_mode_with_its_reason_and_falls_back_to_hold():
    c = Commander()
    c.arm(0, [])
    c.mode = Mode.TAKEOFF
    c.update(1, READY, task_request=(Mode.HOLD, "takeoff complete"))
    assert c.mode is Mode.HOLD and "mode takeoff -> hold (takeoff complete)" in texts(c)
    c.mode = Mode.MISSION
    c.update(2, READY._replace(home=False), task_request=(Mode.RTL, "mission: return to launch"))
    assert c.mode is Mode.HOLD and any("no home position" in t for t in texts(c))


def test_failsafe_actions_apply_once_and_fall_back_to_land():
    c = Commander()
    c.arm(0, [])
    c.update(1, READY, FailsafeDecision(FailsafeAction.RTL, ("GCS link lost",), ("failsafe: GCS link lost",)))
    assert c.mode is Mode.RTL
    # the same action again changes nothing (the pilot may take over)
    c.mode = Mode.POSCTL
    c.update(2, READY, FailsafeDecision(FailsafeAction.RTL, ("GCS link lost",)))
    assert c.mode is Mode.POSCTL
    # a more severe one that cannot be entered (no home for RTL here: a LAND) applies
    c2 = Commander()
    c2.arm(0, [])
    c2.update(1, READY._replace(home=False), FailsafeDecision(FailsafeAction.RTL, ("battery critical",)))
    assert c2.mode is Mode.LAND


def test_termination_is_final():
    c = Commander()
    c.arm(0, [])
    c.update(1, READY, FailsafeDecision(FailsafeAction.TERMINATE, ("loss of control",)))
    assert not c.armed and c.mode is Mode.TERMINATION and c.terminated
    assert "terminated" in c.arm(2, [])
    assert "flight terminated" in c.request_mode(Mode.HOLD, READY._replace(terminated=True))


def test_land_detector_needs_low_and_slow_for_the_trigger_time_and_no_takeoff_wish():
    d = LandDetector()
    d.landed = False
    t = 0
    # descending: not landed
    assert d.update(t, est(t, h=0.5, climb=-0.5), 0.5, wants_air=False) == ""
    # low and slow from 1.0 s: landed at 2.0 s, counted from the touchdown
    assert d.update(1_000_000, est(1_000_000, h=0.02), 0.02, wants_air=False) == ""
    assert d.update(1_990_000, est(1_990_000, h=0.02), 0.02, wants_air=False) == ""
    assert d.update(2_000_000, est(2_000_000, h=0.02), 0.02, wants_air=False) == "landed"
    assert d.landed and d.touchdown_us == 1_000_000
    # a takeoff: airborne once clear of the ground
    assert d.update(3_000_000, est(3_000_000, h=0.1, climb=0.5), 0.1, wants_air=True) == ""
    assert d.update(3_100_000, est(3_100_000, h=0.25, climb=0.5), 0.25, wants_air=True) == "airborne"


def test_a_commanded_descent_that_does_not_happen_is_ground_contact_whatever_the_height_says():
    # GIVEN a landing descent at 0.7 m/s (no height target) and a height estimate 0.5 m above home (a GPS height
    # after the barometer failed), the vehicle standing still on the ground
    d = LandDetector()
    d.landed = False
    # THEN it is landed after LNDMC_TRIG_TIME of standing still, counted from the first still sample
    assert d.update(0, est(0, h=0.5), 0.5, wants_air=False, descent_sp_mps=0.7) == ""
    assert d.update(990_000, est(990_000, h=0.5), 0.5, wants_air=False, descent_sp_mps=0.7) == ""
    assert d.update(1_000_000, est(1_000_000, h=0.5), 0.5, wants_air=False, descent_sp_mps=0.7) == "landed"
    assert d.touchdown_us == 0


def test_a_slow_commanded_descent_or_a_moving_vehicle_is_no_ground_contact():
    # GIVEN a vehicle 5 m up: a stick descent of 0.3 m/s (below 1.5 x LNDMC_Z_VEL_MAX 0.25), followed at 0.1 m/s;
    # and a landing descent while it still moves 2 m/s horizontally (above LNDMC_XY_VEL_MAX 1.5)
    for descent, vel in ((0.3, (0.0, 0.0, 0.1)), (0.7, (2.0, 0.0, 0.0))):
        d = LandDetector(LandDetectorParams(z_vel_max=0.25))  # PX4's LNDMC_Z_VEL_MAX default, as the vehicle sets
        d.landed = False
        for k in range(40):
            t = k * 100_000
            e = est(t, h=5.0)
            e.vel_ned = vel
            # THEN never landed (a landed verdict in the air would let auto-disarm stop the motors)
            assert d.update(t, e, 5.0, wants_air=False, descent_sp_mps=descent) == ""
        assert not d.landed


def test_a_hover_close_to_the_ground_that_wants_air_is_not_a_landing():
    d = LandDetector()
    d.landed = False
    for k in range(40):
        t = k * 100_000
        assert d.update(t, est(t, h=0.05), 0.05, wants_air=True) == ""
    assert not d.landed
