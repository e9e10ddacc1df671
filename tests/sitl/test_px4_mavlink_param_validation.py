"""PX4's ``test/mavsdk_tests/test_mavlink_param_validation.py`` ported check for check: a mission item or a command
carrying a value in a parameter slot that the MAVLink definition of that MAV_CMD leaves unused (reserved) is
refused with the slot named (MAV_MISSION_INVALID_PARAMn; COMMAND_ACK DENIED), and the same item or command with
those slots 0 or NaN is accepted. PX4's standalone script (pymavlink, a 5 s receive timeout per message) becomes one
pytest case per check, against one fresh SITL per module; PX4's coordinates (its SITL home, 47.397742 N
8.545606 E) become this vehicle's home, the altitude stays PX4's 50 m AMSL."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl]
NAN = math.nan
INT32_MAX = 2 ** 31 - 1
WAYPOINT, RTL, TAKEOFF, DELAY, ARM_DISARM = 16, 20, 22, 93, 400
GLOBAL_INT, MISSION = m.MAV_FRAME_GLOBAL_INT, m.MAV_FRAME_MISSION
ALT = 50.0


@pytest.fixture(scope="module")
def gcs(trirotor_sitl_module):
    sitl = trirotor_sitl_module(seed=2)
    g = PymavlinkGcs(sitl.gcs_port)
    pos = g.wait(lambda x: x.get_type() == "GLOBAL_POSITION_INT" and x.lat != 0, 30.0)
    assert pos is not None, "no position from the vehicle"
    g.heartbeat()
    g.home = (pos.lat, pos.lon)
    yield g
    g.close()


def _item(cmd, frame, p1=NAN, p2=NAN, p3=NAN, p4=NAN, x=INT32_MAX, y=INT32_MAX, z=0.0, current=0):
    return m.MAVLink_mission_item_int_message(1, 1, 0, frame, cmd, current, 1, p1, p2, p3, p4, x, y, z, 0)


def _upload(gcs, item) -> int | None:
    ack = gcs.upload_plan([item], timeout_s=5.0 * 3)
    return None if ack is None else ack.type


MISSION_CASES = {  # PX4's label → (item builder from home, expected MAV_MISSION_RESULT)
    "Valid NAV_WAYPOINT -> ACCEPTED": (
        lambda h: _item(WAYPOINT, GLOBAL_INT, 0.0, 2.0, NAN, NAN, *h, ALT, 1), m.MAV_MISSION_ACCEPTED),
    "NAV_WAYPOINT unsupported param3 -> INVALID_PARAM3": (
        lambda h: _item(WAYPOINT, GLOBAL_INT, 0.0, 2.0, 1.0, NAN, *h, ALT, 1), m.MAV_MISSION_INVALID_PARAM3),
    "NAV_RTL unsupported param1 -> INVALID_PARAM1": (
        lambda h: _item(RTL, GLOBAL_INT, 1.0, NAN, NAN, NAN, *h, ALT, 1), m.MAV_MISSION_INVALID_PARAM1),
    "NAV_RTL all params NaN -> ACCEPTED": (
        lambda h: _item(RTL, GLOBAL_INT, NAN, NAN, NAN, NAN, *h, ALT, 1), m.MAV_MISSION_ACCEPTED),
    "NAV_DELAY unsupported param5 (x=42) -> INVALID_PARAM5": (
        lambda h: _item(DELAY, MISSION, 10.0, NAN, NAN, NAN, 42, 0, 0.0), m.MAV_MISSION_INVALID_PARAM5_X),
    "NAV_DELAY valid (p1=10, p5/p6/p7=0) -> ACCEPTED": (
        lambda h: _item(DELAY, MISSION, 10.0, NAN, NAN, NAN, 0, 0, 0.0), m.MAV_MISSION_ACCEPTED),
    "NAV_TAKEOFF unsupported param2 -> INVALID_PARAM2": (
        lambda h: _item(TAKEOFF, GLOBAL_INT, NAN, 5.0, NAN, NAN, *h, ALT, 1), m.MAV_MISSION_INVALID_PARAM2),
}


@pytest.mark.parametrize("case", list(MISSION_CASES), ids=list(MISSION_CASES))
def test_px4_mavlink_param_validation_mission(gcs, record_property, case):
    # GIVEN the vehicle on the ground WHEN PX4's one-item mission is uploaded THEN the final MISSION_ACK is PX4's
    build, expected = MISSION_CASES[case]
    got = _upload(gcs, build(gcs.home))
    assert got == expected, f"{case}: MISSION_ACK {got}, expected {expected}"
    record_property("figure", f"MISSION_ACK {got}")


COMMAND_CASES = {  # PX4's label → (command, params, predicate on the result)
    "COMPONENT_ARM_DISARM valid params -> not DENIED": (ARM_DISARM, (0.0, 0.0), lambda r: r != m.MAV_RESULT_DENIED),
    "COMPONENT_ARM_DISARM unsupported param3 -> DENIED": (ARM_DISARM, (0.0, 0.0, 1.0),
                                                           lambda r: r == m.MAV_RESULT_DENIED),
    "NAV_RTL command unsupported param1 -> DENIED": (RTL, (1.0,), lambda r: r == m.MAV_RESULT_DENIED),
    "NAV_RTL command all params zero -> not DENIED": (RTL, (), lambda r: r != m.MAV_RESULT_DENIED),
    "NAV_WAYPOINT command unsupported param3 -> DENIED": (WAYPOINT, (0.0, 2.0, 1.0, 0.0),
                                                          lambda r: r == m.MAV_RESULT_DENIED),
}


CASES = [*MISSION_CASES, *COMMAND_CASES]  # PX4's check labels (docs/conformance.md)


@pytest.mark.parametrize("case", list(COMMAND_CASES), ids=list(COMMAND_CASES))
def test_px4_mavlink_param_validation_command(gcs, record_property, case):
    # GIVEN the vehicle on the ground WHEN PX4's COMMAND_LONG is sent (unlisted params 0, as PX4's script sends
    # them) THEN the COMMAND_ACK result is PX4's
    cmd, params, ok = COMMAND_CASES[case]
    p = list(params) + [0.0] * (7 - len(params))
    acks, _ = gcs.command(cmd, *p, timeout_s=5.0)
    assert acks, f"{case}: no COMMAND_ACK"
    r = acks[0].result
    assert ok(r), f"{case}: result {r}"
    record_property("figure", f"COMMAND_ACK {r}")
