"""The command protocol, table by table: results, reasons, duplicates (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as m

from autopilot.control.model import table1
from autopilot.core.params import ParamStore
from autopilot.core.topics import BatteryState, Mode
from autopilot.mavlink.commands import Command, CommandHandler
from autopilot.mavlink.telemetry import StreamScheduler
from autopilot.vehicle import Vehicle
from autopilot.vehicle.parameters import all_params
from trirotor_sitl.inprocess import InProcessSitl

NAN = math.nan


@pytest.fixture
def healthy() -> Vehicle:
    """A vehicle on the ground whose pre-arm checks pass: the in-process SITL run until they do (3.5 s simulated;
    a fresh one per test, since a compiled Vehicle cannot be deep-copied)."""
    sitl = InProcessSitl(seed=1)
    assert sitl.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    return sitl.vehicle


def _vehicle(healthy_vehicle: Vehicle | None, battery: float = 0.9) -> tuple[Vehicle, CommandHandler]:
    v = healthy_vehicle if healthy_vehicle is not None else Vehicle(table1(), ParamStore(all_params()))
    # the onboard estimate reads the state of charge off the voltage (linear between 3.6 and 4.05 V per cell, 3 cells;
    # 1 A through 0.015 Ω per cell is compensated)
    v._battery_est.reset()  # a fresh pack at that charge (the warmed-up estimator has seen a full one)
    v.on_battery(BatteryState(3 * (3.6 + 0.45 * battery - 0.015), 1.0, float("nan"), max(v.time_us, 0)))
    return v, CommandHandler(v, StreamScheduler())


def cmd(c: int, *p: float) -> Command:
    p = tuple(p) + (NAN,) * (7 - len(p))
    return Command(c, p, (245, 190))


def texts(out) -> list[str]:
    return [e.text for e in out.events]


@pytest.mark.parametrize("command,result,needle", [
    (cmd(31999), m.MAV_RESULT_UNSUPPORTED, "not supported"),
    (cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 2.0), m.MAV_RESULT_DENIED, "param1"),
    (cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, NAN), m.MAV_RESULT_DENIED, "param1"),
    (cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 490.0), m.MAV_RESULT_TEMPORARILY_REJECTED, "disarmed"),
    (cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, math.inf), m.MAV_RESULT_DENIED, "not a number"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, 5, 0), m.MAV_RESULT_DENIED, "no mode"),  # ACRO: this vehicle has none
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, 4, 7), m.MAV_RESULT_DENIED, "no mode"),  # AUTO.RTGS
    (cmd(m.MAV_CMD_DO_REPOSITION, -2, 1, 0, NAN, 47.4, 8.5, 500), m.MAV_RESULT_DENIED, "negative"),
    (cmd(m.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, 95.0, 8.5, 500), m.MAV_RESULT_DENIED, "not valid"),
    (cmd(m.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, 48.0, 8.5, 500), m.MAV_RESULT_DENIED, "beyond"),
    (cmd(m.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, 47.3978, 8.5456, 500), m.MAV_RESULT_TEMPORARILY_REJECTED,
     "not flying"),
    (cmd(m.MAV_CMD_DO_ORBIT, 10.0, -2.0), m.MAV_RESULT_DENIED, "negative"),
    (cmd(m.MAV_CMD_DO_ORBIT, 0.0, 2.0), m.MAV_RESULT_DENIED, "not valid"),
    (cmd(m.MAV_CMD_DO_ORBIT, 10.0, 2.0, 9), m.MAV_RESULT_DENIED, "yaw behaviour"),
    (cmd(m.MAV_CMD_DO_ORBIT, 10.0, 2.0), m.MAV_RESULT_TEMPORARILY_REJECTED, "not flying"),
    (cmd(m.MAV_CMD_DO_CHANGE_SPEED, 1, NAN), m.MAV_RESULT_DENIED, "not a number"),
    (cmd(m.MAV_CMD_DO_FLIGHTTERMINATION, 1), m.MAV_RESULT_DENIED, "disarmed"),
    (cmd(m.MAV_CMD_DO_FLIGHTTERMINATION, 0), m.MAV_RESULT_DENIED, "0.5"),
    (cmd(m.MAV_CMD_MISSION_START, 0), m.MAV_RESULT_DENIED, "no mission"),
    (cmd(m.MAV_CMD_MISSION_START, 0.5), m.MAV_RESULT_DENIED, "item number"),
    (cmd(m.MAV_CMD_DO_SET_MISSION_CURRENT, 3), m.MAV_RESULT_FAILED, "no mission"),
    (cmd(m.MAV_CMD_DO_PAUSE_CONTINUE, 2), m.MAV_RESULT_DENIED, "must be 0"),
    (cmd(m.MAV_CMD_DO_SET_STANDARD_MODE, 99), m.MAV_RESULT_FAILED, ""),
    (cmd(m.MAV_CMD_CONDITION_YAW, 400), m.MAV_RESULT_DENIED, "0..360"),
    (cmd(m.MAV_CMD_REQUEST_MESSAGE, 435, 99), m.MAV_RESULT_DENIED, "no mode with index"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 0, 4, 3), m.MAV_RESULT_DENIED, "CUSTOM_MODE"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, NAN, 3), m.MAV_RESULT_DENIED, "not a number"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, 4, 3), m.MAV_RESULT_ACCEPTED, ""),  # MAVSDK's HOLD before arming
    (cmd(m.MAV_CMD_REQUEST_MESSAGE, 9999), m.MAV_RESULT_DENIED, "not available"),
    (cmd(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, NAN), m.MAV_RESULT_DENIED, "interval"),
    (cmd(m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, NAN, 8.0, 400.0), m.MAV_RESULT_DENIED, "not valid"),
    (cmd(m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 95.0, 8.0, 400.0), m.MAV_RESULT_DENIED, "not valid"),
    # a value in a slot the command does not use (PX4's test_mavlink_param_validation.py)
    (cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 1.0), m.MAV_RESULT_DENIED, "param3 = 1 is not used"),
    (cmd(m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 1.0), m.MAV_RESULT_DENIED, "param1 = 1 is not used"),
    (cmd(m.MAV_CMD_NAV_WAYPOINT, 0, 2, 1.0, 0), m.MAV_RESULT_DENIED, "param3 = 1 is not used"),
    (cmd(m.MAV_CMD_NAV_WAYPOINT, 0, 2, 0, 0), m.MAV_RESULT_UNSUPPORTED, "not supported"),
])
def test_command_results_and_reasons(healthy, command, result, needle):
    v, h = _vehicle(healthy)
    out = h.handle(command, 0.0)
    assert out.result == result and needle in out.reason
    if result != m.MAV_RESULT_ACCEPTED:  # every refusal becomes a STATUSTEXT, nothing changes state
        assert any(needle in t for t in texts(out))
        s = v.snapshot()
        assert not s.armed and s.mode is Mode.HOLD


@pytest.mark.parametrize("main,sub,mode,needle", [(2, 0, Mode.ALTCTL, "no manual control input"),
                                                   (4, 4, Mode.MISSION, "no mission uploaded"),
                                                   (6, 0, Mode.OFFBOARD, "no offboard setpoint stream")])
def test_a_mode_that_cannot_fly_is_selected_while_disarmed_and_arming_names_why(healthy, main, sub, mode, needle):
    # GIVEN a healthy vehicle on the ground, disarmed, without sticks, mission or offboard stream
    v, h = _vehicle(healthy)
    # WHEN a mode that needs one of them is selected THEN it is accepted (PX4: "always allow mode change while
    # disarmed"), with a word about what it lacks
    out = h.handle(cmd(m.MAV_CMD_DO_SET_MODE, 1, main, sub), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and v.snapshot().mode is mode
    assert any(needle in t and "not ready to arm" in t for t in texts(out)), texts(out)
    # AND arming is refused while it could not fly, naming why (PX4's mode check), the pre-arm list agreeing
    out = h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    assert out.result == m.MAV_RESULT_TEMPORARILY_REJECTED and f"{mode.value} mode cannot fly" in out.reason
    assert needle in out.reason and any(needle in f for f in v.prearm_failures()) and not v.snapshot().armed
    # AND back in HOLD it arms
    assert h.handle(cmd(m.MAV_CMD_DO_SET_MODE, 1, 4, 3), 0.0).result == m.MAV_RESULT_ACCEPTED
    assert h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 2.0).result == m.MAV_RESULT_ACCEPTED  # (2 s: no repeat)


def test_arming_refusals_name_the_failed_checks(healthy):
    v, h = _vehicle(healthy, battery=0.1)
    out = h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    assert out.result == m.MAV_RESULT_TEMPORARILY_REJECTED and "battery low" in out.reason
    v2, h2 = _vehicle(None)
    out = h2.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    assert out.result == m.MAV_RESULT_TEMPORARILY_REJECTED and "no sensor data" in out.reason
    # force (param2 = 21196) arms despite the checks
    out = h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 21196), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and v.snapshot().armed


def test_a_repeated_command_is_answered_again_but_executed_once(healthy):
    # GIVEN an armed vehicle
    v, h = _vehicle(healthy)
    assert h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0).result == m.MAV_RESULT_ACCEPTED
    take = cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 489.0)  # AMSL: 1 m above home (488 m)
    # WHEN the same takeoff arrives twice within the window (an ACK was lost) and once more much later
    a = h.handle(take, 10.0)
    b = h.handle(take, 10.4)
    # THEN both get the same ACK, the second is flagged a duplicate and did nothing
    assert a.result == b.result == m.MAV_RESULT_ACCEPTED and b.duplicate and not a.duplicate
    assert any("-> takeoff" in t for t in texts(a)) and b.events == () and h.counts["duplicates"] == 1
    c = h.handle(take, 12.0)
    assert not c.duplicate


def test_a_refused_command_asked_again_is_judged_again(healthy):
    # GIVEN a disarmed vehicle: takeoff is refused
    v, h = _vehicle(healthy)
    take = cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 489.0)
    assert h.handle(take, 10.0).result == m.MAV_RESULT_TEMPORARILY_REJECTED
    # WHEN the vehicle is armed and the same takeoff arrives again within the duplicate window
    assert h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 10.1).result == m.MAV_RESULT_ACCEPTED
    again = h.handle(take, 10.3)
    # THEN it is judged on the state now (the refusal changed nothing, so nothing runs twice): it takes off
    assert again.result == m.MAV_RESULT_ACCEPTED and not again.duplicate


def test_a_takeoff_altitude_below_the_minimum_is_raised_to_it_as_px4_does(healthy):
    # GIVEN an armed vehicle and NAV_TAKEOFF param7 = 5 m (AMSL for a PX4 vehicle: far below home at 488 m)
    v, h = _vehicle(healthy)
    h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    out = h.handle(cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0), 0.0)
    # THEN it takes off to MIS_TAKEOFF_ALT and says so
    assert out.result == m.MAV_RESULT_ACCEPTED and v._navigator.takeoff_alt == pytest.approx(2.5)
    assert any("minimum takeoff altitude 2.5 m" in t for t in texts(out))


def test_a_resend_with_nan_parameters_is_a_duplicate(healthy):
    # GIVEN MAVSDK's arm: unused parameters are NaN
    v, h = _vehicle(healthy)
    arm = cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    assert h.handle(arm, 5.0).result == m.MAV_RESULT_ACCEPTED
    # WHEN the same command arrives again as a new message (its NaNs are new float objects) within the window
    again = Command(m.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,) + tuple(float("nan") for _ in range(6)), (245, 190))
    # THEN it is answered from the cache, not executed again
    assert h.handle(again, 5.3).duplicate and h.counts["duplicates"] == 1


def test_commands_with_nan_where_optional_use_defaults(healthy):
    # NAV_TAKEOFF with NaN altitude (PX4 identity) flies to MIS_TAKEOFF_ALT
    v, h = _vehicle(healthy)
    h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    v.set_param("MIS_TAKEOFF_ALT", 1.7)
    out = h.handle(cmd(m.MAV_CMD_NAV_TAKEOFF), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED
    assert v.snapshot().mode is Mode.TAKEOFF and v._navigator.takeoff_alt == pytest.approx(1.7)


# ---------------------------------------------------------------------------------------------- GENERIC identity
def _generic(healthy) -> tuple[Vehicle, CommandHandler]:
    v, _ = _vehicle(healthy)
    return v, CommandHandler(v, StreamScheduler(), px4_identity=False)


def test_generic_guided_without_a_setpoint_stream_is_hold_and_loiter_is_hold(healthy):
    # GIVEN the GENERIC identity and an armed vehicle
    v, h = _generic(healthy)
    h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    # WHEN MAVProxy's "mode GUIDED" arrives (ArduCopter 4) with no offboard stream
    out = h.handle(cmd(m.MAV_CMD_DO_SET_MODE, 1, 4, 0), 0.0)
    # THEN the vehicle holds, as ArduPilot's GUIDED does without a target
    assert out.result == m.MAV_RESULT_ACCEPTED and v.snapshot().mode is Mode.HOLD, (out, texts(out))
    # AND LOITER (5) is HOLD too
    out = h.handle(cmd(m.MAV_CMD_DO_SET_MODE, 1, 5, 0), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and v.snapshot().mode is Mode.HOLD


def test_generic_refuses_an_ardupilot_number_this_vehicle_lacks(healthy):
    v, h = _generic(healthy)
    out = h.handle(cmd(m.MAV_CMD_DO_SET_MODE, 1, 14, 0), 0.0)  # FLIP
    assert out.result == m.MAV_RESULT_DENIED and "ArduCopter numbering" in out.reason


def test_legacy_set_mode_is_the_do_set_mode_it_stands_for():
    from autopilot.mavlink.commands import from_set_mode
    msg = m.MAVLink_set_mode_message(1, 1, 0x03040000)
    msg._header = m.MAVLink_header(0, srcSystem=255, srcComponent=190)
    assert from_set_mode(msg, True).params[:3] == (1.0, 4.0, 3.0)
    assert from_set_mode(m.MAVLink_set_mode_message(1, 1, 5), False).params[:3] == (1.0, 5.0, 0.0)


def test_a_guided_waypoint_is_a_reposition_in_its_frame():
    from autopilot.mavlink.commands import guided_waypoint
    msg = m.MAVLink_mission_item_int_message(1, 1, 0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT,
                                             2, 0, 0, 0, 0, 0, 473977420, 85455940, 10.0)
    c = guided_waypoint(msg)
    assert c.command == m.MAV_CMD_DO_REPOSITION and c.frame == m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert c.params[4:] == pytest.approx((47.397742, 8.545594, 10.0))


@pytest.mark.parametrize("px4,expected_offset", [(True, 0.0), (False, 1.0)])
def test_a_relative_frame_altitude_is_home_relative_only_for_generic_clients(healthy, px4, expected_offset):
    # GIVEN a vehicle with a home, and a COMMAND_INT in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (MAVSDK's default frame,
    # in which it sends AMSL altitudes because PX4 ignores the frame)
    v, _ = _vehicle(healthy)
    h = CommandHandler(v, StreamScheduler(), px4_identity=px4)
    home_alt = v.snapshot().home[2]
    c = Command(m.MAV_CMD_DO_REPOSITION, (NAN,) * 6 + (20.0,), (245, 190), True, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    # WHEN its altitude is read; THEN the PX4 identity takes it as AMSL, the GENERIC one adds home's altitude
    assert h._amsl(c, 20.0) == pytest.approx(20.0 + expected_offset * home_alt)
