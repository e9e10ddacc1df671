"""The command protocol, table by table: results, reasons, duplicates (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as m

from autopilot.commander.checks import BatteryState
from autopilot.commander.modes import Mode
from autopilot.control.model import table1
from autopilot.core.params import ParamStore
from autopilot.mavlink.commands import Command, CommandHandler
from autopilot.mavlink.telemetry import StreamScheduler
from autopilot.vehicle import Vehicle, vehicle_params
from tests.unit.autopilot.test_commander import est

NAN = math.nan


def _vehicle(healthy: bool = True, battery: float = 0.9) -> tuple[Vehicle, CommandHandler]:
    v = Vehicle(table1(), ParamStore(vehicle_params()))
    if healthy:
        v.est = est(5_000_000)
        v.home = (47.0, 8.0, 488.0)
    v.battery = BatteryState(12.0, 1.0, battery, 5_000_000)
    v.last_time_us = 5_000_000
    return v, CommandHandler(v, StreamScheduler())


def cmd(c: int, *p: float) -> Command:
    p = tuple(p) + (NAN,) * (7 - len(p))
    return Command(c, p, (245, 190))


@pytest.mark.parametrize("command,result,needle", [
    (cmd(31999), m.MAV_RESULT_UNSUPPORTED, "not supported"),
    (cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 2.0), m.MAV_RESULT_DENIED, "param1"),
    (cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, NAN), m.MAV_RESULT_DENIED, "param1"),
    (cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.0), m.MAV_RESULT_TEMPORARILY_REJECTED, "disarmed"),
    (cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0.0), m.MAV_RESULT_DENIED, "outside"),
    (cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 11.0), m.MAV_RESULT_DENIED, "outside"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, 2, 0), m.MAV_RESULT_DENIED, "no mode"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 0, 4, 3), m.MAV_RESULT_DENIED, "CUSTOM_MODE"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, NAN, 3), m.MAV_RESULT_DENIED, "not a number"),
    (cmd(m.MAV_CMD_DO_SET_MODE, 1, 4, 3), m.MAV_RESULT_ACCEPTED, ""),  # MAVSDK's HOLD before arming
    (cmd(m.MAV_CMD_REQUEST_MESSAGE, 9999), m.MAV_RESULT_DENIED, "not available"),
    (cmd(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, NAN), m.MAV_RESULT_DENIED, "interval"),
    (cmd(m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, NAN, 8.0, 400.0), m.MAV_RESULT_DENIED, "not valid"),
    (cmd(m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 95.0, 8.0, 400.0), m.MAV_RESULT_DENIED, "not valid"),
])
def test_command_results_and_reasons(command, result, needle):
    v, h = _vehicle()
    out = h.handle(command, 0.0)
    assert out.result == result and needle in out.reason
    if result != m.MAV_RESULT_ACCEPTED:  # every refusal becomes a STATUSTEXT, nothing changes state
        assert any(needle in t for _, t in v.statustexts)
        assert not v.commander.armed and v.commander.mode is Mode.IDLE


def test_arming_refusals_name_the_failed_checks():
    v, h = _vehicle(battery=0.1)
    out = h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    assert out.result == m.MAV_RESULT_TEMPORARILY_REJECTED and "battery low" in out.reason
    v2, h2 = _vehicle(healthy=False)
    out = h2.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    assert out.result == m.MAV_RESULT_TEMPORARILY_REJECTED and "no sensor data" in out.reason
    # force (param2 = 21196) arms despite the checks
    out = h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 21196), 0.0)
    assert out.result == m.MAV_RESULT_ACCEPTED and v.commander.armed


def test_a_repeated_command_is_answered_again_but_executed_once():
    # GIVEN an armed vehicle
    v, h = _vehicle()
    assert h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0).result == m.MAV_RESULT_ACCEPTED
    take = cmd(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.0)
    # WHEN the same takeoff arrives twice within the window (an ACK was lost) and once more much later
    a = h.handle(take, 10.0)
    v.commander.events.clear()
    b = h.handle(take, 10.4)
    # THEN both get the same ACK, the second is flagged a duplicate and did nothing
    assert a.result == b.result == m.MAV_RESULT_ACCEPTED and b.duplicate and not a.duplicate
    assert v.commander.events == [] and h.counts["duplicates"] == 1
    c = h.handle(take, 12.0)
    assert not c.duplicate


def test_commands_with_nan_where_optional_use_defaults():
    # NAV_TAKEOFF with NaN altitude (PX4 identity) flies to MIS_TAKEOFF_ALT
    v, h = _vehicle()
    h.handle(cmd(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), 0.0)
    v.params.set("MIS_TAKEOFF_ALT", 1.7)
    assert h.handle(cmd(m.MAV_CMD_NAV_TAKEOFF), 0.0).result == m.MAV_RESULT_ACCEPTED
    assert v.commander.mode is Mode.TAKEOFF and v.commander._target_h == pytest.approx(1.7)
