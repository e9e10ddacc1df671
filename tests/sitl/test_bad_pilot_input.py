"""Bad setpoints and sticks while the vehicle flies, over the real GCS link (GIVEN / WHEN / THEN): each is refused
with a STATUSTEXT saying why, nothing moves, and the vehicle keeps flying (docs/mavlink.md §8, §9)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.gcs_client import PymavlinkGcs
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
NAN = math.nan
POS_ONLY = 0b110111111000  # position, no velocity / acceleration / yaw rate


def _local(frame: int, mask: int, x=0.0, y=0.0, z=-3.0, vx=0.0):
    return m.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, mask, x, y, z, vx, 0, 0, 0, 0, 0, 0, 0)


def _att(q, thrust: float, mask: int = 0b111):
    return m.MAVLink_set_attitude_target_message(0, 1, 1, mask, q, 0, 0, 0, thrust)


def test_bad_setpoints_and_sticks_are_refused_and_the_vehicle_keeps_flying(sitl_factory):
    # GIVEN a vehicle hovering at 3 m in HOLD, and a ground station
    sitl = sitl_factory("--auto-takeoff", "3.0")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "STATUSTEXT" and "takeoff complete" in x.text, 40.0) is not None
        gcs.recv(2.0)
        # WHEN it receives, 10 Hz for 2 s each, setpoints it must not fly
        bad = [
            (_local(m.MAV_FRAME_LOCAL_NED, POS_ONLY, x=NAN), "NaN"),  # NaN in a used field
            (_local(m.MAV_FRAME_LOCAL_NED, 0b110111111111), "asks for"),  # a mask that asks for nothing
            (_local(42, POS_ONLY), "frame 42"),  # an unknown frame
            (_att([0.2, 0.1, 0.0, 0.0], 0.5), "unit quaternion"),  # not unit length
            (_att([1.0, 0.0, 0.0, 0.0], 1.7), "thrust outside"),  # thrust outside 0..1
            (m.MAVLink_manual_control_message(1, 3000, 0, 500, 0, 0), "outside"),  # a stick axis out of range
        ]
        for msg, _ in bad:
            for _ in range(20):
                gcs.send(msg)
                gcs.recv(0.1)
        # AND it is asked to enter OFFBOARD with none of those as a valid stream, and to reboot while armed
        acks, _ = gcs.command(m.MAV_CMD_DO_SET_MODE, 1, 6, 0)
        assert [a.result for a in acks] == [m.MAV_RESULT_TEMPORARILY_REJECTED], acks
        acks, _ = gcs.command(m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, 0, 0, 0, 0, 0, 0)
        assert [a.result for a in acks] == [m.MAV_RESULT_DENIED], acks
        # THEN each got a STATUSTEXT with its reason (once per kind: a 20 Hz stream is not 20 texts a second)
        for _, needle in bad:
            assert gcs.wait_text(needle, 2.0) is not None, (needle, gcs.texts[-10:])
        assert gcs.wait_text("reboot refused", 2.0) is not None
        assert sum("unit quaternion" in t for t in gcs.texts) == 1
        # AND two ground stations fighting over the sticks (this one and a second on the API link, system 200):
        # the last sender wins, and the takeover is announced once
        other = PymavlinkGcs(sitl.api_port, sysid=200)
        assert other.wait(lambda x: x.get_type() == "HEARTBEAT", 5.0) is not None
        centred = m.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0)
        for k in range(40):
            (other if k % 2 else gcs).send(centred)
            gcs.recv(0.05)
            other.recv(0.0)
        assert gcs.wait_text("manual control taken over", 2.0) is not None
        assert sum("taken over" in t for t in gcs.texts) <= 2  # announced, not repeated at every flap
        other.close()
    finally:
        gcs.close()
    sitl.stop()
    # AND the vehicle never moved: truth within 0.5 m of where it hovered, never on the ground
    tr, _ = read_csv(sitl.log_dir / "truth.csv")
    _, events = read_csv(sitl.log_dir / "flight.csv")
    t_hold = [t for t, text in events if "takeoff complete" in text][0]
    w = tr["time_us"] > t_hold + 2e6
    p = np.stack([tr["pos_n"][w], tr["pos_e"][w], tr["pos_d"][w]], 1)
    assert np.hypot(*(p[:, :2] - p[0, :2]).T).max() < 0.5 and np.abs(p[:, 2] - p[0, 2]).max() < 0.5
    assert not tr["on_ground"][w].astype(int).any()
