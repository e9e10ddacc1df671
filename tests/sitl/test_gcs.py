"""An independent ground station on pymavlink against the real SITL: heartbeat, telemetry, the parameter protocol,
command results and STATUSTEXT; parameters survive a restart (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import json
import math

import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.conftest import start_sitl
from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
TEMP_REJ, DENIED, UNSUPPORTED = m.MAV_RESULT_TEMPORARILY_REJECTED, m.MAV_RESULT_DENIED, m.MAV_RESULT_UNSUPPORTED


def _statustext(gcs: PymavlinkGcs, needle: str, timeout_s: float = 2.0):
    return gcs.wait_text(needle, timeout_s)


def test_pymavlink_ground_station(tmp_path):
    # GIVEN the SITL and a pymavlink ground station listening where QGroundControl would
    sitl = start_sitl(tmp_path / "a")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        hb = gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0)
        # THEN it sees a tricopter heartbeat with custom mode enabled from system 1, component 1
        assert hb is not None and hb.type == m.MAV_TYPE_TRICOPTER and hb.base_mode & 1
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
        gcs.heartbeat()
        # AND telemetry streams
        got = {x.get_type() for x in gcs.recv(3.0)}
        for name in ("ATTITUDE", "SYS_STATUS", "GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE", "BATTERY_STATUS",
                     "LOCAL_POSITION_NED", "GPS_RAW_INT", "DEBUG_VECT"):
            assert name in got, (name, got)
        # WHEN it lists the parameters THEN all arrive, each index once, after PX4's _HASH_CHECK (index 65535)
        gcs.send(m.MAVLink_param_request_list_message(1, 1))
        values = {}
        count = None
        for _ in range(60):
            for x in gcs.recv(0.1):
                if x.get_type() == "PARAM_VALUE":
                    values[x.param_index] = x
                    count = x.param_count
            if count is not None and len(values) == count + 1:
                break
        assert values.pop(65535).param_id == "_HASH_CHECK"
        assert count is not None and count >= 30 and sorted(values) == list(range(count))
        names = {x.param_id for x in values.values()}
        assert {"MIS_TAKEOFF_ALT", "NDO_L_ROLL", "ATT_OMEGA_N", "ALT_KP", "MAV_SYS_ID"} <= names
        # WHEN it sets one THEN the new value is echoed
        echo = gcs.set_param("MIS_TAKEOFF_ALT", 1.5)
        assert echo is not None and echo.param_value == pytest.approx(1.5)
        # WHEN it sets values that must be refused THEN the old value is echoed and a STATUSTEXT says why
        for name, value, needle in (("ALT_KP", 1000.0, "ALT_KP"), ("NDO_L_ROLL", 100.0, "tau_motor"),
                                    ("ATT_ZETA", math.nan, "finite"), ("ATT_CTRL", 1.0, "INT32")):
            echo = gcs.set_param(name, value)
            assert echo is not None and echo.param_value == values[[i for i, v in values.items()
                                                                    if v.param_id == name][0]].param_value
            assert _statustext(gcs, needle) is not None, (name, needle)
        # AND commands get exactly one ACK within 100 ms with the documented result, and a reason
        cases = [
            ((31999,), UNSUPPORTED, None),  # unknown command
            ((m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 498.0), TEMP_REJ, "disarmed"),  # takeoff while disarmed
            ((m.MAV_CMD_COMPONENT_ARM_DISARM, 2.0), DENIED, "param1"),
            ((m.MAV_CMD_DO_SET_MODE, 1, 5, 0), DENIED, "no mode"),  # ACRO: not a mode of this vehicle
            # ALTCTL without sticks: selected while disarmed (PX4), then arming is refused with the reason
            ((m.MAV_CMD_DO_SET_MODE, 1, 2, 0), m.MAV_RESULT_ACCEPTED, "not ready to arm: no manual control"),
            ((m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), TEMP_REJ, "altctl mode cannot fly"),
            ((m.MAV_CMD_DO_SET_MODE, 1, 4, 3), m.MAV_RESULT_ACCEPTED, None),  # back to HOLD
            ((m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, math.inf), DENIED, "not a number"),
            ((m.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, math.nan, 8.5, 400.0), DENIED, "not valid"),
            ((m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, 200000), m.MAV_RESULT_ACCEPTED, None),
        ]
        for args, result, needle in cases:
            acks, latency = gcs.command(*args, timeout_s=0.6)
            assert len(acks) == 1 and acks[0].result == result, (args, [a.result for a in acks])
            assert latency <= 0.1, (args, latency)
            if needle:
                assert _statustext(gcs, needle) is not None, (args, needle)
        # AND a command for another system gets no ACK (and no effect)
        acks, _ = gcs.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, target=42, timeout_s=0.8)
        assert acks == []
    finally:
        gcs.close()
        sitl.stop()
    # WHEN the vehicle restarts with the same parameter file THEN the changed parameter is still set
    saved = json.loads((tmp_path / "a" / "params.json").read_text())
    assert saved == {"MIS_TAKEOFF_ALT": 1.5}
    sitl2 = start_sitl(tmp_path / "a")
    gcs2 = PymavlinkGcs(sitl2.gcs_port)
    try:
        assert gcs2.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0) is not None
        gcs2.send(m.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1))
        v = gcs2.wait(lambda x: x.get_type() == "PARAM_VALUE" and x.param_id == "MIS_TAKEOFF_ALT", 2.0)
        assert v is not None and v.param_value == pytest.approx(1.5)
    finally:
        gcs2.close()
        sitl2.stop()
