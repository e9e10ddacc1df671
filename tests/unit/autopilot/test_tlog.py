"""The telemetry log: frames in a .tlog that pymavlink reads back (GIVEN / WHEN / THEN)."""
from __future__ import annotations

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as m

from autopilot.logger.tlog import TlogWriter


def test_frames_written_are_read_back_by_pymavlink_with_their_times(tmp_path):
    # GIVEN a tlog WHEN 100 HEARTBEATs and an ATTITUDE are written
    path = tmp_path / "mav.tlog"
    w = TlogWriter(path)
    mav = m.MAVLink(None, srcSystem=1, srcComponent=1)
    for k in range(100):
        w.frame(m.MAVLink_heartbeat_message(15, 12, 0, k, 3, 3).pack(mav))
    w.frame(m.MAVLink_attitude_message(5, 0.1, 0.2, 0.3, 0, 0, 0).pack(mav))
    w.close()
    # THEN pymavlink's tlog reader returns them in order, stamped with plausible wall times
    r = mavutil.mavlink_connection(str(path))
    got = []
    while (msg := r.recv_match()) is not None:
        got.append(msg)
    assert [x.get_type() for x in got] == ["HEARTBEAT"] * 100 + ["ATTITUDE"]
    assert [x.custom_mode for x in got[:100]] == list(range(100))
    assert abs(got[-1].roll - 0.1) < 1e-7 and got[0]._timestamp > 1.7e9  # (float32 on the wire)
    assert w.written == 101 and w.dropped == 0 and w.error == ""


def test_an_unwritable_path_is_an_error_not_an_exception(tmp_path):
    (tmp_path / "f").write_text("x")
    w = TlogWriter(tmp_path / "f" / "mav.tlog")  # a file where a folder should be
    w.frame(b"\xfd")
    w.close()
    assert "cannot open" in w.error

