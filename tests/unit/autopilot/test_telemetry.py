"""Telemetry builders read only the vehicle's snapshot; every one of them builds a packable message (GIVEN / WHEN /
THEN)."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.mavlink import telemetry
from trirotor_sitl.inprocess import InProcessSitl

IDENT = telemetry.LinkIdentity(px4=True, battery_min=0.2)


@pytest.fixture(scope="module")
def snapshots():
    """A snapshot before any sample, one of a healthy vehicle on the ground and one in flight."""
    sitl = InProcessSitl(seed=2)
    first = sitl.vehicle.snapshot()
    assert sitl.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    ground = sitl.vehicle.snapshot()
    assert sitl.vehicle.arm(False).result == 0 and sitl.vehicle.takeoff(1.0).result == 0
    sitl.run(3.0)
    return first, ground, sitl.vehicle.snapshot()


@pytest.mark.parametrize("msg_id", sorted(set(telemetry.DEFAULT_RATES_HZ) | set(telemetry.BUILDERS)))
def test_every_stream_builds_or_says_nothing_yet(snapshots, msg_id):
    parser = m.MAVLink(None)
    for snap in snapshots:
        # WHEN the message is built from a snapshot
        msg = telemetry.build(msg_id, snap, IDENT)
        # THEN it is None (nothing to say yet) or a message of that id that packs and parses back
        if msg is None:
            continue
        assert msg.get_msgId() == msg_id
        back = parser.parse_buffer(msg.pack(m.MAVLink(None, srcSystem=1, srcComponent=1)))
        assert back and back[0].get_msgId() == msg_id


def test_a_healthy_vehicle_reports_position_and_health(snapshots):
    _, ground, flying = snapshots
    ss = telemetry.build(m.MAVLINK_MSG_ID_SYS_STATUS, ground, IDENT)
    assert ss.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK
    hb = telemetry.build(m.MAVLINK_MSG_ID_HEARTBEAT, flying, IDENT)
    assert hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED and hb.autopilot == m.MAV_AUTOPILOT_PX4
    gp = telemetry.build(m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, flying, IDENT)
    assert 700 < gp.relative_alt < 1300  # [mm] 3 s after a takeoff to 1 m
