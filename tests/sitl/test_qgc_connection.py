"""QGroundControl's connection sequence, replayed with pymavlink against a fresh trirotor-sitl on the ground-station
port, with QGroundControl's own timeouts (issue 22; QGroundControl cannot run headless here). The steps and
timeouts are those of QGroundControl's ``InitialConnectStateMachine`` and the state machines it starts:

1. HEARTBEAT: MAV_AUTOPILOT_PX4 picks the PX4 plugin, MAV_TYPE_TRICOPTER counts as a multirotor.
2. AUTOPILOT_VERSION by MAV_CMD_REQUEST_MESSAGE (QGroundControl retries, 1 s apart): the capability bits for
   MISSION_INT, COMMAND_INT, fence and rally, MAVLink 2, and a PX4 version of at least 1.4.1.
3. The standard modes protocol: AVAILABLE_MODES by index 1..N (each answered), CURRENT_MODE, and
   AVAILABLE_MODES_MONITOR, whose sequence tells QGroundControl when to ask again.
4. Parameters: PARAM_REQUEST_LIST; PX4 first sends ``_HASH_CHECK``, then every parameter; QGroundControl answers a
   matching hash with PARAM_SET ``_HASH_CHECK``, which stops the stream (its cache is loaded instead).
5. QGroundControl sends its SYSTEM_TIME twice (Vehicle::_sendQGCTimeToVehicle); then the mission, fence and rally
   downloads (MISSION_REQUEST_LIST per type).

QGroundControl's parameter timeout is 3 s of silence per retry (ParameterManager), its mission protocol's 1.5 s per
request (PlanManager); each step here waits that long at most, once.
"""
from __future__ import annotations

import struct
import time
import zlib

import pytest
from pymavlink.dialects.v20 import common as m
from pymavlink.dialects.v20 import development as dev

from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

PARAM_SILENCE_S = 3.0  # QGroundControl ParameterManager: a request is retried after 3 s without a PARAM_VALUE
PLAN_TIMEOUT_S = 1.5  # QGroundControl PlanManager: each MISSION_* request
CMD_RETRY_S = 1.0  # QGroundControl's command retries (REQUEST_MESSAGE)
NEEDED_CAPS = (m.MAV_PROTOCOL_CAPABILITY_MISSION_INT | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
               | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
               | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2)


def _request(gcs: PymavlinkGcs, msg_id: int, *params: float, want: str):
    """MAV_CMD_REQUEST_MESSAGE msg_id, as QGroundControl sends it: (the ACK result, the first ``want`` message)."""
    got: list = []
    acks, _ = gcs.command(m.MAV_CMD_REQUEST_MESSAGE, msg_id, *params, timeout_s=CMD_RETRY_S)
    got = [x for x in gcs.seen if x.get_type() == want]
    return (acks[0].result if acks else None), (got[-1] if got else None)


def _dev_messages(gcs: PymavlinkGcs, name: str, timeout_s: float) -> list:
    """Messages only the development dialect knows (AVAILABLE_MODES*, CURRENT_MODE), decoded from the raw socket."""
    out, end = [], time.monotonic() + timeout_s
    parser = dev.MAVLink(None)
    parser.robust_parsing = True
    gcs.sock.settimeout(0.05)
    while time.monotonic() < end:
        try:
            data, _ = gcs.sock.recvfrom(65535)
        except OSError:
            continue
        out += [x for x in (parser.parse_buffer(data) or []) if x.get_type() == name]
    return out


def test_qgroundcontrol_connection_sequence(sitl_factory, record_property):
    sitl = sitl_factory(speed=2.0)
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        # 1. HEARTBEAT
        hb = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and x.get_srcComponent() == 1, 10.0)
        assert hb is not None, "no HEARTBEAT"
        assert hb.autopilot == m.MAV_AUTOPILOT_PX4 and hb.type == m.MAV_TYPE_TRICOPTER
        gcs.heartbeat()
        # 2. AUTOPILOT_VERSION
        result, ver = _request(gcs, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION, want="AUTOPILOT_VERSION")
        assert result == m.MAV_RESULT_ACCEPTED and ver is not None
        assert ver.capabilities & NEEDED_CAPS == NEEDED_CAPS, hex(ver.capabilities)
        major, minor, patch = (ver.flight_sw_version >> 24) & 0xFF, (ver.flight_sw_version >> 16) & 0xFF, \
            (ver.flight_sw_version >> 8) & 0xFF
        assert (major, minor, patch) >= (1, 4, 1), (major, minor, patch)
        # 3. standard modes: every index answered, CURRENT_MODE, and the monitor's sequence streamed
        gcs.send(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, 435, 1, 0, 0, 0, 0, 0))
        first = _dev_messages(gcs, "AVAILABLE_MODES", CMD_RETRY_S)
        assert first and first[0].mode_index == 1, first
        total = first[0].number_modes
        names = {1: first[0].mode_name}
        for i in range(2, total + 1):
            gcs.send(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, 435, i, 0, 0, 0, 0, 0))
            got = [x for x in _dev_messages(gcs, "AVAILABLE_MODES", CMD_RETRY_S) if x.mode_index == i]
            assert got, f"AVAILABLE_MODES index {i} of {total}: no answer within {CMD_RETRY_S} s"
            names[i] = got[0].mode_name
        gcs.send(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, 436, 0, 0, 0, 0, 0, 0))
        assert _dev_messages(gcs, "CURRENT_MODE", CMD_RETRY_S), "no CURRENT_MODE"
        monitor = _dev_messages(gcs, "AVAILABLE_MODES_MONITOR", 5.0)
        assert monitor, "no AVAILABLE_MODES_MONITOR within 5 s"
        assert len({x.seq for x in monitor}) == 1  # the modes did not change
        # 4. parameters: _HASH_CHECK first, then the list; a matching PARAM_SET _HASH_CHECK stops the stream
        gcs.send(m.MAVLink_param_request_list_message(1, 1))
        values = []
        end = time.monotonic() + PARAM_SILENCE_S
        while time.monotonic() < end:
            got = [x for x in gcs.recv(0.05) if x.get_type() == "PARAM_VALUE"]
            if got:
                values += got
                end = time.monotonic() + PARAM_SILENCE_S
            if values and values[-1].param_count and len({v.param_id for v in values}) > values[-1].param_count:
                break
        assert values, f"no PARAM_VALUE within {PARAM_SILENCE_S} s"
        assert values[0].param_id == "_HASH_CHECK" and values[0].param_type == m.MAV_PARAM_TYPE_UINT32, values[0]
        count = values[-1].param_count
        params = {v.param_id: v for v in values if v.param_id != "_HASH_CHECK"}
        assert len(params) == count and {v.param_index for v in params.values()} == set(range(count))
        hash_value = struct.unpack("<I", struct.pack("<f", values[0].param_value))[0]
        assert hash_value == param_hash({n: v.param_value for n, v in params.items()}), "hash of the values sent"
        gcs.send(m.MAVLink_param_request_list_message(1, 1))
        gcs.wait(lambda x: x.get_type() == "PARAM_VALUE" and x.param_id == "_HASH_CHECK", PARAM_SILENCE_S)
        gcs.send(m.MAVLink_param_set_message(1, 1, b"_HASH_CHECK", values[0].param_value, m.MAV_PARAM_TYPE_UINT32))
        time.sleep(0.5)
        after = [x for x in gcs.recv(2.0) if x.get_type() == "PARAM_VALUE"]
        assert len(after) < count // 2, f"{len(after)} values still streamed after the hash was accepted"
        # 5. QGroundControl's SYSTEM_TIME (twice), then the three plan downloads
        for _ in range(2):
            gcs.send(m.MAVLink_system_time_message(int(time.time() * 1e6), 0))
        for mission_type in (m.MAV_MISSION_TYPE_MISSION, m.MAV_MISSION_TYPE_FENCE, m.MAV_MISSION_TYPE_RALLY):
            assert gcs.download_plan(mission_type, timeout_s=PLAN_TIMEOUT_S) is not None, mission_type
        record_property("figure", f"{total} modes, {count} parameters with _HASH_CHECK, three plans")
    finally:
        gcs.close()


def crc32_part(data: bytes, crc: int) -> int:
    """PX4's crc32part / QGroundControl's QGC::crc32: CRC-32 (0xEDB88320) without zlib's pre- and post-inversion."""
    return zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF


def param_hash(values: dict[str, float]) -> int:
    """The hash QGroundControl computes over its parameter cache to compare with ``_HASH_CHECK``: over the names in
    sorted order, each name's bytes then its value's four bytes as sent (bytewise for integers)."""
    crc = 0
    for name in sorted(values):
        crc = crc32_part(name.encode(), crc)
        crc = crc32_part(struct.pack("<f", values[name]), crc)
    return crc
