"""Offboard with real MAVSDK, and PX4's offboard rules checked with pymavlink (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import asyncio
import time

import pytest
from pymavlink.dialects.v20 import common as m

from ground.offboard_example import run
from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def test_mavsdk_offboard_position_control(sitl_factory):
    # GIVEN the SITL WHEN a MAVSDK script flies 1 m north and back in offboard mode
    sitl = sitl_factory("--speed-factor", "2")
    r = asyncio.run(run(sitl.api_url, 1.0))
    # THEN it reached both points within 0.15 m and landed
    assert r["ok"] and r["there"] < 0.15 and r["back"] < 0.15


@pytest.mark.parametrize("loss_t", [1.0, 0.5])
def test_offboard_needs_a_stream_and_falls_back_when_it_stops(sitl_factory, loss_t):
    sitl = sitl_factory("--auto-takeoff", "1.0", "--speed-factor", "1", "--param", f"COM_OF_LOSS_T={loss_t}")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "EXTENDED_SYS_STATE" and x.landed_state == m.MAV_LANDED_STATE_IN_AIR,
                        30.0) is not None
        time.sleep(2.0)
        # GIVEN a hovering vehicle and no setpoint stream WHEN offboard is requested THEN it is refused for now
        acks, _ = gcs.command(m.MAV_CMD_DO_SET_MODE, 1, 6, 0)
        assert [a.result for a in acks] == [m.MAV_RESULT_TEMPORARILY_REJECTED]
        assert gcs.wait_text("setpoint stream") is not None
        # WHEN setpoints stream at 10 Hz THEN offboard is accepted
        def setpoint():
            gcs.send(m.MAVLink_set_position_target_local_ned_message(0, 1, 1, m.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                                     0.0, 0.0, -1.0, 0, 0, 0, 0, 0, 0, 0.0, 0))
        for _ in range(10):
            setpoint()
            t_stop = time.monotonic()  # the last setpoint of the stream
            gcs.recv(0.1)
        n_seen = len(gcs.seen)
        acks, _ = gcs.command(m.MAV_CMD_DO_SET_MODE, 1, 6, 0, timeout_s=0.3)
        assert [a.result for a in acks] == [m.MAV_RESULT_ACCEPTED]
        # (the vehicle sends a HEARTBEAT at once after a mode change)
        assert any(x.get_type() == "HEARTBEAT" and (x.custom_mode >> 16) & 0xFF == 6 for x in gcs.seen[n_seen:])
        # WHEN the stream stops THEN after COM_OF_LOSS_T ± 0.1 s the vehicle falls back to HOLD (AUTO/LOITER): the
        # mode change sends a HEARTBEAT at once, and lockstep at speed 1 keeps sim time on wall time
        hold = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and x.custom_mode == (4 << 16 | 3 << 24), 5.0)
        assert hold is not None
        assert abs(time.monotonic() - t_stop - loss_t) <= 0.1, time.monotonic() - t_stop
        assert gcs.wait_text("offboard setpoints lost") is not None
    finally:
        gcs.close()
