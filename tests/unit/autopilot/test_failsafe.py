"""Failsafe decisions, table by table with injected time (PX4 failsafe_test style)."""
from __future__ import annotations

import math
import pytest

from autopilot.commander.failsafe import FailsafeMonitor
from autopilot.commander.failsafe_policy import FAILSAFE_PARAMS, manual_control_lost
from autopilot.commander.params import PARAMS as COMMANDER_PARAMS
from autopilot.core.cycle import FailsafeInputs
from autopilot.core.types import FailsafeAction as Action


def replace(i: FailsafeInputs, **change) -> FailsafeInputs:
    return i._replace(**change)


DEFAULTS = {d.name: d.default for d in FAILSAFE_PARAMS + COMMANDER_PARAMS}
FLYING = FailsafeInputs(t_s=0.0, armed=True, airborne=True, position_invalid=False, estimator_invalid=False, gcs_age_s=0.5,
                        battery_remaining=0.8, tilt_rad=0.1, rate_rad_s=0.2)


def monitor(**over) -> FailsafeMonitor:
    return FailsafeMonitor({**DEFAULTS, **over})


def test_nominal_flight_has_no_failsafe():
    assert monitor().update(FLYING).action is Action.NONE


@pytest.mark.parametrize("dll_act,expected", [(0, Action.WARN), (1, Action.HOLD), (2, Action.RTL), (3, Action.LAND)])
def test_gcs_loss_acts_at_the_threshold_with_the_configured_action(dll_act, expected):
    m = monitor(NAV_DLL_ACT=dll_act, COM_DL_LOSS_T=5.0)
    assert m.update(replace(FLYING, gcs_age_s=4.99)).action is Action.NONE
    d = m.update(replace(FLYING, gcs_age_s=5.0))
    assert d.action is expected and d.events == ("failsafe warning: GCS link lost" if dll_act == 0 else
                                                 "failsafe: GCS link lost",)
    # regained: cleared, with an event
    d = m.update(replace(FLYING, gcs_age_s=0.2))
    assert d.action is Action.NONE and d.events == ("failsafe cleared: GCS link lost",)


def test_a_gcs_that_never_connected_triggers_nothing():
    assert monitor(NAV_DLL_ACT=3).update(replace(FLYING, gcs_age_s=None)).action is Action.NONE


def test_battery_levels_latch_without_flapping():
    # GIVEN PX4's thresholds: low 0.15, critical 0.07
    m = monitor()
    assert m.update(replace(FLYING, battery_remaining=0.14)).action is Action.WARN
    # noise back above the threshold does not clear it
    assert m.update(replace(FLYING, battery_remaining=0.16)).action is Action.WARN
    d = m.update(replace(FLYING, battery_remaining=0.065))
    assert d.action is Action.LAND and "battery critical" in d.reasons
    assert m.update(replace(FLYING, battery_remaining=0.075)).action is Action.LAND


def test_critical_battery_land_is_not_overridden_by_a_later_gcs_loss_with_hold():
    m = monitor(NAV_DLL_ACT=1)
    m.update(replace(FLYING, battery_remaining=0.06))
    d = m.update(replace(FLYING, battery_remaining=0.06, gcs_age_s=30.0))
    assert d.action is Action.LAND and d.reasons[0] == "battery critical" and "GCS link lost" in d.reasons


def test_loss_of_control_terminates_after_its_time_and_stays_terminated():
    m = monitor(FD_FAIL_ANGLE=60.0, FD_FAIL_TIME=0.3)
    tilt = math.radians(70.0)
    assert m.update(replace(FLYING, t_s=10.0, tilt_rad=tilt)).action is Action.NONE
    assert m.update(replace(FLYING, t_s=10.29, tilt_rad=tilt)).action is Action.NONE
    assert m.update(replace(FLYING, t_s=10.30, tilt_rad=tilt)).action is Action.TERMINATE
    # final: even upright, disarmed, everything fine
    assert m.update(replace(FLYING, t_s=11.0, armed=False, airborne=False)).action is Action.TERMINATE


def test_a_rotor_out_spin_terminates():
    m = monitor(FD_FAIL_RATE=8.0, FD_FAIL_TIME=0.3)
    assert m.update(replace(FLYING, t_s=5.0, rate_rad_s=12.0)).action is Action.NONE
    assert m.update(replace(FLYING, t_s=5.3, rate_rad_s=15.0)).action is Action.TERMINATE


def test_a_short_excursion_does_not_terminate():
    m = monitor(FD_FAIL_TIME=0.3)
    m.update(replace(FLYING, t_s=1.0, tilt_rad=math.radians(70)))
    m.update(replace(FLYING, t_s=1.2, tilt_rad=0.1))
    assert m.update(replace(FLYING, t_s=1.35, tilt_rad=math.radians(70))).action is Action.NONE


@pytest.mark.parametrize("change,over,expected,reason", [
    ({"position_invalid": True}, {}, Action.LAND, "position lost (no GPS)"),
    ({"estimator_invalid": True}, {}, Action.LAND, "estimator unhealthy"),
    ({"geofence_breach": "outside inclusion polygon 0"}, {}, Action.HOLD,
     "emergency geofence breach (outside inclusion polygon 0)"),
    ({"geofence_breach": "above GF_MAX_VER_DIST 10 m"}, {"GF_ACTION": 3}, Action.RTL,
     "emergency geofence breach (above GF_MAX_VER_DIST 10 m)"),
    ({"geofence_breach": "beyond GF_MAX_HOR_DIST 20 m"}, {"GF_ACTION": 4}, Action.TERMINATE,
     "emergency geofence breach (beyond GF_MAX_HOR_DIST 20 m)"),
    ({"geofence_breach": "beyond GF_MAX_HOR_DIST 20 m"}, {"GF_ACTION": 5}, Action.LAND,
     "emergency geofence breach (beyond GF_MAX_HOR_DIST 20 m)"),
    ({"manual_control_lost": True}, {}, Action.RTL, "manual control lost"),
    ({"manual_control_lost": True}, {"NAV_RCL_ACT": 3}, Action.LAND, "manual control lost"),
])
def test_other_conditions(change, over, expected, reason):
    # GIVEN PX4's enums (GF_ACTION 2 hold, 3 return, 4 terminate, 5 land; NAV_RCL_ACT 2 return, 3 land)
    d = monitor(**over).update(replace(FLYING, **change))
    assert d.action is expected and d.reasons[0] == reason


def test_gf_action_none_ignores_the_fence():
    assert monitor(GF_ACTION=0).update(replace(FLYING, geofence_breach="outside inclusion polygon 0")).action is Action.NONE


def test_most_severe_wins():
    d = monitor(NAV_DLL_ACT=1, COM_DL_LOSS_T=5.0).update(
        replace(FLYING, gcs_age_s=9.0, geofence_breach="beyond GF_MAX_HOR_DIST 20 m", position_invalid=True))
    assert d.action is Action.LAND and d.reasons[0] == "position lost (no GPS)"


def test_on_the_ground_only_the_battery_warns():
    ground = replace(FLYING, airborne=False, gcs_age_s=60.0, position_invalid=True, battery_remaining=0.06)
    d = monitor(NAV_DLL_ACT=3).update(ground)
    assert d.action is Action.WARN and d.reasons == ("battery critical",)


# ------------------------------------------------------------------------------------ policy tables, engine
from autopilot.commander.failsafe import FailsafeEngine  # noqa: E402
from autopilot.commander.failsafe_policy import (DLL_ACTIONS, GF_ACTIONS, POS_FS_ACTIONS, RCL_ACTIONS,  # noqa: E402
                                                 DllAct, GfAction, OblRcAct, PosFsAct, RclAct, offboard_loss_mode)
from autopilot.core.topics import Mode  # noqa: E402


@pytest.mark.parametrize("enum,table", [(DllAct, DLL_ACTIONS), (RclAct, RCL_ACTIONS), (GfAction, GF_ACTIONS),
                                        (PosFsAct, POS_FS_ACTIONS)])
def test_every_value_of_a_failsafe_parameter_has_an_action_by_name(enum, table):
    # GIVEN each parameter's enum (PX4's numbers); THEN its table names an action for every member, and the
    # parameter's declared range holds exactly these values plus at most the unused ones
    assert set(table) == set(enum)
    name = {DllAct: "NAV_DLL_ACT", RclAct: "NAV_RCL_ACT", GfAction: "GF_ACTION", PosFsAct: "COM_POS_FS_ACT"}[enum]
    d = next(p for p in FAILSAFE_PARAMS if p.name == name)
    assert {int(v) for v in enum} <= set(range(int(d.min), int(d.max) + 1))


def test_an_unused_value_in_range_takes_the_stated_fallback():
    # GIVEN NAV_DLL_ACT = 4 (in the range, unused by PX4 too) WHEN the GCS link is lost THEN it warns
    d = monitor(NAV_DLL_ACT=4, COM_DL_LOSS_T=5.0).update(replace(FLYING, gcs_age_s=6.0))
    assert d.action is Action.WARN and d.reasons == ("GCS link lost",)


@pytest.mark.parametrize("act,manual,expected", [
    (OblRcAct.POSITION, True, Mode.POSCTL), (OblRcAct.POSITION, False, Mode.HOLD),
    (OblRcAct.ALTITUDE, True, Mode.ALTCTL), (OblRcAct.MANUAL, False, Mode.HOLD), (OblRcAct.RETURN, False, Mode.RTL),
    (OblRcAct.LAND, False, Mode.LAND), (OblRcAct.HOLD, True, Mode.HOLD), (OblRcAct.TERMINATE, True, None)])
def test_offboard_loss_gives_the_mode_of_com_obl_rc_act(act, manual, expected):
    assert offboard_loss_mode(int(act), manual) is expected


def test_the_engine_ranks_and_announces_begin_and_end_once():
    # GIVEN the engine alone, fed proposals
    e = FailsafeEngine()
    d = e.decide([(Action.WARN, "battery low"), (Action.LAND, "estimator unhealthy")])
    # THEN the most severe wins, reasons are ranked, and both beginnings are announced once
    assert d.action is Action.LAND and d.reasons == ("estimator unhealthy", "battery low")
    assert d.events == ("failsafe warning: battery low", "failsafe: estimator unhealthy")
    assert e.decide([(Action.WARN, "battery low")]).events == ("failsafe cleared: estimator unhealthy",)
    assert e.decide([(Action.WARN, "battery low")]).events == ()


def test_a_condition_whose_detail_changes_is_the_same_condition():
    # GIVEN an emergency geofence breach announced with the fence it is nearest to
    e = FailsafeEngine()
    d = e.decide([(Action.HOLD, "emergency geofence breach (outside inclusion polygon 0)")])
    assert d.events == ("failsafe: emergency geofence breach (outside inclusion polygon 0)",)
    # WHEN the nearest fence changes while the vehicle is still outside THEN nothing begins again (the commander
    # would apply the Hold again, over a pilot flying back in), and the reason given is the current one
    d = e.decide([(Action.HOLD, "emergency geofence breach (beyond GF_MAX_HOR_DIST 80 m)")])
    assert d.events == () and d.reasons == ("emergency geofence breach (beyond GF_MAX_HOR_DIST 80 m)",)
    # AND it clears once, under the name it was announced with
    assert e.decide([]).events == ("failsafe cleared: emergency geofence breach (outside inclusion polygon 0)",)


@pytest.mark.parametrize("mode,seen,rcl_except,lost", [
    (Mode.POSCTL, False, 0, True),  # a manual mode without sticks: lost, whatever was seen
    (Mode.STABILIZED, True, 7, True),  # COM_RCL_EXCEPT never excepts a manual mode
    (Mode.HOLD, False, 0, False),  # no pilot was ever seen (a MAVSDK mission script): nothing to lose
    (Mode.HOLD, True, 0, True),  # PX4: a pilot who went quiet is lost in auto modes too
    (Mode.MISSION, True, 0, True),
    (Mode.MISSION, True, 1, False),  # bit 0: mission excepted
    (Mode.HOLD, True, 2, False),  # bit 1: hold and takeoff
    (Mode.TAKEOFF, True, 2, False),
    (Mode.OFFBOARD, True, 4, False),  # bit 2: offboard (PX4's tests set 4)
    (Mode.OFFBOARD, True, 3, True),
    (Mode.ORBIT, True, 7, True),  # no bit excepts orbit or follow-me
    (Mode.RTL, True, 0, False),  # already returning / landing: the loss action adds nothing
    (Mode.LAND, True, 0, False),
])
def test_the_manual_control_loss_failsafe_follows_px4s_com_rcl_except(mode, seen, rcl_except, lost):
    # GIVEN sticks silent for COM_RC_LOSS_T in a mode, a pilot seen or not, and COM_RCL_EXCEPT
    # WHEN the policy decides THEN the failsafe acts as PX4's does
    assert manual_control_lost(mode, alive=False, seen=seen, rcl_except=rcl_except) is lost
    # AND live sticks are never lost
    assert manual_control_lost(mode, alive=True, seen=seen, rcl_except=rcl_except) is False
